"""What compiled code costs: a cold build, a warm start, per-call times, and the alternatives.

    python -m bench.bench_compile                 # warm start of `ascent fly --json`, per-call
    python -m bench.bench_compile --cold          # + `ascent build` into an empty cache
    python -m bench.bench_compile --alternatives  # + the table NLP's chain built other ways

--cold builds everything a campaign can need (`ascent build`, 2 jobs) into an empty temporary
ASCENT_CACHE_DIR and prints the total and each library's time. --alternatives builds the table
NLP (thesis 4.1) three ways into a temporary directory and prints, per way, the C size, the
compiler's CPU time and each derivative's time per call, and one nominal solve:
`unrolled` (what sim_core does: the RK4 steps unrolled in the MX graph), `mapaccum` (the step
as one function mapped over the steps), `external-step` (the step compiled once with its
derivatives, called from the NLP graph as an external). CPU times are the honest figures on a
shared machine; wall times are printed beside them.
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ASCENT = [sys.executable, "-m", "service.cli"]


def _cpu_run(cmd: list[str], env: dict[str, str] | None = None) -> tuple[float, float, str]:
    """(wall [s], CPU of the child [s], stderr) of one command."""
    t0, c0 = time.perf_counter(), os.times()
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
    c1 = os.times()
    cpu = (c1.children_user - c0.children_user) + (c1.children_system - c0.children_system)
    return time.perf_counter() - t0, cpu, out.stderr


def cold_build() -> None:
    with tempfile.TemporaryDirectory(prefix="ascent_cold_") as cache:
        env = os.environ | {"ASCENT_CACHE_DIR": cache}
        print(f"cold build: ascent build --jobs 2 into {cache}")
        wall, cpu, err = _cpu_run([*ASCENT, "build", "--jobs", "2"], env)
        for line in err.splitlines():
            print("  " + line)
        size = sum(p.stat().st_size for p in Path(cache).glob("*.so")) / 1e6
        print(
            f"cold build total: {wall:.1f} s wall, {cpu:.1f} s CPU (all processes), "
            f"{size:.1f} MB of libraries"
        )


def warm_start(n: int) -> None:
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


def _per_call(fn: Any, *args: Any, n: int = 20) -> float:
    fn(*args)
    t0 = time.process_time()
    for _ in range(n):
        fn(*args)
    return (time.process_time() - t0) / n


def per_call() -> None:
    import numpy as np

    from sim_core.methods import optimize, pc
    from sim_core.models import constants as C
    from sim_core.sim import flight
    from sim_core.sim.case import Case

    case = Case()
    p = case.parameters()
    m = flight.table_model()
    sp = np.radians(C.ALPHA_TABLE_NOMINAL_DEG)
    fly_t = _per_call(m.fly, case.initial_state(), sp, C.MECO_VELOCITY_NOMINAL_FPS, p, 1.0)
    print(f"per call (CPU): open-loop flight at 1 s steps {fly_t * 1e3:.1f} ms")
    prob = optimize.problem()
    nom = optimize.nominal_optimum()
    t = _per_call(prob.solve, "optimize", nom.z + 0.01, nom.p, prob.bounds(), n=3)
    print(
        f"per call (CPU): table NLP solve from a perturbed nominal {t:.3f} s "
        f"({prob.optimizer.stats()['iter_count']} iterations)"
    )
    il = pc.inner_loop()
    sol = pc.nominal_solution()
    x0 = case.initial_state()
    t = _per_call(il.eval, x0, 0.0, 0.0, sol.z, n=50)
    print(f"per call (CPU): pc inner-loop evaluation (targets + Jacobian) {t * 1e3:.2f} ms")


# --- the alternatives -------------------------------------------------------------------------


def _table_nlp(way: str, lib_dir: str) -> tuple[dict[str, Any], list[str]]:
    """The table NLP's dict built `way`; with external-step: the compiled step's files."""
    import casadi as ca

    from sim_core.methods import optimize
    from sim_core.models import targets
    from sim_core.models.atmosphere import profile
    from sim_core.models.dynamics import N_MULT, N_STATE, atmosphere_at
    from sim_core.sim import flight
    from sim_core.sim.rk4 import rk4_step

    prob = optimize.problem()
    model = flight.table_model()
    n = prob.n_steps
    z = ca.MX.sym("z", optimize.N_Z)
    p = ca.MX.sym("p", optimize.N_P)
    x0, mult = p[:N_STATE], p[N_STATE : N_STATE + N_MULT]
    atm = p[N_STATE + N_MULT : N_STATE + N_MULT + profile.N_PARAMETERS]
    alpha, h = z[: optimize.N_ALPHA], z[optimize.N_ALPHA] * optimize.T_SCALE_S / n
    xs, sps, hs = ca.MX.sym("x", N_STATE), ca.MX.sym("sp", optimize.N_ALPHA), ca.MX.sym("h")
    ms, ats = ca.MX.sym("m", N_MULT), ca.MX.sym("a", profile.N_PARAMETERS)

    def f(xx: Any) -> Any:
        return model.rhs(xx, sps, ms, atmosphere_at(xx, ats))

    step = ca.Function("rk4_step", [xs, sps, hs, ms, ats], [rk4_step(f, xs, hs)])
    files: list[str] = []
    if way == "unrolled":
        return {
            "x": z,
            "p": p,
            "f": -prob._graph["x"][6] / optimize.W_SCALE_LB,
            "g": prob._graph["g"],
        }, files
    if way == "mapaccum":
        x = step.mapaccum("chain", n)(x0, alpha, h, mult, atm)[:, -1]
    else:  # external-step: the step and the derivatives CasADi asks for, one library
        fns = [step, step.jacobian(), step.reverse(1), step.reverse(1).jacobian()]
        lib, cpu, size = _compile(fns, lib_dir, "rk4_step")
        files.append(f"  external step library: {size / 1e3:.0f} kB of C, cc {cpu:.1f} s CPU")
        ext = ca.external("rk4_step", lib)
        x = x0
        for _ in range(n):
            x = ext(x, alpha, h, mult, atm)
    g = ca.vertcat(targets.TARGETS(x) + p[optimize.N_P - 4 :], ca.norm_2(x[3:6]))
    return {"x": z, "p": p, "f": -x[6] / optimize.W_SCALE_LB, "g": g / optimize.G_SCALE}, files


def _compile(fns: list[Any], lib_dir: str, name: str) -> tuple[str, float, int]:
    """(library path, compiler CPU [s], C size [bytes]) of fns, at sim_core's flags."""
    import casadi as ca

    from sim_core.compiled import codegen

    cg = ca.CodeGenerator(name + ".c", {"with_header": False})
    for fn in fns:
        cg.add(fn)
    src = cg.generate(lib_dir + os.sep)
    size = os.path.getsize(src)
    flags = list(codegen.CFLAGS)
    if size > codegen.BIG_SOURCE_BYTES:
        flags[0] = "-O1"
    lib = os.path.join(lib_dir, name + ".so")
    c0 = os.times()
    subprocess.run([codegen.compiler() or "cc", *flags, src, "-o", lib, "-lm"], check=True)
    c1 = os.times()
    return lib, c1.children_user - c0.children_user + c1.children_system - c0.children_system, size


def alternatives(ways: list[str]) -> None:
    import casadi as ca

    from sim_core.methods import optimize

    prob = optimize.problem()
    nom = optimize.nominal_optimum()
    for way in ways:
        with tempfile.TemporaryDirectory() as lib_dir:
            print(f"table NLP, {way}:")
            nlp, lines = _table_nlp(way, lib_dir)
            for line in lines:
                print(line)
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
                lib, cpu, size = _compile(fns, lib_dir, fns[0].name())
                total += cpu
                parts[key] = ca.external(fns[0].name(), lib)
                print(f"  {fns[0].name():12s} {size / 1e3:7.0f} kB of C, cc {cpu:6.1f} s CPU")
            print(f"  compiler CPU, the 4 libraries: {total:.1f} s")
            fg_c = parts.pop("fg")
            solver = ca.nlpsol("alt_c", "ipopt", fg_c, prob.opts | parts | {"calc_lam_p": False})
            z0 = nom.z + 0.01
            lo, hi = prob.bounds()
            t0 = time.process_time()
            sol = solver(x0=z0, p=nom.p, lbx=lo, ubx=hi, lbg=prob.lbg, ubg=prob.ubg)
            t = time.process_time() - t0
            st = solver.stats()
            w = -float(sol["f"]) * optimize.W_SCALE_LB
            print(
                f"  solve from a perturbed nominal: {st['return_status']}, "
                f"{st['iter_count']} it, {t:.3f} s CPU, W {w:.3f} lb "
                f"(nominal optimum {nom.weight_lb:.3f} lb)"
            )
            for k in ("nlp_grad_f", "nlp_jac_g", "nlp_hess_l"):
                if st.get("n_call_" + k):
                    per = st["t_wall_" + k] / st["n_call_" + k] * 1e3
                    print(f"    {k:11s} {per:7.2f} ms per call (wall)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cold", action="store_true", help="also time a cold `ascent build`")
    ap.add_argument(
        "--alternatives",
        nargs="*",
        metavar="WAY",
        help="also build the table NLP these ways (default: all three)",
    )
    ap.add_argument("--calls", type=int, default=5, help="warm `ascent fly` calls")
    args = ap.parse_args()
    load = os.getloadavg()[0]
    print(f"load average {load:.1f} on {os.cpu_count()} cores (a loaded machine: see CPU times)")
    if args.cold:
        cold_build()
    warm_start(args.calls)
    per_call()
    if args.alternatives is not None:
        alternatives(args.alternatives or ["unrolled", "mapaccum", "external-step"])


if __name__ == "__main__":
    main()
