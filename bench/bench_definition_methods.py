"""Every method on every shipped definition: the nominal case flown, inside its box or not, the
injected mass against optimize's, the median wall time per run.

    python -m bench.bench_definition_methods [--names thesis-tsto,centaur-gto,simple-vacuum]
                                             [--methods optimize,pc,...] [--repeat 3]
                                             [--write-docs]

For each definition and each method that flies it (`worker.definitions.refusal`), the
definition's nominal case: once untimed (builds, the nominal optimum, the guidance computer's
first solves), then `--repeat` times, the median wall time per run. A method that fails says
why in its row. `--write-docs` writes the table, stamped, as
docs/results/bench_definition_methods.md (bench/docs_table.py).
"""

import argparse
import statistics
import time

from bench import docs_table
from sim_core.definition import units
from sim_core.sim.case import Case
from worker.definitions import DEFINITION_METHODS, nominal_case, refusal, resolve
from worker.execution.methods import METHODS, RunFailed, run_method

LB_PER_KG = 1.0 / float(units.POUND_KG)


def _row(name: str, method: str, case: Case, best_lb: float | None, repeat: int) -> list[str]:
    """One table row: the method's nominal flight of the definition."""
    try:
        run_method(method, case)  # builds, nominal solutions: not timed
        walls = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            r = run_method(method, case)
            walls.append(time.perf_counter() - t0)
    except RunFailed as exc:
        return [name, method, f"failed: {exc.reason[:80]}", "", "", "", ""]
    s = r.summary
    delta = "" if best_lb is None else f"{s.injected_weight_lb - best_lb:+,.0f} lb"
    return [
        name,
        method,
        "yes" if s.in_target_box else "NO",
        s.end_reason,
        f"{s.injected_weight_lb / LB_PER_KG:,.0f} kg ({s.injected_weight_lb:,.0f} lb)",
        delta,
        f"{statistics.median(walls):.2f} s",
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--names", default="thesis-tsto,centaur-gto,simple-vacuum")
    ap.add_argument("--methods", default=",".join(DEFINITION_METHODS))
    ap.add_argument("--repeat", type=int, default=3)
    docs_table.add_flag(ap)
    args = ap.parse_args()
    stamp = docs_table.Stamp.now() if args.write_docs else None
    rows = []
    for name in args.names.split(","):
        loaded = resolve(name)
        case = nominal_case(loaded.definition, loaded.digest) or Case()
        best_lb = None
        # optimize first: the others are compared with its injected mass
        for method in sorted(args.methods.split(","), key=lambda m: m != "optimize"):
            if method not in METHODS:
                raise SystemExit(f"--methods: {method}: not a method ({', '.join(METHODS)})")
            why = refusal(method, loaded.definition, loaded.digest)
            if why is not None:
                rows.append([name, method, f"refused: {why[:80]}", "", "", "", ""])
            else:
                rows.append(_row(name, method, case, best_lb, args.repeat))
                if method == "optimize" and rows[-1][2] == "yes":
                    best_lb = run_method("optimize", case).summary.injected_weight_lb
            print(" | ".join(rows[-1]), flush=True)
    header = ["definition", "method", "in box", "end", "injected mass", "vs optimize", "per run"]
    if stamp is not None:
        docs_table.write(
            "bench_definition_methods",
            "Every method on the shipped definitions",
            stamp,
            header,
            rows,
            (
                "the nominal case of each definition, default settings (1 s flight step; the "
                "shipped NN model trained on that definition)",
                "vs optimize: injected mass less optimize's on the same case",
                "per run: median wall time of the repeats, after one untimed run (builds, the "
                "nominal optimum, the guidance computer's nominal solve)",
            ),
        )


if __name__ == "__main__":
    main()
