"""A bit-for-bit fingerprint of every method's flight of the thesis definition.

For each method and case (the nominal case and three dispersed cases of `sample_case`), the
MECO summary, what `ascent fly` reports beyond it and the full time histories, with every float
written as `float.hex` (wall and solve times left out). Prints one digest per method and writes
the whole as JSON; `--compare OLD.json` reports which entries differ.

    python -m bench.fingerprint --out /tmp/fp-before.json
    python -m bench.fingerprint --out /tmp/fp-after.json --compare /tmp/fp-before.json
"""

import argparse
import hashlib
import json
import sys
from typing import Any

from sim_core.sim.case import Case
from sim_core.uncertainty.dispersions import Dispersions, sample_case
from worker.definitions import DEFINITION_METHODS as THESIS_METHODS  # the built-in methods
from worker.execution.methods import METHODS, MethodSettings, RunFailed

DISPERSED = (1, 2, 3)  # case indices of `sample_case(Dispersions(), seed=1, ..., n_cases=100)`
TIMING = ("wall_time_s", "solve_time_s")  # keys whose values depend on the machine, not the math
PLACES = (
    "_path",
)  # keys naming where a file lies (e.g. nn_model_path): the checkout's, not the math


def hexed(value: Any) -> Any:
    """`value` with every float as its `float.hex`, timing and file-place keys dropped."""
    if isinstance(value, float):
        return value.hex()
    if isinstance(value, dict):
        return {k: hexed(v) for k, v in value.items() if not k.endswith(TIMING + PLACES)}
    if isinstance(value, list | tuple):
        return [hexed(v) for v in value]
    return value


def cases() -> dict[str, Case]:
    """The nominal case and the dispersed ones, by label."""
    out = {"nominal": Case()}
    for k in DISPERSED:
        out[f"dispersed-{k}"] = sample_case(Dispersions(), seed=1, index=k, n_cases=100).case
    return out


def fly_one(method: str, case: Case) -> Any:
    """One flight's fingerprint: what `ascent fly --json` prints, plus the histories."""
    m = METHODS[method]
    try:
        result = m.fly(case, MethodSettings(), None)
    except RunFailed as exc:
        return {"run_failed": exc.reason, "details": hexed(exc.details)}
    summary = result.summary.model_dump() | {"method": result.method} | m.notes(result)
    return {
        "summary": hexed(summary),
        "details": hexed(json.loads(json.dumps(result.details, default=str))),
        "history": hexed(result.history.model_dump()),
    }


def digest(entry: Any) -> str:
    return hashlib.sha256(json.dumps(entry, sort_keys=True).encode()).hexdigest()[:16]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="the JSON fingerprint to write")
    ap.add_argument("--compare", help="a fingerprint to compare with")
    ap.add_argument("--methods", default=",".join(THESIS_METHODS), help="comma-separated")
    args = ap.parse_args(argv)
    flights = cases()
    fp: dict[str, dict[str, Any]] = {}
    for method in args.methods.split(","):
        fp[method] = {label: fly_one(method, case) for label, case in flights.items()}
        print(f"{method:12s} {digest(fp[method])}", flush=True)
    with open(args.out, "w") as f:
        json.dump(fp, f, indent=1, sort_keys=True)
    if not args.compare:
        return 0
    with open(args.compare) as f:
        old = json.load(f)
    bad = [
        f"{m}/{label}"
        for m in fp
        for label in fp[m]
        if digest(fp[m][label]) != digest(old.get(m, {}).get(label))
    ]
    print("identical" if not bad else "DIFFERENT: " + ", ".join(bad))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
