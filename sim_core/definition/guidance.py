"""First guesses and schedules of the guidance methods, given by a definition (`[guidance]`).

Every key is optional: a method derives what is left out from the definition and its nominal
optimum (`sim_core.methods.pc.aim`). The thesis' definition sets the numbers its methods were
tuned with, so that its results stay what they were. These keys change how a method starts and
paces itself, not the vehicle, planet or mission that flies: the definition's digest leaves
the table out (`loading.canonical`), as it leaves out free text.
"""

from pydantic import Field

from sim_core.definition.section import Section

Pair = tuple[float, float]


class Guidance(Section):
    """Guidance hints (angles [deg], times [s], altitudes [ft])."""

    pc_pitch_guess_deg: Pair | None = Field(
        None, description="pc: (c1, c3) relative pitches of its nominal solve's first guess"
    )
    pc_time_guess_s: Pair | None = Field(
        None, description="pc: (c2, t3) segment times of its nominal solve's first guess"
    )
    pc_altitude_floor_ft: float | None = Field(
        None, gt=0.0, description="pc: lowest altitude a prediction may pass (a recovery below)"
    )
    pc_interval_switch_time_s: float | None = Field(
        None, gt=0.0, description="pc: flight time from which the guidance interval is short"
    )
    pc_optimal_pitch_guess_deg: tuple[float, ...] | None = Field(
        None, description="pc-optimal: node pitches of its nominal solve's first guess"
    )
    pc_optimal_burn_guess_s: float | None = Field(
        None, gt=0.0, description="pc-optimal: burn time of its nominal solve's first guess"
    )
    peg_first_guess_burn_s: float | None = Field(
        None, gt=0.0, description="PEG: first guess of the burn time to MECO"
    )
    peg_insertion_altitude_gd_ft: float | None = Field(
        None,
        description="PEG: the geodetic altitude the cutoff is aimed at (within the target's "
        "altitude_gd_range)",
    )
