"""pc-optimal's inner-loop strategies on the same dispersed cases, paired with each optimum.

    python -m bench.bench_pc_optimal [--cases 20] [--seed 1] [--strategies 1:0,10:0,0:0,0:5]

A strategy k:m re-optimizes with IPOPT every k-th guidance interval (0: only when the Newton
re-targeting fails) and re-evaluates the Newton steps' Lagrangian Hessian every m-th interval
(0: only at IPOPT optima); 1:0 is IPOPT in every interval. Same cases as bench_guidance
(Table 5.1 dispersions, seed 1, US76). Per strategy: share inside the eq. 4.9 box, weight below
the paired optimum (mean, max), IPOPT solves per flight, wall and CPU time per case (median;
CPU time is the process' own, less sensitive to a loaded machine than wall time).
"""

import argparse
import statistics
import time

import numpy as np

from sim_core.methods.optimize import optimize_case
from sim_core.methods.pc import GuidanceFailed
from sim_core.methods.pc_optimal import fly_pc_optimal, nominal_law
from sim_core.uncertainty.dispersions import Dispersions, sample_case

NEVER = 1_000_000


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--strategies", default="1:0,10:0,0:0,0:5")
    args = ap.parse_args()
    strategies = [tuple(int(v) or NEVER for v in s.split(":")) for s in args.strategies.split(",")]
    d = Dispersions()
    d = d.model_copy(update={"atmosphere": d.atmosphere.model_copy(update={"enabled": False})})
    nominal_law()  # one-time build, outside the timings
    rows: dict[tuple[int, ...], list[tuple[bool, float, float, float, int]]] = {
        s: [] for s in strategies
    }
    for k in range(args.cases):
        case = sample_case(d, args.seed, k, args.cases).case
        opt = optimize_case(case)
        w_opt = opt.flight.summary.injected_weight_lb if opt.converged and opt.flight else np.nan
        line = [f"case {k:3d}: optimum {w_opt:9.1f}"]
        for s in strategies:
            t, c = time.perf_counter(), time.process_time()
            try:
                r = fly_pc_optimal(case, reoptimize_every=s[0], hessian_every=s[1])
            except GuidanceFailed as exc:
                rows[s].append((False, np.nan, time.perf_counter() - t, 0.0, 0))
                line.append(f"{_name(s)} FAILED ({exc.reason})")
                continue
            wall, cpu = time.perf_counter() - t, time.process_time() - c
            n_ipopt = sum(e["method"] == "ipopt" for e in r.details["guidance"])
            gap = w_opt - r.summary.injected_weight_lb
            rows[s].append((r.summary.in_target_box, gap, wall, cpu, n_ipopt))
            box = "in " if r.summary.in_target_box else "OUT"
            line.append(f"{_name(s)} {box} {gap:6.1f} lb {wall:5.2f} s ({n_ipopt} ipopt)")
        print("  ".join(line), flush=True)
    print(f"\n{args.cases} cases (seed {args.seed})")
    for s in strategies:
        r = rows[s]
        gaps = np.array([x[1] for x in r if np.isfinite(x[1])])
        print(
            f"{_name(s)}: inside box {sum(x[0] for x in r)}/{len(r)}; below paired optimum "
            f"mean {np.mean(gaps):.1f} lb, max {np.max(gaps):.1f} lb; ipopt solves per flight "
            f"mean {np.mean([x[4] for x in r]):.1f}; per case median wall "
            f"{statistics.median(x[2] for x in r):.2f} s, CPU "
            f"{statistics.median(x[3] for x in r):.2f} s"
        )


def _name(s: tuple[int, ...]) -> str:
    return ":".join("0" if v == NEVER else str(v) for v in s)


if __name__ == "__main__":
    main()
