"""Flight plots: PNG files of the right size, for one flight and for an overlay of several."""

import struct
from pathlib import Path

import pytest

from service.plots import DPI, FIGSIZE_IN, plot_flight, plot_flights
from sim_core.methods.openloop import fly_openloop
from sim_core.sim.case import Case
from sim_core.sim.results import FlightResult

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def result() -> FlightResult:
    return fly_openloop(Case())


@pytest.fixture(scope="module")
def slower() -> FlightResult:
    return fly_openloop(Case(), meco_velocity_fps=25000.0).model_copy(update={"method": "slow"})


def _check_png(path: Path) -> None:
    data = path.read_bytes()
    assert data.startswith(PNG_MAGIC)
    assert len(data) > 50_000  # six panels of curves, not an empty canvas
    width, height = struct.unpack(">II", data[16:24])  # the IHDR chunk
    assert (width, height) == (round(FIGSIZE_IN[0] * DPI), round(FIGSIZE_IN[1] * DPI))


def test_plot_flight(result: FlightResult, tmp_path: Path) -> None:
    path = tmp_path / "nominal.png"
    assert plot_flight(result, str(path)) == path
    _check_png(path)


def test_plot_flights(result: FlightResult, slower: FlightResult, tmp_path: Path) -> None:
    path = plot_flights([result, slower], ["nominal", "25,000 ft/s"], tmp_path / "both.png")
    _check_png(path)
    _check_png(plot_flights([result, slower], None, tmp_path / "default_labels.png"))


def test_plot_flights_refuses_bad_arguments(result: FlightResult, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="labels"):
        plot_flights([result], ["a", "b"], tmp_path / "x.png")
    with pytest.raises(ValueError, match="no results"):
        plot_flights([], [], tmp_path / "x.png")
