"""Neural-network guidance over dispersed cases, paired with each case's optimum.

    python -m bench.bench_nn [--model MODEL.json ...] [--train] [--cases 100] [--seed 1]
                             [--atmosphere]

Same cases as bench_optimize and bench_guidance (thesis Table 5.1 dispersions, seed 1;
nominal US76 unless --atmosphere), each paired with its optimum (`optimize_case`). With
--train, first runs the whole training pipeline (`ascent nn train`: 125 optimizations as
campaign runs on 2 workers, then Levenberg-Marquardt) and times it (goal: under 5 minutes),
once for the thesis' training set and once for a wider one (initial-state sigmas x 1.5).
For every model, flies the variants of `sim_core.methods.nn.guidance`:

* thesis: the networks and the feasibility bound only (thesis 4.3);
* +retarget: the closing re-target on the inner loop in the last 10 s;
* +guard: and the training-domain guard (predictor-corrector once outside the domain);

and prints per variant: share reaching an orbit (MECO, bound, perigee above 0; thesis 98.2%
"reasonable"), share inside the eq. 4.9 box, mean, min and max injected weight below the
paired optimum (thesis 30 lb; the NN's pitch is not bound to the optimizer's 10-node alpha
table, so it can beat that "optimum" slightly), apsides errors from the middle of the ranges
(thesis +-0.40 nmi perigee, +-0.25 nmi apogee), guard activations, and flight wall and CPU
time per case (goal < 50 ms; the machine is shared, so CPU time is the steadier figure).
--stress also flies 16 cases at 4 sigma, outside the training domain, where the thesis' NN
diverges.
"""

import argparse
import itertools
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from sim_core.methods.nn.guidance import (
    DEFAULT_MODEL_PATH,
    THESIS,
    NNOptions,
    fly_nn,
)
from sim_core.methods.nn.model import NNModel, load_model, save_model
from sim_core.methods.optimize import optimize_case
from sim_core.methods.pc import GuidanceFailed
from sim_core.sim.case import Case
from sim_core.sim.results import HANDOVER_KEY
from sim_core.uncertainty.dispersions import Dispersions, sample_case
from worker.analysis.stats import THESIS_FIGURES
from worker.definitions import THESIS_JUDGING

VARIANTS = {
    "thesis": THESIS,
    "+retarget": NNOptions(domain_guard=False),
    "+guard": NNOptions(),
}


def _train(cases: int, sigma_scale: float, out: Path) -> NNModel:
    from worker.execution.nn_training import train_pipeline

    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        model = train_pipeline(Path(tmp), cases, 431, 2, sigma_scale, log=None)
    save_model(model, out)
    m = model.meta
    print(
        f"training pipeline, sigma x {sigma_scale:g}: {time.perf_counter() - t0:.1f} s on 2 "
        f"workers (optimizations {m['optimize_wall_time_s']:.1f} s, {m['cases_converged']}/"
        f"{m['cases_attempted']} converged; training {m['train_wall_time_s']:.1f} s) "
        f"(goal < 300 s) -> {out}",
        flush=True,
    )
    return model


def _describe(name: str, model: NNModel) -> None:
    print(
        f"model {name}: seed {model.meta['seed']}, {model.meta['cases_converged']} cases, "
        f"sigma x {model.meta['sigma_scale']:g}"
    )
    for k, n in model.nets.items():
        rms = ", ".join(
            f"{o} {a:.4g}/{b:.4g}"
            for o, a, b in zip(n.output_names, n.train_rms, n.validation_rms, strict=True)
        )
        print(
            f"  {k}: {n.info['epochs']} epochs ({n.info['stop_reason']}), RMS train/validation "
            f"{rms}"
        )


STRESS_SIGMA = 4.0


def stress_cases() -> list[Case]:
    """The 8 corners of the initial state at +-4 sigma (Table 5.1), each with nominal and with
    4-sigma adverse thrust and aero (low thrust, high drag and lift): far outside training."""
    k = STRESS_SIGMA
    out = []
    for sa, sv, sg in itertools.product((-1, 1), repeat=3):
        for thr, aero in ((1.0, 1.0), (1 - 0.015 * k, 1 + 0.1 * k)):
            out.append(
                Case(
                    altitude_gd_ft=135_000 + sa * k * 10_000,
                    velocity_r_fps=6_000 + sv * k * 125,
                    flight_path_r_deg=7.5 + sg * k * 1.25,
                    thrust_multiplier=thr,
                    cd_multiplier=aero,
                    cl_multiplier=aero,
                )
            )
    return out


def _stress(models: dict[str, NNModel]) -> list[str]:
    """Orbit / in-box counts on the stress cases, per model and variant (no optimum pairing)."""
    cases = stress_cases()
    rows = []
    for mname, model in models.items():
        for vname, opt in VARIANTS.items():
            orbit = inside = guarded = 0
            for case in cases:
                try:
                    r = fly_nn(case, model, options=opt)
                except GuidanceFailed:
                    continue
                s = r.summary
                orbit += s.perigee_altitude_nmi > 0.0 and np.isfinite(s.apogee_altitude_nmi)
                inside += s.in_target_box
                guarded += HANDOVER_KEY in r.details
            rows.append(
                f"{mname[:14]:14s} {vname:10s} stress ({len(cases)} cases at "
                f"{STRESS_SIGMA:g} sigma): orbit {orbit}, in box {inside}, guard {guarded}"
            )
            print(rows[-1], flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", action="append", help="model file(s) (default: the shipped one)")
    ap.add_argument("--train", action="store_true", help="train (and time) two models first")
    ap.add_argument("--train-cases", type=int, default=125)
    ap.add_argument("--cases", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--atmosphere", action="store_true", help="dispersed atmospheres too")
    ap.add_argument(
        "--stress",
        action="store_true",
        help="also the 16 4-sigma corner cases (outside the training domain)",
    )
    args = ap.parse_args()
    models: dict[str, NNModel] = {}
    if args.train:
        out_dir = Path(tempfile.mkdtemp(prefix="bench-nn-"))
        for scale in (1.0, 1.5):
            models[f"sigma x {scale:g}"] = _train(
                args.train_cases, scale, out_dir / f"nn_sigma{scale:g}.json"
            )
    for path in args.model or ([] if args.train else [str(DEFAULT_MODEL_PATH)]):
        models[Path(path).name] = load_model(path)
    for name, m in models.items():
        _describe(name, m)
    d = Dispersions()
    if not args.atmosphere:
        d = d.model_copy(update={"atmosphere": d.atmosphere.model_copy(update={"enabled": False})})
    cases = [sample_case(d, args.seed, k, args.cases).case for k in range(args.cases)]
    first = next(iter(models.values()))
    for opt in VARIANTS.values():  # one-time builds (compiled inner loop), outside the timings
        fly_nn(cases[0], first, options=opt)
    optimum = []
    for case in cases:
        o = optimize_case(case)
        optimum.append(o.flight.summary.injected_weight_lb if o.converged and o.flight else np.nan)
    print(f"paired optima: {np.isfinite(optimum).sum()}/{len(cases)} converged", flush=True)
    print(
        f"\n{args.cases} cases (seed {args.seed}, atmosphere "
        f"{'dispersed' if args.atmosphere else 'US76'}); thesis NN: {THESIS_FIGURES['nn']}"
    )
    header = (
        f"{'model':14s} {'variant':10s} {'orbit':>6s} {'in box':>7s} {'gap mean':>9s} "
        f"{'gap min':>8s} {'gap max':>8s} {'perigee err':>11s} {'apogee err':>10s} {'guard':>5s} "
        f"{'wall med':>8s} {'wall max':>8s} {'cpu med':>8s}"
    )
    rows = []
    for mname, model in models.items():
        for vname, opt in VARIANTS.items():
            orbit = inside = guarded = 0
            gaps, per, apo, walls, cpus = [], [], [], [], []
            for k, case in enumerate(cases):
                t, c = time.perf_counter(), time.process_time()
                try:
                    r = fly_nn(case, model, options=opt)
                except GuidanceFailed as exc:
                    print(f"  {mname} {vname} case {k}: FAILED {exc.reason}", file=sys.stderr)
                    continue
                finally:
                    walls.append(time.perf_counter() - t)
                    cpus.append(time.process_time() - c)
                s = r.summary
                if s.perigee_altitude_nmi > 0.0 and np.isfinite(s.apogee_altitude_nmi):
                    orbit += 1
                inside += s.in_target_box
                guarded += HANDOVER_KEY in r.details
                gaps.append(optimum[k] - s.injected_weight_lb)
                per.append(s.perigee_altitude_nmi - THESIS_JUDGING.perigee_mid_nmi)
                apo.append(s.apogee_altitude_nmi - THESIS_JUDGING.apogee_mid_nmi)
            n = len(cases)
            g = np.array(gaps)
            g = g[np.isfinite(g)]
            rows.append(
                f"{mname[:14]:14s} {vname:10s} {100 * orbit / n:5.1f}% {100 * inside / n:6.1f}% "
                f"{np.mean(g):7.1f}lb {np.min(g):6.1f}lb {np.max(g):6.1f}lb "
                f"{np.max(np.abs(per)):9.3f}nm "
                f"{np.max(np.abs(apo)):8.3f}nm {guarded:5d} "
                f"{1e3 * statistics.median(walls):6.1f}ms {1e3 * max(walls):6.1f}ms "
                f"{1e3 * statistics.median(cpus):6.1f}ms"
            )
            print(rows[-1], flush=True)
    if args.stress:
        rows += _stress(models)
    print("\n" + header)
    print("\n".join(rows))
    print(
        "thesis NN: orbit 98.2%, in box -, gap 30 lb, perigee +-0.40 nmi, apogee +-0.25 nmi; "
        "goals: 100% orbit and in box, gap < 30 lb, < 50 ms per flight"
    )


if __name__ == "__main__":
    main()
