"""`ascent fly --vehicle V [--mission M]` as a user runs it (subprocesses): the thesis
definition flies the default case's bits, a variant of the thesis vehicle flies optimize into
the target box with its own numbers, the vacuum stage of constant aero flies open loop (its
code built once, saying so), and what cannot fly yet ends in one line (exit 2): a variant with
an NN method without a model trained on the variant, a definition the compiled code cannot
take."""

import json
import os
import shutil
import subprocess
from importlib import resources
from pathlib import Path

from cli import ascent

from sim_core.compiled import codegen
from sim_core.definition import load
from sim_core.models import constants as C
from sim_core.models.aero import unit_tables
from worker.execution.build import CONSTANT_AERO_LIBRARIES


def _fly(*args: str) -> subprocess.CompletedProcess[str]:
    return ascent("fly", *args)


def test_the_thesis_definition_flies_the_default_case_bit_for_bit():
    plain, named = _fly("--json"), _fly("--json", "--vehicle", "thesis-tsto")
    assert plain.returncode == 0 and named.returncode == 0, plain.stderr + named.stderr
    assert named.stdout == plain.stdout


def _variant(tmp_path: Path, factor: float) -> Path:
    """thesis-tsto with each engine's vacuum thrust scaled, the aero table named absolutely."""
    shipped = resources.files("sim_core") / "data" / "definitions" / "thesis-tsto.toml"
    lines = []
    for line in Path(str(shipped)).read_text().splitlines():
        key = line.split("=")[0].strip()
        if key == "thrust_vacuum_lbf":
            line = f"thrust_vacuum_lbf = {float(line.split('=')[1].split('#')[0]) * factor!r}"
        elif key == "table_file":
            name = line.split("=")[1].split("#")[0].strip().strip('"')
            line = f'table_file = "{(Path(str(shipped)).parent / name).resolve()}"'
        lines.append(line)
    path = tmp_path / "stronger.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_variant_vehicle_flies_optimize_into_the_box(tmp_path):
    base = _fly("--json", "--method", "optimize")
    out = _fly("--json", "--method", "optimize", "--vehicle", str(_variant(tmp_path, 1.1)))
    assert base.returncode == 0 and out.returncode == 0, base.stderr + out.stderr
    b, s = json.loads(base.stdout), json.loads(out.stdout)
    assert s["in_target_box"] and s["end_reason"] == "meco"
    assert s["meco_time_s"] < b["meco_time_s"] - 5.0  # 10% more thrust: a shorter burn
    assert s["injected_weight_lb"] != b["injected_weight_lb"]


def test_the_vacuum_stage_flies_open_loop_building_its_code_once(tmp_path):
    # the cache as `ascent build` leaves it: without the constant-aero libraries
    cache = tmp_path / "cache"
    shutil.copytree(codegen.cache_dir(), cache)
    for name in CONSTANT_AERO_LIBRARIES:
        (cache / codegen.library_path(name, unit_tables().digest).name).unlink(missing_ok=True)
    env = os.environ | {"ASCENT_CACHE_DIR": str(cache)}
    table = ",".join(str(a) for a in C.ALPHA_TABLE_NOMINAL_DEG)  # given: no nominal optimum
    args = ("fly", "--json", "--vehicle", "simple-vacuum", "--method", "openloop")
    args += ("--alpha-table-deg", table, "--meco-velocity-fps", "25752.26")
    out = ascent(*args, env=env)
    assert out.returncode == 0, out.stderr
    assert "building the compiled code of constant-aero vehicles" in out.stderr
    assert "built 3/3" in out.stderr  # `ascent build`'s progress lines
    s = json.loads(out.stdout)
    assert s["end_reason"] == "meco" and s["injected_weight_lb"] > 0.0
    # judged in the mission's frame: the apsides above the sphere's radius, its own box
    assert s["perigee_altitude_nmi"] < s["apogee_altitude_nmi"] and not s["in_target_box"]
    again = ascent(*args, env=env)
    assert again.stdout == out.stdout and "building" not in again.stderr  # built once


def test_what_cannot_fly_yet_is_one_line_naming_it(tmp_path):
    nn = _fly("--vehicle", str(_variant(tmp_path, 1.1)), "--method", "nn")
    assert nn.returncode == 2 and "--method nn" in nn.stderr and "Traceback" not in nn.stderr
    assert "ascent nn train --vehicle" in nn.stderr  # no model is trained on the variant
    bad = _fly("--vehicle", "no-such-vehicle")
    assert bad.returncode == 2 and "--vehicle" in bad.stderr and "Traceback" not in bad.stderr


def test_a_stage_that_burns_its_whole_load_ends_propellant_depleted():
    # simple-vacuum enforces its load (the default): its floor is the dry mass, and a MECO
    # command of 30,000 ft/s is beyond its 13,100 ft/s start plus 16,600 ft/s of ideal velocity
    dry_lb = load("simple-vacuum").definition.vehicle.mass_final_lb
    table = ",".join(str(a) for a in C.ALPHA_TABLE_NOMINAL_DEG)
    out = _fly(
        "--json",
        "--vehicle",
        "simple-vacuum",
        "--alpha-table-deg",
        table,
        "--meco-velocity-fps",
        "30000",
    )
    assert out.returncode == 0, out.stderr
    s = json.loads(out.stdout)
    assert s["end_reason"] == "propellant_depleted"
    assert dry_lb <= s["injected_weight_lb"] < dry_lb + 106.0  # within one 1 s step's burn
    # the thesis' limit is off (thesis 3.3.1): it burns on past its dry mass to MECO
    thesis = json.loads(_fly("--json", "--meco-velocity-fps", "30000").stdout)
    thesis_dry_lb = load("thesis-tsto").definition.vehicle.mass_final_lb
    assert thesis["end_reason"] == "meco" and thesis["injected_weight_lb"] < thesis_dry_lb
