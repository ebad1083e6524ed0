"""Definitions: the shipped files load, units convert exactly, and bad input is refused with
the key named (`sim_core.definition`)."""

import copy
import json
import math
import tomllib
from decimal import Decimal
from pathlib import Path

import pytest

from sim_core.definition import DefinitionError, load, shipped_names
from sim_core.definition.loading import canonical, digest, source_path
from sim_core.definition.units import UnitError, resolve_units


def _raw(name: str) -> dict:
    return tomllib.loads(source_path(name).read_text())


def _write(tmp_path: Path, data: dict, name: str = "def.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


def _errors(tmp_path: Path, data: dict) -> str:
    with pytest.raises(DefinitionError) as exc:
        load(_write(tmp_path, data))
    return str(exc.value)


@pytest.mark.parametrize("name", ["thesis-tsto", "centaur-gto", "simple-vacuum"])
def test_each_shipped_definition_loads_resolved(name):
    loaded = load(name)
    d = loaded.definition
    assert name in shipped_names()
    assert d.name == name
    t = d.mission.target
    # resolved: every default filled in
    assert None not in (t.altitude_gd_range_ft, t.flight_path_i_range_deg, t.apsis_tolerance_nmi)
    assert d.mission.steering.alpha_nodes_velocity_r_fps is not None
    assert len(loaded.digest) == 64
    assert loaded.digest == digest(load(name).definition)  # deterministic


def test_centaur_gto_is_feasible_in_one_burn():
    from sim_core.definition.checks import budget

    loaded = load("centaur-gto")
    b = budget(loaded.definition)
    assert loaded.definition.vehicle.propellant_limit_enforced
    assert b.ideal_delta_v_fps > 1.1 * b.needed_delta_v_fps  # no "marginal" warning
    assert loaded.warnings == []
    e = loaded.definition.vehicle.engines
    assert e.thrust_vacuum_lbf * 4.4482216152605 == pytest.approx(101800.0, rel=1e-15)
    assert loaded.definition.vehicle.propellant.mass_lb * 0.45359237 == pytest.approx(20830.0)


def test_simple_vacuum_is_a_sphere_without_rotation_or_air():
    d = load("simple-vacuum").definition
    assert d.planet.radius_polar_ft is None and d.planet.j_zonal == ()
    assert d.planet.rotation_rate_rad_s == 0.0 and d.planet.atmosphere.kind == "none"
    assert d.vehicle.aero.kind == "constant"
    t = d.mission.target
    assert t.perigee_altitude_nmi == t.apogee_altitude_nmi  # circular


def test_a_planet_can_be_taken_from_another_definition():
    # centaur-gto writes `planet = "thesis-tsto"`
    assert load("centaur-gto").definition.planet == load("thesis-tsto").definition.planet


def test_a_vehicle_file_and_a_mission_file_load_together(tmp_path):
    raw = _raw("simple-vacuum")
    v = _write(tmp_path, {"planet": raw["planet"], "vehicle": raw["vehicle"]}, "v.json")
    m = _write(tmp_path, {"mission": raw["mission"]}, "m.json")
    assert load(v, m).digest == load("simple-vacuum").digest
    with pytest.raises(DefinitionError, match="planet: given by .*v.json and by .*v.json"):
        load(v, v)


# exact decimal definitions, written out independently of sim_core.definition.units
M = Decimal("0.3048")
KG = Decimal("0.45359237")
N = KG * Decimal("9.80665")
NMI_KM = Decimal("6076.1155") * M / 1000


def _si_thesis() -> dict:
    """thesis-tsto with its lengths, masses, forces and speeds written in SI (exact decimals)."""
    raw = copy.deepcopy(_raw("thesis-tsto"))
    raw["vehicle"]["aero"]["table_file"] = str(source_path("thesis-tsto").parent.parent)
    raw["vehicle"]["aero"]["table_file"] += "/aero_tsto_standin.csv"

    def si(table: dict, key: str, new: str, f: Decimal) -> None:
        value = table.pop(key)
        conv = (
            [[float(Decimal(repr(x)) * f) for x in p] for p in value]
            if (isinstance(value, list) and isinstance(value[0], list))
            else [float(Decimal(repr(x)) * f) for x in value]
            if isinstance(value, list)
            else (float(Decimal(repr(value)) * f))
        )
        table[new] = conv

    p, v, m = raw["planet"], raw["vehicle"], raw["mission"]
    si(p, "mu_ft3_s2", "mu_m3_s2", M**3)
    si(p, "radius_equatorial_ft", "radius_equatorial_m", M)
    si(p, "radius_polar_ft", "radius_polar_m", M)
    si(v, "mass_initial_lb", "mass_initial_kg", KG)
    si(v["propellant"], "fuel_mass_lb", "fuel_mass_kg", KG)
    si(v["propellant"], "oxidizer_mass_lb", "oxidizer_mass_kg", KG)
    si(v["engines"], "thrust_vacuum_lbf", "thrust_vacuum_N", N)
    si(v["engines"], "exit_area_ft2", "exit_area_m2", M**2)
    si(v["aero"], "reference_area_ft2", "reference_area_m2", M**2)
    si(v["aero"], "reference_length_ft", "reference_length_m", M)
    si(v["trim"], "gimbal_points_ft", "gimbal_points_m", M)
    si(m["initial_state"], "altitude_gd_ft", "altitude_gd_m", M)
    si(m["initial_state"], "velocity_r_fps", "velocity_r_mps", M)
    for k in (
        "perigee_altitude",
        "apogee_altitude",
        "perigee_altitude_range",
        "apogee_altitude_range",
        "apsis_tolerance",
    ):
        si(m["target"], k + "_nmi", k + "_km", NMI_KM)
    si(m["target"], "altitude_gd_range_ft", "altitude_gd_range_km", M / 1000)
    si(m["steering"], "alpha_nodes_velocity_r_fps", "alpha_nodes_velocity_r_mps", M)
    return raw


def _leaves(x, path=""):
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _leaves(v, f"{path}.{k}")
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield from _leaves(v, f"{path}[{i}]")
    else:
        yield path, x


def test_si_and_us_files_of_one_vehicle_resolve_to_the_same_numbers(tmp_path):
    us = dict(_leaves(canonical(load("thesis-tsto").definition)))
    si = dict(_leaves(canonical(load(_write(tmp_path, _si_thesis())).definition)))
    assert us.keys() == si.keys()
    for key, a in us.items():
        b = si[key]
        if isinstance(a, float):
            # the decimal in the SI file is rounded once when read, once when converted back
            assert abs(a - b) <= 2 * math.ulp(a), key
        else:
            assert a == b, key


def test_unit_conversions_are_exact_definitions():
    fields = {"altitude": "altitude_ft", "mass": "mass_lb", "thrust": "thrust_lbf"}
    data = {"altitude_m": 304.8, "mass_kg": 0.45359237, "thrust_kN": 4.4482216152605e-3}
    assert resolve_units(data, fields) == (
        {"altitude_ft": 1000.0, "mass_lb": 1.0, "thrust_lbf": 1.0},
        {},
    )
    assert resolve_units({"altitude_nmi": 1.0}, fields)[0] == {"altitude_ft": 6076.1155}
    assert resolve_units({"altitude_ft": 0.1}, fields)[0] == {"altitude_ft": 0.1}  # unchanged


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"thrust": 1.0}, "thrust: missing unit"),
        ({"thrust_lb": 1.0}, "thrust_lb: unknown unit 'lb' for a force"),
        ({"thrust_tons": 1.0}, "thrust_tons: unknown unit 'tons'"),
        ({"thrust_N": 1.0, "thrust_lbf": 2.0}, "given twice (thrust_N and thrust_lbf)"),
    ],
)
def test_unit_errors_name_the_key(data, message):
    _, problems = resolve_units(data, {"thrust": "thrust_lbf"})
    assert list(problems) == ["thrust_lbf"]
    assert isinstance(problems["thrust_lbf"], UnitError)
    assert message in str(problems["thrust_lbf"])


def _simple() -> dict:
    return copy.deepcopy(_raw("simple-vacuum"))


DELETE = object()


def _edited(edits: dict[str, object]) -> dict:
    """simple-vacuum with each dotted key set to its value (or deleted)."""
    d = _simple()
    for path, value in edits.items():
        *tables, key = path.split(".")
        t = d
        for name in tables:
            t = t[name]
        if value is DELETE:
            del t[key]
        else:
            t[key] = value
    return d


@pytest.mark.parametrize(
    ("edits", "messages"),
    [
        pytest.param(
            {"vehicle.engines.thrust_vaccum_kN": 1.0},
            ["vehicle.engines.thrust_vaccum_kN: Extra inputs are not permitted"],
            id="unknown key",
        ),
        pytest.param(
            {"vehicle.mass_initial_kg": DELETE, "vehicle.mass_initial": 10000.0},
            ["vehicle.mass_initial: missing unit"],
            id="missing unit",
        ),
        pytest.param(
            {"vehicle.mass_initial_lb": 22046.0},
            ["vehicle.mass_initial_lb: given twice (mass_initial_kg and mass_initial_lb)"],
            id="two spellings",
        ),
        pytest.param(
            {"vehicle.mass_initial_kg": -1.0},
            ["vehicle.mass_initial_kg: Input should be greater than 0"],
            id="negative mass",
        ),
        pytest.param(
            {"vehicle.propellant.mass_kg": 12000.0},
            ["vehicle.propellant: the load (26455.5 lb) exceeds mass_initial"],
            id="propellant above initial mass",
        ),
        pytest.param(
            {"vehicle.engines.thrust_vacuum_kN": 5.0},
            ["vehicle.engines.thrust_vacuum: too low to reach the target"],
            id="thrust/weight too low",
        ),
        pytest.param(
            {"vehicle.propellant.mass_kg": 3000.0},
            ["vehicle.propellant: too little to reach the target"],
            id="delta-v too low",
        ),
        pytest.param(
            {"vehicle.propellant_limit_enforced": False},
            ["vehicle.propellant_limit_note: say why"],
            id="limit off without a note",
        ),
        pytest.param(
            {"mission.target": {"perigee_altitude_km": 60.0, "apogee_altitude_km": 80.0}},
            [
                "mission.target.apogee_altitude: the orbit's apogee radius",
                "mission.target.altitude_gd_range: insertion at",
            ],
            id="target below the start",
        ),
        pytest.param(
            {"mission.target.perigee_altitude_km": 300.0},
            ["mission.target.perigee_altitude_km: above apogee_altitude"],
            id="perigee above apogee",
        ),
        pytest.param(
            {"planet.j_zonal": [1.08e-3, -2.5e-6], "planet.zonal_degree": 4},
            ["planet.j_zonal: zonal_degree 4 needs J2..J4 (3 values), 2 given"],
            id="J list shorter than its degree",
        ),
        pytest.param(
            {"guidance": {"peg_insertion_altitude_gd_km": 150.0}},
            [
                "guidance.peg_insertion_altitude_gd: 492,126 ft lies outside "
                "mission.target.altitude_gd_range"
            ],
            id="PEG aimed outside the altitude range",
        ),
        pytest.param(
            {"guidance": {"peg_first_guess_burn_s": 0.0}},
            ["guidance.peg_first_guess_burn_s: Input should be greater than 0"],
            id="PEG first guess not positive",
        ),
    ],
)
def test_bad_input_is_refused_naming_the_key(tmp_path, edits, messages):
    err = _errors(tmp_path, _edited(edits))
    for message in messages:
        assert message in err


def test_too_little_propellant_is_a_warning_when_the_limit_is_off(tmp_path):
    d = _edited(
        {
            "vehicle.propellant.mass_kg": 3000.0,
            "vehicle.propellant_limit_enforced": False,
            "vehicle.propellant_limit_note": "a test",
        }
    )
    assert any("burn beyond its load" in w for w in load(_write(tmp_path, d)).warnings)


def test_gimbal_points_must_match_the_engines(tmp_path):
    d = copy.deepcopy(_raw("thesis-tsto"))
    d["vehicle"]["trim"]["gimbal_points_ft"] = d["vehicle"]["trim"]["gimbal_points_ft"][:3]
    d["vehicle"]["aero"]["table_file"] = str(source_path("thesis-tsto").parent.parent)
    d["vehicle"]["aero"]["table_file"] += "/aero_tsto_standin.csv"
    assert "vehicle.trim.gimbal_points_ft: 3 points for 4 engines" in _errors(tmp_path, d)


def test_a_bad_union_value_names_its_key_without_the_tag(tmp_path):
    d = _simple()
    d["planet"]["atmosphere"] = {"kind": "exponential", "scale_height_km": 7.0}
    assert "planet.atmosphere.density_surface_slug_ft3: Field required" in _errors(tmp_path, d)
    d["planet"]["atmosphere"] = {"kind": "gram99"}
    assert "planet.atmosphere" in _errors(tmp_path, d)


def test_a_missing_aero_table_file_is_refused(tmp_path):
    d = copy.deepcopy(_raw("thesis-tsto"))
    d["vehicle"]["aero"]["table_file"] = "nowhere.csv"
    assert "vehicle.aero.table_file:" in _errors(tmp_path, d)


def test_physics_warnings(tmp_path):
    d = _simple()
    d["planet"]["radius_polar_km"] = 6356.752
    d["planet"]["atmosphere"] = {
        "kind": "exponential",
        "density_surface_kg_m3": 1.225,
        "scale_height_km": 40.0,
    }
    d["vehicle"]["propellant"] = {
        "fuel_mass_kg": 2000.0,
        "oxidizer_mass_kg": 6000.0,
        "mixture_ratio_of": 2.6,
    }
    w = "\n".join(load(_write(tmp_path, d)).warnings)
    assert "planet.j_zonal: an oblate planet with spherical gravity" in w
    assert "mission.target.altitude_gd_range: insertion inside the atmosphere" in w
    assert "vehicle.propellant.mixture_ratio_of: the load's oxidizer/fuel is 3.000" in w


def test_an_inertial_start_resolves(tmp_path):
    from sim_core.definition import estimates

    d = load("simple-vacuum").definition
    start = estimates.start_state(d.planet, d.mission.initial_state)
    raw = _simple()
    raw["mission"]["initial_state"] = {
        "kind": "inertial",
        "position_eci_ft": [float(x) for x in start.r_eci_ft],
        "velocity_eci_fps": [float(x) for x in start.v_eci_fps],
    }
    other = load(_write(tmp_path, raw)).definition
    assert other.mission.target == d.mission.target
    nodes = other.mission.steering.alpha_nodes_velocity_r_fps
    assert nodes == pytest.approx(d.mission.steering.alpha_nodes_velocity_r_fps, rel=1e-12)


def test_digest_ignores_free_text_only(tmp_path):
    d = _simple()
    base = load(_write(tmp_path, d)).digest
    d["description"] = "another text"
    assert load(_write(tmp_path, d)).digest == base
    d["vehicle"]["mass_initial_kg"] = 10001.0
    assert load(_write(tmp_path, d)).digest != base


def test_guidance_hints_load_outside_the_digest(tmp_path):
    d = _simple()
    base = load(_write(tmp_path, d)).digest
    d["guidance"] = {"pc_altitude_floor_km": 30.0, "pc_time_guess_s": [60.0, 90.0]}
    hinted = load(_write(tmp_path, d))
    assert hinted.digest == base
    assert hinted.definition.guidance.pc_altitude_floor_ft == pytest.approx(30_000 / 0.3048)
    d["guidance"] = {"pc_floor_ft": 1.0}
    with pytest.raises(DefinitionError, match="guidance.pc_floor_ft"):
        load(_write(tmp_path, d))


@pytest.mark.parametrize("name", ["thesis-tsto", "centaur-gto", "simple-vacuum"])
def test_a_resolved_definition_reloads_as_itself(tmp_path, name):
    # what a campaign stores (the resolved JSON) loads back to the same definition and digest
    loaded = load(name)
    path = tmp_path / f"{name}.json"
    path.write_text(loaded.definition.model_dump_json())
    again = load(path)
    assert again.definition == loaded.definition
    assert again.digest == loaded.digest


def test_the_docs_example_is_simple_vacuum(tmp_path):
    import re

    page = Path(__file__).resolve().parents[3] / "docs" / "how-to" / "vehicles.md"
    readme = page.read_text()
    block = re.search(
        r"```toml\n# sim_core/data/definitions/simple-vacuum.toml.*?\n(.*?)```", readme, re.S
    )
    assert block is not None
    path = tmp_path / "readme.toml"
    path.write_text(block.group(1))
    assert load(path).digest == load("simple-vacuum").digest
