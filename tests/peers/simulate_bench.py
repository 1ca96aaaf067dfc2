"""Peer benchmark: simulating the seed model "sphere muscle" for 10 s.

What it measures
----------------
Wall time, number of right-hand-side evaluations and relative energy drift
for integrating the seed model (particle of mass m on a sphere of radius R,
muscle A -> P -> B with wrapped length R*acos(uA.uB), spring
V = k/2 (L_tot - L0)^2; x = [theta, phi, theta_dot, phi_dot], parameters
R=1, m=1, k=20, L0=3, A=(2, 0.5, 1), B=(-1.5, 1.5, -1), x0 = [1.2, 0.4,
0.5, -0.8]) over t in [0, 10] s at rtol = atol = 1e-10, along four paths,
back to back in one run on this machine:

  1. sinew, generated Rust + DOP853:
       cargo run --release -q -p sinew-examples --bin simulate_seed -- 1e-10 50
     (its JSON line: median wall of 50 runs, the rhs time as the wall minus a
     replay of the same steps with recorded derivatives (interleaved), the
     drift measured at the accepted steps in a separate untimed run, no
     dense output).  The same CLI run with --backend c (the generated C,
     compiled and loaded) is path 2b.
  2. sinew CLI (compiled tape):
       target/release/sinew simulate examples/models/sphere_muscle.rs
           --rtol 1e-10 --atol 1e-10 --out target/peers-sim/cli
     median over --cli-runs runs of the wall time the CLI prints (the
     integration only); the median wall time of the whole process (model
     parsing, tape compilation, CSV writing) is reported as well.  The CLI
     writes a trajectory every 0.01 s through DOP853's dense output, which
     costs 3 extra rhs evaluations per accepted step.
  3. CasADi: the model written with SX symbols (T and V by hand,
     M = d/dqd grad_qd L, f = grad_q L - (d/dq grad_qd L) qd,
     xdot = [qd; solve(M, f)]), integrated with
     casadi.integrator('F', 'cvodes', dae, 0, [10], opts), opts
     abstol = reltol = 1e-10, linear_multistep_method = 'adams', in two
     variants: nonlinear_solver_iteration = 'functional' (fixed-point, no
     Jacobian; this is the variant of the reference figure 3,382 rhs
     evaluations) and the CasADi default 'newton' (uses a Jacobian; its
     Jacobian evaluations are not counted in nfevals and are listed apart).
     Wall = median of --reps calls F(x0=...), construction excluded.  rhs
     evaluations = F.stats()['nfevals'].  The SX rhs is evaluated by
     CasADi's virtual machine (no code generation / jit).
  4. SciPy solve_ivp(method='DOP853', rtol = atol = 1e-10) on a compiled
     rhs: SymPy 1.14 LagrangesMethod (no simplify) -> sympy.cse over
     [M, f] -> ccode, 2x2 solve by Cramer's rule, gcc -O3 -fPIC -shared,
     loaded with ctypes and called from a small Python wrapper (copies y
     into a fixed buffer, returns a copy of the fixed output buffer).  Wall =
     median of --reps calls of solve_ivp; rhs evaluations = sol.nfev.  The
     time of the wrapper alone (nfev calls at the visited states) is
     reported too, to split the wall time into rhs and integrator.

Energy drift = max over the available sample times of |E(t) - E(0)| / |E(0)|,
E = T + V: sinew prints it (simulate_seed: over the accepted steps; CLI: as
printed); CasADi: at t = 10 and, with a second integrator of the same
options, max over 100 output times 0.1, 0.2, ..., 10; SciPy: over the
accepted steps (sol.t without t_eval, so no dense output is used).

As a sanity check the final states at t = 10 of CasADi, SciPy and the sinew
CLI (last row of trajectory.csv) are compared.

How to run (from the repository root)
-------------------------------------
    python3 tests/peers/simulate_bench.py [--reps 11] [--cli-runs 10]

Requirements: Rust toolchain (cargo), gcc, Python 3 with
`pip install sympy==1.14.0 scipy numpy casadi`.  Build artefacts go to
target/peers-sim/; the table is printed and written to
tests/peers/simulate_bench_results.txt.
"""

import argparse
import csv
import ctypes
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
BUILD = os.path.join(ROOT, "target", "peers-sim")
RESULTS = os.path.join(HERE, "simulate_bench_results.txt")
MODEL = os.path.join("examples", "models", "sphere_muscle.rs")

PARAM_NAMES = ["R", "m", "k", "L0", "Ax", "Ay", "Az", "Bx", "By", "Bz"]
DEFAULTS = [1.0, 1.0, 20.0, 3.0, 2.0, 0.5, 1.0, -1.5, 1.5, -1.0]
STATE_NAMES = ["theta", "phi", "theta_dot", "phi_dot"]
X0 = [1.2, 0.4, 0.5, -0.8]
T_END = 10.0
TOL = 1e-10
CC = "gcc"
CFLAGS = ["-O3", "-fPIC", "-shared"]


def run(cmd, **kw):
    """Run a command from the repository root, fail loudly."""
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, **kw)
    if r.returncode != 0:
        sys.stderr.write(r.stdout + r.stderr)
        raise SystemExit("command failed: %s" % " ".join(cmd))
    return r


# --------------------------------------------------------------------------
# 1. sinew: generated Rust + DOP853
# --------------------------------------------------------------------------

def bench_sinew_rust():
    cmd = ["cargo", "run", "--release", "-q", "-p", "sinew-examples",
           "--bin", "simulate_seed", "--", "%g" % TOL, "50"]
    out = run(cmd).stdout
    line = [l for l in out.splitlines() if l.strip().startswith("{")][-1]
    d = json.loads(line)
    d["cmd"] = " ".join(cmd)
    return d


# --------------------------------------------------------------------------
# 2. sinew CLI
# --------------------------------------------------------------------------

CLI_LINE = re.compile(
    r"(?P<steps>\d+) steps \((?P<rej>\d+) rejected\), (?P<nfev>\d+) rhs evaluations, "
    r"max relative energy drift (?P<drift>[0-9.eE+-]+), (?P<ms>[0-9.]+) ms")


def bench_sinew_cli(runs, backend="tape"):
    run(["cargo", "build", "--release", "--bin", "sinew"])
    target = os.environ.get("CARGO_TARGET_DIR") or os.path.join(ROOT, "target")
    exe = os.path.join(target, "release", "sinew")
    outdir = os.path.join(BUILD, "cli-" + backend)
    os.makedirs(outdir, exist_ok=True)
    cmd = [exe, "simulate", MODEL, "--rtol", "%g" % TOL, "--atol", "%g" % TOL,
           "--backend", backend, "--out", outdir]
    printed, proc = [], []
    m = None
    for _ in range(runs):
        t0 = time.perf_counter()
        r = run(cmd)
        proc.append(time.perf_counter() - t0)
        m = CLI_LINE.search(r.stdout + r.stderr)
        if not m:
            raise SystemExit("cannot parse sinew CLI output:\n" + r.stdout + r.stderr)
        printed.append(float(m.group("ms")))
    with open(os.path.join(outdir, "trajectory.csv")) as fh:
        rows = list(csv.DictReader(fh))
    last = rows[-1]
    xf = [float(last[n]) for n in STATE_NAMES]
    return dict(steps=int(m.group("steps")), rejected=int(m.group("rej")),
                nfev=int(m.group("nfev")), drift=float(m.group("drift")),
                wall_ms=statistics.median(printed), wall_min=min(printed),
                wall_max=max(printed), proc_ms=statistics.median(proc) * 1e3,
                t_last=float(last["t"]), xf=xf, runs=runs,
                line=m.group(0),
                cmd="target/release/sinew simulate %s --rtol %g --atol %g --backend %s --out %s"
                % (MODEL, TOL, TOL, backend, os.path.relpath(outdir, ROOT)))


# --------------------------------------------------------------------------
# 3. CasADi cvodes
# --------------------------------------------------------------------------

def casadi_model():
    import casadi as ca
    x = ca.SX.sym("x", 4)
    th, ph, thd, phd = x[0], x[1], x[2], x[3]
    R, m, k, L0, Ax, Ay, Az, Bx, By, Bz = DEFAULTS
    q = ca.vertcat(th, ph)
    qd = ca.vertcat(thd, phd)
    P = R * ca.vertcat(ca.sin(th) * ca.cos(ph), ca.sin(th) * ca.sin(ph), ca.cos(th))
    Pd = ca.mtimes(ca.jacobian(P, q), qd)
    T = m / 2 * ca.dot(Pd, Pd)
    A = ca.DM([Ax, Ay, Az])
    B = ca.DM([Bx, By, Bz])
    uA = A / ca.norm_2(A)
    uB = B / ca.norm_2(B)
    L_tot = ca.norm_2(P - A) + R * ca.acos(ca.dot(uA, uB)) + ca.norm_2(P - B)
    V = k / 2 * (L_tot - L0) ** 2
    L = T - V
    dL_dqd = ca.gradient(L, qd)
    M = ca.jacobian(dL_dqd, qd)
    f = ca.gradient(L, q) - ca.mtimes(ca.jacobian(dL_dqd, q), qd)
    xdot = ca.vertcat(qd, ca.solve(M, f))
    energy = ca.Function("E", [x], [T + V])
    return x, xdot, energy


def bench_casadi(reps):
    import casadi as ca
    import numpy as np
    x, xdot, energy = casadi_model()
    dae = {"x": x, "ode": xdot}
    e0 = float(energy(X0))
    grid100 = [T_END * i / 100 for i in range(1, 101)]
    out = dict(version=ca.__version__, variants=[])
    for iteration in ["functional", "newton"]:
        opts = {"abstol": TOL, "reltol": TOL, "linear_multistep_method": "adams",
                "nonlinear_solver_iteration": iteration}
        t0 = time.perf_counter()
        F = ca.integrator("F", "cvodes", dae, 0.0, [T_END], opts)
        t_build = time.perf_counter() - t0
        F(x0=X0)  # warm-up
        times, rhs_wall = [], []
        for _ in range(reps):
            t0 = time.perf_counter()
            r = F(x0=X0)
            times.append(time.perf_counter() - t0)
            st = F.stats()
            rhs_wall.append(st.get("t_wall_daeF", float("nan")))
        xf = [float(v) for v in np.array(r["xf"]).ravel()]
        drift_final = abs(float(energy(xf)) - e0) / abs(e0)
        G = ca.integrator("G", "cvodes", dae, 0.0, grid100, opts)
        xs = np.array(G(x0=X0)["xf"])
        gst = G.stats()
        drift_grid = max(abs(float(energy(xs[:, j])) - e0) / abs(e0)
                         for j in range(xs.shape[1]))
        out["variants"].append(dict(
            iteration=iteration, wall_ms=statistics.median(times) * 1e3,
            wall_min=min(times) * 1e3, wall_max=max(times) * 1e3,
            nfev=int(st["nfevals"]), njac=int(st.get("n_call_jacF", 0)),
            nsteps=int(st["nsteps"]), netfails=int(st["netfails"]),
            rhs_ms=statistics.median(rhs_wall) * 1e3,
            drift_final=drift_final, drift_grid=drift_grid,
            nfev_grid=int(gst["nfevals"]), xf=xf, build_s=t_build))
    return out


# --------------------------------------------------------------------------
# 4. SciPy DOP853 on a SymPy-generated, gcc-compiled rhs
# --------------------------------------------------------------------------

def gen_sympy_c(path):
    import sympy as sp
    from sympy.physics.mechanics import (
        LagrangesMethod, Lagrangian, Particle, Point, ReferenceFrame,
        dynamicsymbols,
    )
    from sympy.printing.c import C99CodePrinter

    t0 = time.perf_counter()
    theta, phi = dynamicsymbols("theta phi")
    R, m, k, L0, Ax, Ay, Az, Bx, By, Bz = sp.symbols(PARAM_NAMES)
    N = ReferenceFrame("N")
    O = Point("O")
    O.set_vel(N, 0)
    P = O.locatenew(
        "P",
        R * sp.sin(theta) * sp.cos(phi) * N.x
        + R * sp.sin(theta) * sp.sin(phi) * N.y
        + R * sp.cos(theta) * N.z,
    )
    P.set_vel(N, P.pos_from(O).dt(N))
    A = O.locatenew("A", Ax * N.x + Ay * N.y + Az * N.z)
    B = O.locatenew("B", Bx * N.x + By * N.y + Bz * N.z)
    uA = A.pos_from(O).normalize()
    uB = B.pos_from(O).normalize()

    def mag(v):
        return sp.sqrt(v.dot(v))

    L_tot = mag(P.pos_from(A)) + R * sp.acos(uA.dot(uB)) + mag(P.pos_from(B))
    V = k * sp.Rational(1, 2) * (L_tot - L0) ** 2
    part = Particle("part", P, m)
    part.potential_energy = V
    lm = LagrangesMethod(Lagrangian(N, part), [theta, phi])
    lm.form_lagranges_equations()
    M = lm.mass_matrix
    f = lm.forcing
    T = part.kinetic_energy(N)
    t_derive = time.perf_counter() - t0

    t0 = time.perf_counter()
    th, ph, thd, phd = xs = sp.symbols(STATE_NAMES)
    speeds = {theta.diff(): thd, phi.diff(): phd}
    coords = {theta: th, phi: ph}
    exprs = [e.xreplace(speeds).xreplace(coords) for e in list(M) + list(f)]
    reps, reduced = sp.cse(exprs)
    pr = C99CodePrinter()
    lines = [
        "/* Generated by tests/peers/simulate_bench.py with SymPy %s:" % sp.__version__,
        " * LagrangesMethod (no simplify) -> sympy.cse over [M, f] -> C99CodePrinter,",
        " * 2x2 solve M*qdd = f by Cramer's rule. */",
        "#include <math.h>",
        "",
        "void sympy_rhs(const double *x, const double *p, double *xdot)",
        "{",
    ]
    for i, n in enumerate(STATE_NAMES):
        lines.append("    const double %s = x[%d];" % (n, i))
    for i, n in enumerate(PARAM_NAMES):
        lines.append("    const double %s = p[%d];" % (n, i))
    for s, e in reps:
        lines.append("    const double %s = %s;" % (pr.doprint(s), pr.doprint(e)))
    for n, e in zip(["M00", "M01", "M10", "M11", "f0", "f1"], reduced):
        lines.append("    const double %s = %s;" % (n, pr.doprint(e)))
    lines += [
        "    const double idet = 1.0/(M00*M11 - M01*M10);",
        "    xdot[0] = theta_dot;",
        "    xdot[1] = phi_dot;",
        "    xdot[2] = (f0*M11 - M01*f1)*idet;",
        "    xdot[3] = (M00*f1 - M10*f0)*idet;",
        "}",
        "",
    ]
    with open(path, "w") as fh:
        fh.write("\n".join(lines))
    t_codegen = time.perf_counter() - t0

    # Energy for the drift (evaluated in Python, outside the timed region).
    subs = dict(zip(sp.symbols(PARAM_NAMES), DEFAULTS))
    E = (T + V).xreplace(speeds).xreplace(coords).xreplace(subs)
    energy = sp.lambdify([xs], E, "math")
    return dict(version=sp.__version__, derive_s=t_derive, codegen_s=t_codegen,
                n_cse=len(reps), energy=energy)


def bench_scipy(reps):
    import numpy as np
    import scipy
    from scipy.integrate import solve_ivp

    os.makedirs(BUILD, exist_ok=True)
    src = os.path.join(BUILD, "sympy_rhs.c")
    lib = os.path.join(BUILD, "libsympy_rhs.so")
    gen = gen_sympy_c(src)
    cc_cmd = [CC] + CFLAGS + [src, "-o", lib, "-lm"]
    run(cc_cmd)
    so = ctypes.CDLL(lib)
    cfun = so.sympy_rhs
    cfun.argtypes = [ctypes.c_void_p] * 3
    cfun.restype = None
    # Fixed buffers with their addresses taken once: building ctypes
    # pointers per call (y.ctypes.data_as) costs ~13 us, this ~1.7 us.
    p = np.array(DEFAULTS, dtype=np.float64)
    ybuf, xdbuf = np.empty(4), np.empty(4)
    p_ptr, y_ptr, xd_ptr = p.ctypes.data, ybuf.ctypes.data, xdbuf.ctypes.data

    def rhs(t, y):
        ybuf[:] = y
        cfun(y_ptr, p_ptr, xd_ptr)
        return xdbuf.copy()  # solve_ivp keeps the returned array

    def solve():
        return solve_ivp(rhs, (0.0, T_END), X0, method="DOP853", rtol=TOL, atol=TOL)

    solve()  # warm-up
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        sol = solve()
        times.append(time.perf_counter() - t0)
    if not sol.success:
        raise SystemExit("solve_ivp failed: " + sol.message)

    # The wrapper alone at the visited states (recorded in one extra solve).
    visited = []

    def rec(t, y):
        visited.append(np.array(y, dtype=np.float64))
        return rhs(t, y)

    solve_ivp(rec, (0.0, T_END), X0, method="DOP853", rtol=TOL, atol=TOL)
    rhs_times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        for y in visited:
            rhs(0.0, y)
        rhs_times.append(time.perf_counter() - t0)

    energy = gen["energy"]
    e0 = energy(X0)
    drift = max(abs(energy(sol.y[:, j]) - e0) / abs(e0) for j in range(sol.y.shape[1]))
    return dict(version=scipy.__version__, sympy=gen["version"],
                wall_ms=statistics.median(times) * 1e3, wall_min=min(times) * 1e3,
                wall_max=max(times) * 1e3, nfev=int(sol.nfev),
                steps=len(sol.t) - 1, drift=drift,
                rhs_ms=statistics.median(rhs_times) * 1e3, n_visited=len(visited),
                xf=[float(v) for v in sol.y[:, -1]], derive_s=gen["derive_s"],
                codegen_s=gen["codegen_s"], n_cse=gen["n_cse"],
                cc=" ".join(os.path.relpath(c, ROOT) if c.startswith(ROOT) else c
                            for c in cc_cmd))


# --------------------------------------------------------------------------
# Report
# --------------------------------------------------------------------------

def cpu_name():
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def tool_version(cmd):
    try:
        return subprocess.run(cmd, capture_output=True, text=True).stdout.splitlines()[0]
    except (OSError, IndexError):
        return "unknown"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reps", type=int, default=11,
                    help="repetitions for CasADi and SciPy (median reported)")
    ap.add_argument("--cli-runs", type=int, default=10,
                    help="runs of the sinew CLI (median of its printed ms)")
    args = ap.parse_args()
    os.makedirs(BUILD, exist_ok=True)

    t_start = time.perf_counter()
    rust = bench_sinew_rust()
    cli = bench_sinew_cli(args.cli_runs)
    cli_c = bench_sinew_cli(args.cli_runs, "c")
    cas = bench_casadi(args.reps)
    sci = bench_scipy(args.reps)
    t_total = time.perf_counter() - t_start

    out = []
    out.append("sphere_muscle simulation benchmark: t = 0..%g s, rtol = atol = %g, "
               "x0 = %s, parameters at defaults" % (T_END, TOL, X0))
    out.append("cpu: %s (%d logical)   python %s   %s   %s" % (
        cpu_name(), os.cpu_count() or 0, platform.python_version(),
        tool_version(["rustc", "--version"]), tool_version([CC, "--version"])))
    out.append("casadi %s, scipy %s, sympy %s; all paths run back to back in one "
               "process run (total %.0f s)" % (cas["version"], sci["version"],
                                               sci["sympy"], t_total))
    out.append("")
    hdr = "%-44s %10s %9s %10s   %s" % ("path", "wall ms", "rhs evals", "drift", "notes")
    out.append(hdr)
    out.append("-" * (len(hdr) + 40))
    out.append("%-44s %10.3f %9d %10.2e   %d steps (%d rejected), median of 50, "
               "rhs %.3f ms (wall - replay)" % (
                   "sinew generated Rust + DOP853", rust["wall_ms"],
                   rust["rhs_evaluations"], rust["energy_drift"], rust["steps"],
                   rust["rejected"], rust["rhs_ms"]))
    out.append("%-44s %10.3f %9d %10.2e   %d steps (%d rejected), median of %d "
               "printed (%.1f..%.1f); whole process %.1f ms; dense output every 0.01 s" % (
                   "sinew CLI (compiled tape) + DOP853", cli["wall_ms"], cli["nfev"],
                   cli["drift"], cli["steps"], cli["rejected"], cli["runs"],
                   cli["wall_min"], cli["wall_max"], cli["proc_ms"]))
    out.append("%-44s %10.3f %9d %10.2e   %d steps (%d rejected), median of %d "
               "printed (%.1f..%.1f); whole process %.1f ms with the C compile" % (
                   "sinew CLI --backend c (compiled C) + DOP853", cli_c["wall_ms"],
                   cli_c["nfev"], cli_c["drift"], cli_c["steps"], cli_c["rejected"],
                   cli_c["runs"], cli_c["wall_min"], cli_c["wall_max"], cli_c["proc_ms"]))
    for v in cas["variants"]:
        note = "%d steps (%d err fails), median of %d (%.2f..%.2f), in rhs %.2f ms" % (
            v["nsteps"], v["netfails"], args.reps, v["wall_min"], v["wall_max"],
            v["rhs_ms"])
        if v["njac"]:
            note += ", + %d Jacobian evals" % v["njac"]
        out.append("%-44s %10.3f %9d %10.2e   %s" % (
            "CasADi %s cvodes Adams, %s" % (cas["version"], v["iteration"]),
            v["wall_ms"], v["nfev"], v["drift_final"], note))
    out.append("%-44s %10.3f %9d %10.2e   %d steps, median of %d (%.2f..%.2f), "
               "rhs wrapper alone %.2f ms" % (
                   "SciPy %s solve_ivp DOP853, ctypes C rhs" % sci["version"],
                   sci["wall_ms"], sci["nfev"], sci["drift"], sci["steps"], args.reps,
                   sci["wall_min"], sci["wall_max"], sci["rhs_ms"]))
    out.append("")
    out.append("drift: max over samples of |E(t)-E(0)|/|E(0)|; sinew Rust and SciPy over "
               "accepted steps, sinew CLI as printed, CasADi at t = 10")
    for v in cas["variants"]:
        out.append("  CasADi %-10s max over 100 output times 0.1..10: %.2e "
                   "(that integrator: %d rhs evals)" % (
                       v["iteration"], v["drift_grid"], v["nfev_grid"]))
    out.append("")
    w = rust["wall_ms"]
    casf = cas["variants"][0]
    casn = cas["variants"][1]
    out.append("ratios (wall time):")
    out.append("  CasADi cvodes (functional) / sinew generated Rust: %7.1f x  "
               "(rhs evals %.2f x)" % (casf["wall_ms"] / w,
                                       casf["nfev"] / rust["rhs_evaluations"]))
    out.append("  CasADi cvodes (newton)     / sinew generated Rust: %7.1f x  "
               "(rhs evals %.2f x)" % (casn["wall_ms"] / w,
                                       casn["nfev"] / rust["rhs_evaluations"]))
    out.append("  SciPy DOP853               / sinew generated Rust: %7.1f x  "
               "(rhs evals %.2f x)" % (sci["wall_ms"] / w,
                                       sci["nfev"] / rust["rhs_evaluations"]))
    out.append("  sinew CLI (tape)           / sinew generated Rust: %7.1f x" % (
        cli["wall_ms"] / w))
    out.append("  sinew CLI (C backend)      / sinew generated Rust: %7.1f x" % (
        cli_c["wall_ms"] / w))
    out.append("  CasADi cvodes (functional) / sinew CLI:            %7.2f x" % (
        casf["wall_ms"] / cli["wall_ms"]))
    out.append("  SciPy DOP853               / sinew CLI:            %7.2f x" % (
        sci["wall_ms"] / cli["wall_ms"]))
    over = rust["wall_ms"] - rust["rhs_ms"]
    out.append("")
    out.append("sinew generated Rust: integrator overhead (replay) = %.3f ms = "
               "%.1f %% of wall (%.3f x the rhs time, as printed: %.3f); "
               "%.0f ns per rhs evaluation, %.0f ns overhead per step" % (
                   over, 100 * over / w, over / rust["rhs_ms"],
                   rust["integrator_overhead_vs_rhs"],
                   rust["rhs_ms"] * 1e6 / rust["rhs_evaluations"],
                   over * 1e6 / (rust["steps"] + rust["rejected"])))
    out.append("  (rhs time = wall - replay: the same run replayed with the recorded "
               "derivatives, interleaved with the real runs)")
    s_over = sci["wall_ms"] - sci["rhs_ms"]
    out.append("SciPy: rhs wrapper (ctypes) %.2f ms = %.1f %% of wall, %.2f us per call; "
               "integrator %.2f ms" % (sci["rhs_ms"], 100 * sci["rhs_ms"] / sci["wall_ms"],
                                       sci["rhs_ms"] * 1e3 / sci["n_visited"], s_over))
    out.append("CasADi functional: %.2f ms in rhs (stats t_wall_daeF) = %.1f %% of wall" % (
        casf["rhs_ms"], 100 * casf["rhs_ms"] / casf["wall_ms"]))
    out.append("sinew CLI: %d rhs evals = %d + 3 x %d accepted steps (dense output), "
               "same steps as the generated Rust run: %s" % (
                   cli["nfev"], cli["nfev"] - 3 * cli["steps"], cli["steps"],
                   "yes" if (cli["steps"], cli["rejected"]) == (rust["steps"], rust["rejected"])
                   else "no"))
    out.append("")
    out.append("final state at t = 10 [theta, phi, theta_dot, phi_dot] (sanity check):")
    ref = cli["xf"]
    rows = [("sinew CLI (t=%g)" % cli["t_last"], cli["xf"])]
    rows += [("CasADi %s" % v["iteration"], v["xf"]) for v in cas["variants"]]
    rows += [("SciPy DOP853", sci["xf"])]
    for name, xf in rows:
        dev = max(abs(a - b) for a, b in zip(xf, ref))
        out.append("  %-18s %s   max |dx| vs CLI %.1e" % (
            name, " ".join("%+.10f" % v for v in xf), dev))
    out.append("")
    out.append("notes: sympy derive %.2f s, cse+print %.2f s (%d temporaries); CasADi "
               "integrator construction %.3f s; rhs in CasADi is its SX virtual machine" % (
                   sci["derive_s"], sci["codegen_s"], sci["n_cse"], casf["build_s"]))
    out.append("commands (from the repository root):")
    out.append("  " + rust["cmd"])
    out.append("  cargo build --release --bin sinew; " + cli["cmd"])
    out.append("  " + sci["cc"])
    out.append("  sinew CLI line: " + cli["line"])
    text = "\n".join(out) + "\n"
    sys.stdout.write(text)
    with open(RESULTS, "w") as fh:
        fh.write(text)


if __name__ == "__main__":
    main()
