"""The shipped definitions' nominal optimum: injected mass, velocity losses, time per run.

    python -m bench.bench_definitions [--names thesis-tsto,centaur-gto,simple-vacuum]
                                      [--repeat 3] [--write-docs]

For each definition, its nominal case flown by `optimize` (once untimed: builds, the
nominal optimum; then `--repeat` times, the median wall time per run) and by `openloop` (the
nominal optimum's table, open loop). Per definition: inside its target box, injected mass,
propellant left (a load that is not enforced may go negative: thesis 3.3.1), the ideal
velocity of the propellant burned (Isp g0 ln(m0 / m_MECO)), the velocity the MECO state needs
from the start without losses (`estimates.needed_delta_v_fps`), their difference (gravity,
steering and drag losses), and the median wall time per run of each method. `--write-docs`
writes the table, stamped, as docs/results/bench_definitions.md (bench/docs_table.py).
"""

import argparse
import math
import statistics
import time

import numpy as np

from bench import docs_table
from sim_core.definition import estimates, units
from sim_core.sim.case import Case
from worker.definitions import resolve
from worker.execution.methods import run_method

LB_PER_KG = 1.0 / float(units.POUND_KG)
FPS_PER_MPS = 1.0 / float(units.FOOT_M)


def _timed(method: str, case: Case, repeat: int) -> tuple[object, float]:
    run_method(method, case)  # builds and the nominal optimum: not timed
    walls, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = run_method(method, case)
        walls.append(time.perf_counter() - t0)
    return result, statistics.median(walls)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--names", default="thesis-tsto,centaur-gto,simple-vacuum")
    ap.add_argument("--repeat", type=int, default=3)
    docs_table.add_flag(ap)
    args = ap.parse_args()
    stamp = docs_table.Stamp.now() if args.write_docs else None
    rows = []
    for name in args.names.split(","):
        d = resolve(name).definition
        case = Case.nominal(d) if name != "thesis-tsto" else Case()
        opt, opt_s = _timed("optimize", case, args.repeat)
        ol, ol_s = _timed("openloop", case, args.repeat)
        s = opt.summary  # type: ignore[attr-defined]
        xf = np.asarray(opt.history.position_eci_ft[-1])  # type: ignore[attr-defined]
        vf = np.asarray(opt.history.velocity_eci_fps[-1])  # type: ignore[attr-defined]
        start = estimates.start_state(d.planet, d.mission.initial_state)
        v = d.vehicle
        ideal = (
            v.engines.isp_s * estimates.G0_FPS2 * math.log(case.weight_lb / s.injected_weight_lb)
        )
        needed = estimates.needed_delta_v_fps(
            d.planet, start, float(np.linalg.norm(xf)), float(np.linalg.norm(vf))
        )
        rows.append(
            [
                name,
                "yes" if s.in_target_box else "NO",
                f"{s.injected_weight_lb / LB_PER_KG:,.0f} kg ({s.injected_weight_lb:,.0f} lb)",
                f"{(s.injected_weight_lb - v.mass_final_lb) / LB_PER_KG:,.0f} kg",
                f"{ideal / FPS_PER_MPS:,.0f} m/s",
                f"{needed / FPS_PER_MPS:,.0f} m/s",
                f"{(ideal - needed) / FPS_PER_MPS:,.0f} m/s",
                f"{s.meco_time_s:.1f} s",
                f"{opt_s:.2f} s",
                f"{ol_s * 1e3:.0f} ms",
                "yes" if ol.summary.in_target_box else "NO",  # type: ignore[attr-defined]
            ]
        )
        print(" | ".join(str(c) for c in rows[-1]), flush=True)
    header = [
        "definition",
        "optimum in box",
        "injected mass",
        "propellant left",
        "ideal dV burned",
        "dV needed (no losses)",
        "losses",
        "MECO time",
        "optimize per run",
        "openloop per run",
        "openloop in box",
    ]
    if stamp is not None:
        docs_table.write(
            "bench_definitions",
            "The shipped definitions' nominal optimum",
            stamp,
            header,
            rows,
            (
                "nominal case of each definition; optimize and openloop (the optimum's table "
                "flown open loop) at the default 1 s flight step and 10 s NLP step",
                "losses: the ideal velocity of the propellant burned less the velocity the "
                "MECO state needs from the start without losses (gravity, steering, drag)",
                "wall time per run: median of the repeats, after one untimed run (builds, "
                "nominal optimum)",
                "openloop in box: the optimum's table (solved at the 10 s NLP step) flown at "
                "the 1 s step misses a tight apsis band; optimize's defect correction and "
                "polish at the 1 s step are what put its own flight inside",
            ),
        )


if __name__ == "__main__":
    main()
