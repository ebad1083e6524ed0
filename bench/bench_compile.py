"""What compiled code costs: a cold build, a warm start, per-call times, and the alternatives.

    python -m bench.bench_compile                 # warm start of `ascent fly --json`, per-call
    python -m bench.bench_compile --cold          # + `ascent build` into an empty cache
    python -m bench.bench_compile --cold-each     # + each library built alone: CPU per library
    python -m bench.bench_compile --alternatives  # + the table NLP built other ways
    python -m bench.bench_compile --write-docs    # + the table as docs/results/bench_compile.md

--cold builds everything a campaign can need (`ascent build`, 2 jobs) into an empty temporary
ASCENT_CACHE_DIR and prints the total wall and CPU time and each library's wall time, with the
load average before and after (the machine is shared: CPU times are the honest figures).
--cold-each builds each library alone, one after the other, into another empty directory and
prints its CPU time (compiler included), then the wall time two idle cores would take for the
lot (the libraries' CPU times scheduled on 2 cores in `ascent build`'s order, plus the probe).

--alternatives builds the table NLP (thesis 4.1, one RK4 step of ~10 s per step) several ways
into a temporary directory and prints, per way, each library's C size and compiler CPU, the
derivatives' CPU time per call and one solve from a perturbed nominal:

- `step` (what sim_core does): one RK4 step function (`FlightModel.rk4`) called once per step,
  the right-hand side with the aero spline as one MX call (`FlightModel.rhs`);
- `unrolled`: the RK4 stages written out in the NLP's graph, the right-hand side one SX
  function that calls the spline (sim_core's former form: minutes of gcc per Hessian);
- `step-sx-spline`: the step function around that SX right-hand side;
- `unrolled-mx-spline`: the stages written out, around sim_core's right-hand side;
- `mapaccum`: sim_core's step function `mapaccum`ed over the steps;
- `multiple-shooting`: every step's state a variable, sim_core's step `map`ped (C sizes only: its
  Jacobian and Hessian come to tens of MB of C).

--write-docs writes the cold build (with --cold), the warm start and the per-call times,
stamped, as docs/results/bench_compile.md (bench/docs_table.py).
"""

import argparse
import heapq
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from bench import docs_table
from worker.execution.build import build_order

ASCENT = [sys.executable, "-m", "service.cli"]
WAYS = ("step", "unrolled", "step-sx-spline", "unrolled-mx-spline", "mapaccum", "multiple-shooting")


def _children_cpu() -> float:
    t = os.times()
    return t.children_user + t.children_system


def _cpu_run(
    cmd: list[str], env: dict[str, str] | None = None
) -> tuple[float, float, subprocess.CompletedProcess[str]]:
    """(wall [s], CPU of the child and its children [s], its outcome) of one command."""
    t0, c0 = time.perf_counter(), _children_cpu()
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
    return time.perf_counter() - t0, _children_cpu() - c0, out


def _load() -> str:
    return "load average " + ", ".join(f"{x:.1f}" for x in os.getloadavg())


def cold_build() -> list[object]:
    """A cold `ascent build` into an empty cache; -> its table row."""
    with tempfile.TemporaryDirectory(prefix="ascent_cold_") as cache:
        env = os.environ | {"ASCENT_CACHE_DIR": cache}
        print(f"cold build: ascent build --jobs 2 into {cache} ({_load()})")
        wall, cpu, out = _cpu_run([*ASCENT, "build", "--jobs", "2"], env)
        for line in out.stderr.splitlines():
            print("  " + line)
        size = sum(p.stat().st_size for p in Path(cache).glob("*.so")) / 1e6
        n = len(list(Path(cache).glob("*.so")))
        print(
            f"cold build total: {wall:.1f} s wall, {cpu:.1f} s CPU (all processes), "
            f"{size:.1f} MB of libraries ({_load()})"
        )
    return [
        f"cold `ascent build --jobs 2` ({n} libraries, {size:.1f} MB)",
        f"{wall:.1f} s",
        f"{cpu:.1f} s",
    ]


def cold_each(jobs: int = 2) -> None:
    """Each missing library built alone (its CPU time), then the 2-core schedule of them."""
    with tempfile.TemporaryDirectory(prefix="ascent_each_") as cache:
        env = os.environ | {"ASCENT_CACHE_DIR": cache}
        probe = "import worker.execution.build as b, json; print(json.dumps(b.probe()))"
        wall, probe_cpu, out = _cpu_run([sys.executable, "-c", probe], env)
        todo: dict[str, str] = json.loads(out.stdout.splitlines()[-1])
        print(f"each library alone into {cache}: {len(todo)} libraries ({_load()})")
        print(f"  probe: {probe_cpu:.1f} s CPU, {wall:.1f} s wall")
        cpu: dict[str, float] = {}
        for name, method in todo.items():
            code = (
                "import worker.execution.build as b; "
                f"print(b.build_one({name!r}, {method!r}).status)"
            )
            w, c, _ = _cpu_run([sys.executable, "-c", code], env)
            cpu[name] = c
            print(f"  {name:30s} {c:6.1f} s CPU {w:6.1f} s wall", flush=True)
        order = build_order(todo)  # ascent build's
        ends = [0.0] * jobs
        for name in order:
            heapq.heappush(ends, heapq.heappop(ends) + cpu[name])
        total = sum(cpu.values())
        print(
            f"  all: {total:.1f} s CPU; on {jobs} idle cores about {probe_cpu + max(ends):.0f} s "
            f"wall (probe + the libraries scheduled in build order); longest "
            f"{max(cpu, key=cpu.__getitem__)} {max(cpu.values()):.1f} s"
        )


def warm_start(n: int) -> list[object]:
    """`ascent fly --json` n times, the cache warm; -> its table row (medians)."""
    walls, cpus = [], []
    for _ in range(n):
        wall, cpu, _ = _cpu_run([*ASCENT, "fly", "--json"])
        walls.append(wall)
        cpus.append(cpu)
    wall, cpu = statistics.median(walls), statistics.median(cpus)
    print(
        f"warm `ascent fly --json` (openloop, 1 s steps), {n} calls: median {wall:.2f} s "
        f"wall, {cpu:.2f} s CPU"
    )
    return [f"warm `ascent fly --json`, median of {n}", f"{wall:.2f} s", f"{cpu:.2f} s"]


def _per_call(fn: Any, *args: Any, n: int = 20) -> float:
    fn(*args)
    t0 = time.process_time()
    for _ in range(n):
        fn(*args)
    return (time.process_time() - t0) / n


def _stats_line(st: dict[str, Any]) -> str:
    parts = []
    for k in ("nlp_grad_f", "nlp_jac_g", "nlp_hess_l"):
        if st.get("n_call_" + k):
            parts.append(f"{k[4:]} {st['t_proc_' + k] / st['n_call_' + k] * 1e3:.2f} ms")
    return ", ".join(parts)


def per_call() -> list[list[object]]:
    """CPU per call of the hot paths; -> table rows."""
    import numpy as np

    from sim_core.methods import optimize, pc, table_nlp
    from sim_core.methods.table_limits import THESIS_LIMITS
    from sim_core.models import constants as C
    from sim_core.sim import flight
    from sim_core.sim.case import Case

    case = Case()
    p = case.parameters()
    m = flight.table_model()
    sp = np.radians(C.ALPHA_TABLE_NOMINAL_DEG)
    fly_t = _per_call(m.fly, case.initial_state(), sp, C.MECO_VELOCITY_NOMINAL_FPS, p, 1.0)
    print(f"per call (CPU): open-loop flight at 1 s steps {fly_t * 1e3:.1f} ms")
    prob = table_nlp.problem()
    nom = optimize.nominal_optimum()
    t = _per_call(
        prob.solve, "optimize", nom.z + 0.01, nom.p, prob.bounds(THESIS_LIMITS), THESIS_LIMITS, n=3
    )
    st = prob.optimizer.stats()
    print(
        f"per call (CPU): table NLP solve from a perturbed nominal {t:.3f} s "
        f"({st['iter_count']} iterations; per call: {_stats_line(st)})"
    )
    il = pc.inner_loop()
    sol = pc.nominal_solution()
    x0 = case.initial_state()
    t_pc = _per_call(il.evaluate, x0, 0.0, 0.0, sol.z, n=50)  # eval keeps the last: uncached
    print(f"per call (CPU): pc inner-loop evaluation (targets + Jacobian) {t_pc * 1e3:.2f} ms")
    return [
        ["open-loop flight at 1 s steps, per call", "", f"{fly_t * 1e3:.1f} ms"],
        [
            f"table NLP solve from a perturbed nominal ({st['iter_count']} iterations)",
            "",
            f"{t:.3f} s ({_stats_line(st)} per call)",
        ],
        ["pc inner-loop evaluation (targets + Jacobian), per call", "", f"{t_pc * 1e3:.2f} ms"],
    ]


# --- the alternatives -------------------------------------------------------------------------


def _table_nlp(way: str) -> dict[str, Any]:
    """The table NLP's dict built `way`."""
    import casadi as ca

    from sim_core.methods import table_nlp
    from sim_core.models import targets
    from sim_core.models.atmosphere import profile
    from sim_core.models.dynamics import N_SCALARS, N_STATE, PLANET, atmosphere_at
    from sim_core.sim import flight
    from sim_core.sim.rk4 import rk4_step

    prob = table_nlp.problem()
    model = flight.table_model()
    n = prob.n_steps
    z = ca.MX.sym("z", table_nlp.N_Z)
    p = ca.MX.sym("p", table_nlp.N_P)
    x0, mult = p[:N_STATE], p[N_STATE : N_STATE + N_SCALARS]
    atm = p[N_STATE + N_SCALARS : N_STATE + N_SCALARS + profile.N_PARAMETERS]
    alpha, h = z[: table_nlp.N_ALPHA], z[table_nlp.N_ALPHA] * table_nlp.T_SCALE_S / n
    # one SX function calling the spline (`rhs`), or the spline as one MX call (`rhs_ad`)
    rhs = model.rhs if way in ("unrolled", "step-sx-spline") else model.rhs_ad
    xm, spm, hm = ca.MX.sym("x", N_STATE), ca.MX.sym("sp", table_nlp.N_ALPHA), ca.MX.sym("h")
    mm, am = ca.MX.sym("m", N_SCALARS), ca.MX.sym("a", profile.N_PARAMETERS)

    def f(xx: Any) -> Any:
        return rhs(xx, spm, mm, atmosphere_at(xx, am, mm))

    step = ca.Function("rk4_alt", [xm, spm, hm, mm, am], [rk4_step(f, xm, hm)])
    if way in ("unrolled", "unrolled-mx-spline"):
        x = x0
        for _ in range(n):
            x = rk4_step(lambda xx: rhs(xx, alpha, mult, atmosphere_at(xx, atm, mult)), x, h)
    elif way in ("step", "step-sx-spline"):
        x = x0
        for _ in range(n):
            x = (model.rk4 if way == "step" else step)(x, alpha, h, mult, atm)
    elif way == "mapaccum":
        x = model.rk4.mapaccum("chain", n)(x0, alpha, h, mult, atm)[:, -1]
    else:  # multiple shooting: the states after each step are variables, the defects = 0
        xk = ca.MX.sym("xk", N_STATE, n)
        nxt = model.rk4.map(n)(ca.horzcat(x0, xk[:, :-1]), alpha, h, mult, atm)
        x = xk[:, -1]
    bias = p[table_nlp.N_P - 4 :]
    g = ca.vertcat(targets.PLANET_TARGETS(x, mult[PLANET]) + bias, ca.norm_2(x[3:6]))
    nlp = {"x": z, "p": p, "f": -x[6] / table_nlp.W_SCALE_LB, "g": g / table_nlp.G_SCALE}
    if way == "multiple-shooting":
        nlp |= {"x": ca.vertcat(z, ca.vec(xk)), "g": ca.vertcat(nlp["g"], ca.vec(nxt - xk))}
    return nlp


def _compile(fns: list[Any], lib_dir: str, name: str, build: bool) -> tuple[str, float, int]:
    """(library path, compiler CPU [s], C size [bytes]) of fns, at sim_core's flags."""
    import casadi as ca

    from sim_core.compiled import codegen

    cg = ca.CodeGenerator(name + ".c", {"with_header": False})
    for fn in fns:
        cg.add(fn)
    src = cg.generate(lib_dir + os.sep)
    size = os.path.getsize(src)
    if not build:
        return "", 0.0, size
    flags = list(codegen.CFLAGS)
    if size > codegen.BIG_SOURCE_BYTES:
        flags[0] = "-O1"
    lib = os.path.join(lib_dir, name + ".so")
    c0 = _children_cpu()
    subprocess.run([codegen.compiler() or "cc", *flags, src, "-o", lib, "-lm"], check=True)
    return lib, _children_cpu() - c0, size


def alternatives(ways: list[str]) -> None:
    import casadi as ca

    from sim_core.methods import optimize, table_nlp
    from sim_core.methods.table_limits import THESIS_LIMITS

    prob = table_nlp.problem()
    nom = optimize.nominal_optimum()
    for way in ways:
        with tempfile.TemporaryDirectory() as lib_dir:
            print(f"table NLP, {way} ({_load()}):", flush=True)
            nlp = _table_nlp(way)
            build = way != "multiple-shooting"
            base = ca.nlpsol("alt", "ipopt", nlp, prob.opts)
            fg = ca.Function(
                "alt_fg", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]], ["x", "p"], ["f", "g"]
            )
            parts: dict[str, Any] = {}
            total = 0.0
            for key, fns in (
                ("fg", [fg, fg.reverse(1)]),
                ("grad_f", [base.get_function("nlp_grad_f")]),
                ("jac_g", [base.get_function("nlp_jac_g")]),
                ("hess_lag", [base.get_function("nlp_hess_l")]),
            ):
                lib, cpu, size = _compile(fns, lib_dir, fns[0].name(), build)
                total += cpu
                if build:
                    parts[key] = ca.external(fns[0].name(), lib)
                print(
                    f"  {fns[0].name():12s} {size / 1e3:7.0f} kB of C"
                    + (f", cc {cpu:6.1f} s CPU" if build else ""),
                    flush=True,
                )
            if not build:
                continue
            print(f"  compiler CPU, the 4 libraries: {total:.1f} s")
            fg_c = parts.pop("fg")
            solver = ca.nlpsol("alt_c", "ipopt", fg_c, prob.opts | parts | {"calc_lam_p": False})
            z0 = nom.z + 0.01
            lo, hi = prob.bounds(THESIS_LIMITS)
            lbg, ubg = prob.constraint_bounds(THESIS_LIMITS)
            t0 = time.process_time()
            sol = solver(x0=z0, p=nom.p, lbx=lo, ubx=hi, lbg=lbg, ubg=ubg)
            t = time.process_time() - t0
            st = solver.stats()
            w = -float(sol["f"]) * table_nlp.W_SCALE_LB
            print(
                f"  solve from a perturbed nominal: {st['return_status']}, "
                f"{st['iter_count']} it, {t:.3f} s CPU, W {w:.4f} lb "
                f"(nominal optimum {nom.weight_lb:.4f} lb); per call: {_stats_line(st)}"
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cold", action="store_true", help="also time a cold `ascent build`")
    ap.add_argument("--cold-each", action="store_true", help="also build each library alone")
    ap.add_argument(
        "--alternatives",
        nargs="*",
        metavar="WAY",
        choices=WAYS,
        help=f"also build the table NLP these ways (default: all of {', '.join(WAYS)})",
    )
    ap.add_argument("--calls", type=int, default=5, help="warm `ascent fly` calls")
    docs_table.add_flag(ap)
    args = ap.parse_args()
    stamp = docs_table.Stamp.now() if args.write_docs else None
    print(f"{_load()} on {os.cpu_count()} cores (a loaded machine: see CPU times)")
    rows = []
    if args.cold:
        rows.append(cold_build())
    if args.cold_each:
        cold_each()
    rows.append(warm_start(args.calls))
    rows += per_call()
    if stamp:
        docs_table.write(
            "bench_compile",
            "What compiled code costs",
            stamp,
            ["what", "wall", "CPU"],
            rows,
            [
                "the cold build goes into an empty temporary ASCENT_CACHE_DIR; CPU counts every "
                "process (the compilers included)",
                "per-call times are CPU times in this process, the cache warm",
            ],
        )
    if args.alternatives is not None:
        alternatives(args.alternatives or list(WAYS))


if __name__ == "__main__":
    main()
