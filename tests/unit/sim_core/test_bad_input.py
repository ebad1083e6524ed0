"""Bad input is refused at the edge, with the offending field (and file) named.

References: the documented contracts of `Case` (finite numbers, physical ranges, no unknown
fields: sim_core/sim/case.py docstring), `aero.load_tables` (the CSV format of the
sim_core/models/aero.py docstring: columns dynamic_pressure_psf, mach, alpha_deg, cd, cl, cm on a
full rectangular grid) and `fly_openloop` (10 alpha nodes, thesis table 4.1; finite MECO speed).
"""

import math
from pathlib import Path

import pytest
from pydantic import ValidationError

from sim_core.methods.openloop import fly_openloop
from sim_core.models import aero
from sim_core.models.aero import AeroTableError
from sim_core.sim.case import Case


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("latitude_gd_deg", math.nan),
        ("longitude_deg", math.inf),
        ("altitude_gd_ft", -math.inf),
        ("velocity_r_fps", math.nan),
        ("azimuth_r_deg", math.nan),
        ("flight_path_r_deg", math.inf),
        ("weight_lb", math.nan),
        ("thrust_multiplier", math.nan),
        ("cd_multiplier", math.inf),
        ("altitude_gd_ft", 5_000.0),  # below 10,000 ft
        ("altitude_gd_ft", 1.0e7),  # above 600,000 ft
        ("velocity_r_fps", 50.0),  # <= 100 ft/s
        ("velocity_r_fps", -6000.0),
        ("velocity_r_fps", 40_000.0),  # > 35,000 ft/s
        ("flight_path_r_deg", 70.0),  # > 60 deg
        ("flight_path_r_deg", -50.0),  # < -45 deg
        ("latitude_gd_deg", 95.0),
        ("thrust_multiplier", 0.0),
        ("weight_lb", 500.0),  # below the weight floor
    ],
)
def test_case_refuses_bad_value_naming_field(field, value):
    with pytest.raises(ValidationError) as info:
        Case(**{field: value})
    text = str(info.value)
    assert field in text
    assert [e["loc"] for e in info.value.errors()] == [(field,)]


def test_case_json_with_unknown_field_is_refused(tmp_path: Path):
    f = tmp_path / "case.json"
    f.write_text('{"latitude_gd_deg": 28.5, "thrust_multipler": 1.02}')  # sic: a typo
    with pytest.raises(ValidationError) as info:
        Case.model_validate_json(f.read_text())
    assert "thrust_multipler" in str(info.value)
    assert info.value.errors()[0]["type"] == "extra_forbidden"


def test_case_json_non_finite_and_good(tmp_path: Path):
    with pytest.raises(ValidationError) as info:
        Case.model_validate_json('{"altitude_gd_ft": NaN}')
    assert "altitude_gd_ft" in str(info.value)
    with pytest.raises(ValidationError) as info:
        Case.model_validate_json('{"velocity_r_fps": "Infinity"}')
    assert "velocity_r_fps" in str(info.value)
    case = Case.model_validate_json('{"altitude_gd_ft": 140000, "cd_multiplier": 1.1}')
    assert abs(case.altitude_gd_ft - 140000.0) <= 0.0
    assert abs(case.cd_multiplier - 1.1) <= 0.0


def test_atmosphere_table_wrong_length_names_field():
    good = {
        "altitude_gd_ft": [0.0, 100000.0, 200000.0],
        "temperature_k": [288.15, 227.0, 260.0],
        "pressure_psf": [2116.2, 23.1, 0.4],
        "density_slug_ft3": [2.377e-3, 3.3e-5, 5.0e-7],
        "speed_of_sound_fps": [1116.4, 990.0, 1060.0],
    }
    Case(atmosphere=good)
    bad = dict(good, pressure_psf=[2116.2, 23.1])
    with pytest.raises(ValidationError) as info:
        Case(atmosphere=bad)
    assert "pressure_psf" in str(info.value)
    bad = dict(good, density_slug_ft3=[2.377e-3, math.nan, 5.0e-7])
    with pytest.raises(ValidationError) as info:
        Case(atmosphere=bad)
    assert "density_slug_ft3" in str(info.value)


# --- aero tables -----------------------------------------------------------------------------

HEADER = "dynamic_pressure_psf,mach,alpha_deg,cd,cl,cm"


def grid_rows() -> list[str]:
    rows = []
    for q in (0.0, 500.0):
        for m in (1.5, 10.0):
            for a in (-10.0, 20.0):
                rows.append(f"{q},{m},{a},{0.05 + 0.001 * a},{0.02 * a},{-0.001 * a}")
    return rows


def write(tmp_path: Path, name: str, lines: list[str]) -> Path:
    f = tmp_path / name
    f.write_text("\n".join(lines) + "\n")
    return f


def test_aero_good_small_table_loads(tmp_path: Path):
    t = aero.load_tables(write(tmp_path, "good.csv", [HEADER, *grid_rows()]))
    assert t.cd.shape == (2, 2, 2)
    cd, cl, cm = (float(v) for v in t.coefficients(250.0, 5.75, 5.0))
    # trilinear inside, linear in alpha: the tabulated laws at alpha = 5 deg
    assert abs(cd - 0.055) <= 1e-12
    assert abs(cl - 0.1) <= 1e-12
    assert abs(cm + 0.005) <= 1e-12


def test_aero_missing_file(tmp_path: Path):
    f = tmp_path / "no_such_table.csv"
    with pytest.raises(AeroTableError) as info:
        aero.load_tables(f)
    assert "no_such_table.csv" in str(info.value)


def test_aero_missing_column(tmp_path: Path):
    lines = [HEADER.replace(",cm", "")] + [r.rsplit(",", 1)[0] for r in grid_rows()]
    f = write(tmp_path, "no_cm.csv", lines)
    with pytest.raises(AeroTableError) as info:
        aero.load_tables(f)
    assert "no_cm.csv" in str(info.value)
    assert "cm" in str(info.value)


def test_aero_not_a_number(tmp_path: Path):
    rows = grid_rows()
    parts = rows[3].split(",")
    parts[1] = "ten"
    rows[3] = ",".join(parts)
    f = write(tmp_path, "bad_mach.csv", [HEADER, *rows])
    with pytest.raises(AeroTableError) as info:
        aero.load_tables(f)
    text = str(info.value)
    assert "bad_mach.csv" in text
    assert "mach" in text
    assert "row 5" in text  # header is line 1, rows[3] is line 5


def test_aero_non_finite_value(tmp_path: Path):
    rows = grid_rows()
    parts = rows[0].split(",")
    parts[4] = "nan"
    rows[0] = ",".join(parts)
    f = write(tmp_path, "nan_cl.csv", [HEADER, *rows])
    with pytest.raises(AeroTableError) as info:
        aero.load_tables(f)
    assert "nan_cl.csv" in str(info.value)
    assert "cl" in str(info.value)


def test_aero_incomplete_grid(tmp_path: Path):
    f = write(tmp_path, "holey.csv", [HEADER, *grid_rows()[:-1]])  # one grid point missing
    with pytest.raises(AeroTableError) as info:
        aero.load_tables(f)
    text = str(info.value)
    assert "holey.csv" in text
    assert "grid" in text
    for col in ("dynamic_pressure_psf", "mach", "alpha_deg"):
        assert col in text


def test_aero_duplicate_point_in_place_of_missing(tmp_path: Path):
    rows = grid_rows()
    rows[-1] = rows[0]  # right row count, one point twice and one missing
    f = write(tmp_path, "dup.csv", [HEADER, *rows])
    with pytest.raises(AeroTableError) as info:
        aero.load_tables(f)
    assert "dup.csv" in str(info.value)


def test_aero_single_value_axis(tmp_path: Path):
    rows = [r for r in grid_rows() if r.startswith("0.0,")]  # one dynamic pressure only
    f = write(tmp_path, "flat_q.csv", [HEADER, *rows])
    with pytest.raises(AeroTableError) as info:
        aero.load_tables(f)
    assert "flat_q.csv" in str(info.value)
    assert "dynamic_pressure_psf" in str(info.value)


def test_aero_empty_file(tmp_path: Path):
    f = write(tmp_path, "empty.csv", [HEADER])
    with pytest.raises(AeroTableError) as info:
        aero.load_tables(f)
    assert "empty.csv" in str(info.value)


# --- open-loop arguments (refused before anything is flown or compiled) ----------------------


@pytest.mark.parametrize("table", [[20.0] * 9, [20.0] * 11, []])
def test_openloop_wrong_length_alpha_table(table):
    with pytest.raises(ValueError, match="alpha_table_deg"):
        fly_openloop(Case(), alpha_table_deg=table)


@pytest.mark.parametrize("bad", [math.nan, math.inf, 100.0])
def test_openloop_alpha_table_bad_values(bad):
    table = [20.0] * 10
    table[4] = bad
    with pytest.raises(ValueError, match="alpha_table_deg"):
        fly_openloop(Case(), alpha_table_deg=table)


@pytest.mark.parametrize("v", [math.nan, math.inf, -1.0, 0.0, 1.0e6])
def test_openloop_bad_meco_velocity(v):
    with pytest.raises(ValueError, match="meco_velocity_fps"):
        fly_openloop(Case(), meco_velocity_fps=v)


@pytest.mark.parametrize("dt", [math.nan, 0.0, -1.0, 100.0])
def test_openloop_bad_step(dt):
    with pytest.raises(ValueError, match="step_s"):
        fly_openloop(Case(), step_s=dt)
