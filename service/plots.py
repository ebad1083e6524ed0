"""Plots of flights: a 2x3 grid of the main time histories, as PNG (matplotlib, Agg).

`plot_flight` draws one flight (one colour per signal); `plot_flights` overlays several on the
same panels (one colour per flight, one line style per signal) to compare methods or cases.
Figures are built with `matplotlib.figure.Figure` directly, never pyplot, so plotting is
thread-safe and needs no display.
"""

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import StrMethodFormatter

from sim_core.sim.results import FlightResult, MecoSummary

FIGSIZE_IN = (14.0, 8.0)
DPI = 150
_THOUSANDS = StrMethodFormatter("{x:,.0f}")
_SIGNAL_STYLES: tuple[Literal["-", "--"], ...] = ("-", "--")  # 1st, 2nd signal, in overlays
_SIGNAL_COLORS = ("C0", "C1")  # first and second signal of a panel, for one flight


@dataclass(frozen=True)
class _Signal:
    attr: str  # TrajectoryHistory field
    label: str


@dataclass(frozen=True)
class _Panel:
    title: str
    ylabel: str
    signals: tuple[_Signal, ...]
    twin_ylabel: str | None = None  # if set, the last signal goes on a right-hand axis
    thousands: bool = False  # "123,456" tick labels


PANELS: tuple[_Panel, ...] = (
    _Panel(
        "Geodetic altitude",
        "altitude [ft]",
        (_Signal("altitude_gd_ft", "altitude"),),
        thousands=True,
    ),
    _Panel(
        "Attitude",
        "angle [deg]",
        (_Signal("pitch_r_deg", "relative pitch"), _Signal("alpha_deg", "angle of attack")),
    ),
    _Panel(
        "Velocity",
        "velocity [ft/s]",
        (_Signal("velocity_i_fps", "inertial"), _Signal("velocity_r_fps", "relative")),
        thousands=True,
    ),
    _Panel(
        "Dynamic pressure and Mach",
        "dynamic pressure [psf]",
        (_Signal("dynamic_pressure_psf", "dynamic pressure"), _Signal("mach", "Mach")),
        twin_ylabel="Mach [-]",
    ),
    _Panel(
        "Throttle and sensed acceleration",
        "throttle [-]",
        (_Signal("throttle", "throttle"), _Signal("sensed_accel_g", "sensed accel.")),
        twin_ylabel="sensed acceleration [g]",
    ),
    _Panel(
        "Weight",
        "weight [lb]",
        (_Signal("weight_lb", "weight"),),
        thousands=True,
    ),
)

# (flight index, signal index) -> (colour, line style)
_Style = Callable[[int, int], tuple[str, str]]


def _summary_line(s: MecoSummary) -> str:
    return " | ".join(
        (
            f"end: {s.end_reason} at {s.meco_time_s:.1f} s",
            f"injected weight {s.injected_weight_lb:,.0f} lb",
            f"perigee x apogee {s.perigee_altitude_nmi:.2f} x {s.apogee_altitude_nmi:.2f} nmi",
            f"MECO altitude {s.altitude_gd_ft:,.0f} ft",
            f"flight path {s.flight_path_i_deg:.3f} deg",
            f"target box: {'in' if s.in_target_box else 'out'}",
        )
    )


_Loc = Literal[
    "upper right",
    "upper left",
    "lower right",
    "lower left",
    "center right",
    "center left",
    "upper center",
    "lower center",
]
# where a legend may go, as (matplotlib loc, box in axes fractions x0, y0, x1, y1)
_LEGEND_SPOTS: tuple[tuple[_Loc, tuple[float, float, float, float]], ...] = (
    ("upper right", (0.58, 0.80, 1.0, 1.0)),
    ("upper left", (0.0, 0.80, 0.42, 1.0)),
    ("lower right", (0.58, 0.0, 1.0, 0.20)),
    ("lower left", (0.0, 0.0, 0.42, 0.20)),
    ("center right", (0.58, 0.40, 1.0, 0.60)),
    ("center left", (0.0, 0.40, 0.42, 0.60)),
    ("upper center", (0.29, 0.80, 0.71, 1.0)),
    ("lower center", (0.29, 0.0, 0.71, 0.20)),
)


def _legend_loc(axes: Sequence[Axes]) -> _Loc:
    """The legend spot covering the fewest data points of all lines of `axes` (twins too).

    matplotlib's loc="best" only sees the lines of the axes the legend belongs to.
    """
    points = []
    for ax in axes:
        ax.get_xlim(), ax.get_ylim()  # settle the autoscaled limits
        to_axes = ax.transData + ax.transAxes.inverted()
        for line in ax.get_lines():
            xy = np.asarray(line.get_xydata(), dtype=float)
            points.append(to_axes.transform(xy[np.isfinite(xy).all(axis=1)]))
    pts = np.concatenate(points) if points else np.empty((0, 2))

    def covered(box: tuple[float, float, float, float]) -> int:
        x0, y0, x1, y1 = box
        inside = (pts[:, 0] >= x0) & (pts[:, 0] <= x1) & (pts[:, 1] >= y0) & (pts[:, 1] <= y1)
        return int(inside.sum())

    return min(_LEGEND_SPOTS, key=lambda spot: covered(spot[1]))[0]


def _draw_panel(ax: Axes, panel: _Panel, results: Sequence[FlightResult], style: _Style) -> None:
    twin = ax.twinx() if panel.twin_ylabel else None
    handles: list[Line2D] = []
    for k, signal in enumerate(panel.signals):
        target = twin if (twin is not None and k == len(panel.signals) - 1) else ax
        for i, r in enumerate(results):
            color, linestyle = style(i, k)
            y = getattr(r.history, signal.attr)
            # in an overlay, earlier flights are drawn wider so that shared stretches show both
            width = 1.4 if len(results) == 1 else max(1.0, 2.6 - 0.6 * i)
            (line,) = target.plot(
                r.history.time_s, y, color=color, linestyle=linestyle, linewidth=width
            )
            if i == 0:
                handles.append(line)
            if r.history.time_s:  # MECO (or the end): a dot
                target.plot([r.history.time_s[-1]], [y[-1]], "o", color=color, markersize=3.5)
    ax.set_title(panel.title, fontsize=11)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(panel.ylabel)
    ax.grid(True, alpha=0.3)
    if panel.thousands:
        ax.yaxis.set_major_formatter(_THOUSANDS)
    if twin is not None:
        twin.set_ylabel(panel.twin_ylabel or "")
    if len(panel.signals) > 1:
        if len(results) > 1:  # an overlay: the legend names the signals by line style
            handles = [
                Line2D([], [], color="0.2", linestyle=_SIGNAL_STYLES[k], linewidth=1.4)
                for k in range(len(panel.signals))
            ]
        axes = [ax] if twin is None else [ax, twin]
        top = axes[-1]  # drawn last, so the legend is above every line
        top.legend(
            handles,
            [s.label for s in panel.signals],
            fontsize=8,
            loc=_legend_loc(axes),
            framealpha=0.9,
        )


def _figure(results: Sequence[FlightResult], style: _Style, title: str) -> Figure:
    fig = Figure(figsize=FIGSIZE_IN, dpi=DPI, layout="constrained")
    axes = fig.subplots(2, 3)
    for ax, panel in zip(axes.flat, PANELS, strict=True):
        _draw_panel(ax, panel, results, style)
    fig.suptitle(title, fontsize=11)
    return fig


def _save(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    fig.savefig(path, format="png", dpi=DPI)
    return path


def plot_flight(result: FlightResult, path: str | Path) -> Path:
    """A PNG of one flight's time histories (2x3 panels) with its MECO summary as title."""
    title = f"{result.method}\n{_summary_line(result.summary)}"

    def style(_: int, k: int) -> tuple[str, str]:
        return _SIGNAL_COLORS[k], "-"

    return _save(_figure([result], style, title), path)


def plot_flights(
    results: Sequence[FlightResult], labels: Sequence[str] | None, path: str | Path
) -> Path:
    """A PNG overlaying several flights on the same panels, one colour per flight.

    `labels` name the flights (default: their methods); the figure's legend gives each one's
    end reason, injected weight and perigee x apogee.
    """
    results = list(results)
    if not results:
        raise ValueError("plot_flights: no results to plot")
    labels = [r.method for r in results] if labels is None else [str(x) for x in labels]
    if len(labels) != len(results):
        raise ValueError(f"plot_flights: {len(labels)} labels for {len(results)} results")

    def style(i: int, k: int) -> tuple[str, str]:
        return f"C{i % 10}", _SIGNAL_STYLES[k]

    fig = _figure(results, style, "Comparison: " + ", ".join(labels))
    s = [r.summary for r in results]
    fig.legend(
        [Line2D([], [], color=f"C{i % 10}", linewidth=2.0) for i in range(len(results))],
        [
            f"{lab}: {x.end_reason}, {x.injected_weight_lb:,.0f} lb, "
            f"{x.perigee_altitude_nmi:.2f} x {x.apogee_altitude_nmi:.2f} nmi, "
            f"FPA {x.flight_path_i_deg:.3f} deg"
            for lab, x in zip(labels, s, strict=True)
        ],
        loc="outside lower center",
        ncols=min(len(results), 3),
        fontsize=9,
        frameon=False,
    )
    return _save(fig, path)
