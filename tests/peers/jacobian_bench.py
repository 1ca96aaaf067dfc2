"""Peer benchmark: sinew's exact Jacobian d xdot / d x against CasADi's.

What it measures
----------------
For two of sinew's example models,

  * sphere_muscle   (examples/models/sphere_muscle.rs, "the seed": a muscle
                    wrapping over a spherical bone, x = [theta, phi, theta_dot,
                    phi_dot]; the same CasADi model as tests/peers/rhs_bench.py)
  * rigid_body_3d   (examples/models/rigid_body_3d.rs: a rigid body on a fixed
                    pivot, body-fixed X-Y-Z angles, full inertia tensor,
                    gravity, torsional springs, a force of fixed direction and
                    a rotational damper; x = [q1, q2, q3, q1', q2', q3'])

the cost of one evaluation of J = d xdot / d x (NX x NX), in C code from

  * sinew           `sinew emit MODEL --lang all`: <m>_jacobian (exact, reuses
                    the rhs's LDL^T), <m>_rhs, <m>_prepare (parameter-only
                    constants, hoisted: called once per parameter set).
  * CasADi 3.8      the same model written with SX symbols (Lagrange's
                    equations: M = d2L/dqd2, f = dL/dq - d2L/dqd dq qd + Q),
                    xdot = [qd; casadi.solve(M, f)] (symbolic SX solve),
                    J = casadi.jacobian(xdot, x); C from CodeGenerator for the
                    Function (x, p) -> J in four variants: dense J (row-major,
                    the layout sinew writes) or sparse J (its structural
                    nonzeros only), each with default Function options and
                    with the Function option cse=True.  CasADi 3.8's
                    CodeGenerator itself has no 'cse' option (it rejects it),
                    so cse is the Function's.  The Function (x, p) -> xdot is
                    generated too (default and cse=True) and timed for scale.
                    "CasADi jac" below is the fastest of the four J variants
                    (per compiler flag set, by median).

The CasADi Functions take the parameters p as an input, so they recompute the
parameter-only subexpressions on every call; sinew's <m>_prepare hoists them.
The row "sinew prepare+jac" (prepare on every call) shows what that is worth.

Method
------
Every translation unit (the harness, each sinew model, each CasADi function)
is compiled by its own gcc call with exactly the same flags, once with -O3
and once with -O3 -march=native, linked into one harness per flag set (no
LTO; every timed function is an external symbol, so the call overhead is the
same for all).  Per model a ring of 1024 deterministic random states
(sphere_muscle: theta in [0.3, 2.8], phi in [-3, 3]; rigid_body_3d: q1, q3 in
[-pi, pi], q2 in [-1.2, 1.2], away from the X-Y-Z angles' singularity at
|q2| = pi/2; speeds in [-2, 2]), parameters at their defaults.  Per variant a
warm-up and a calibration to about --seconds per round, then --rounds rounds
(at least 5) with the variants interleaved round-robin; the median ns per call
is reported, and ratios are medians of the per-round ratios (min..max).

Checks (before any timing; the script aborts with a non-zero exit code and
the offending model, state and entries if one fails), at --states (50) random
states per model, in both builds:
  * sinew's rhs against CasADi's xdot (both variants): the models are the same.
  * sinew's J against each of CasADi's four J variants: both are exact, so they
    must agree to 1e-9 relative.
  * sinew's J against central differences of sinew's own rhs, extrapolated by
    Ridders' method (initial step 0.1, factor 1.4, up to 10 steps), which
    leaves ~1e-11 error (its own estimate is printed) where plain central
    differences in double precision leave ~1e-7..1e-10.
  Relative error of an entry: |a - b| / max(|a|, |b|, floor) with floor =
  1e-6 * max(1, max |J| of that state), so that entries that are zero up to
  rounding are compared on the matrix's scale instead of their own.
  * every call returns 0.

Operation counts are rhs_bench.py's counter on the generated C text (binary
+/-, *, /, sqrt, transcendental calls, unary minus; sinew's inlined sin/cos
kernel counts as the libm calls it replaces; recursing into functions of the
same file), before gcc's own folding.

Targets (as the project states them): sinew's jacobian at least 2x faster
than CasADi's (CasADi jac / sinew jac >= 2), and sinew's rhs + jacobian
together faster than CasADi's jacobian alone (CasADi jac / (sinew rhs +
sinew jac) > 1).  The script reports whether they are met; it tunes nothing.

How to run (from the repository root)
-------------------------------------
    python3 tests/peers/jacobian_bench.py [--rounds 7] [--seconds 0.3]
        [--states 50] [--no-build] [--sinew PATH-TO-BINARY]

By default it first runs `cargo build --release --bin sinew` (honouring
CARGO_TARGET_DIR) and uses that binary.  Requirements: Python 3 with numpy,
gcc, `pip install "casadi>=3.8,<3.9"`, cargo.  Build artefacts go to
target/peers/jacobian/; the table is printed and written to
tests/peers/jacobian_bench_results.txt.
"""

import argparse
import collections
import datetime
import json
import math
import os
import platform
import re
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import rhs_bench as rb  # noqa: E402  (operation counter, cpu name, compiler)

ROOT = rb.ROOT
BUILD = os.path.join(ROOT, "target", "peers", "jacobian")
RESULTS = os.path.join(HERE, "jacobian_bench_results.txt")
CC = rb.CC
FLAG_SETS = [("O3", ["-O3"]), ("native", ["-O3", "-march=native"])]
RING = 1024
TOL = 1e-9        # sinew J vs CasADi J and vs extrapolated differences
TOL_RHS = 1e-11   # sinew rhs vs CasADi xdot (same model?)
FLOOR = 1e-6      # relative-error floor, times max(1, max|J|)


# --------------------------------------------------------------------------
# CasADi models
# --------------------------------------------------------------------------

def lagrange(ca, q, qd, T, V, Q=None):
    """M qdd = f from L = T - V and generalized forces Q."""
    L = T - V
    dL_dqd = ca.gradient(L, qd)
    M = ca.jacobian(dL_dqd, qd)
    f = ca.gradient(L, q) - ca.mtimes(ca.jacobian(dL_dqd, q), qd)
    if Q is not None:
        f = f + Q
    return M, f


def casadi_sphere_muscle(ca):
    """As in rhs_bench.gen_casadi (the wrapped length is R acos(uA . uB))."""
    x = ca.SX.sym("x", 4)
    p = ca.SX.sym("p", 10)
    th, ph = x[0], x[1]
    R, m, k, L0, Ax, Ay, Az, Bx, By, Bz = [p[i] for i in range(10)]
    q, qd = x[0:2], x[2:4]
    P = R * ca.vertcat(ca.sin(th) * ca.cos(ph), ca.sin(th) * ca.sin(ph), ca.cos(th))
    Pd = ca.mtimes(ca.jacobian(P, q), qd)
    T = m / 2 * ca.dot(Pd, Pd)
    A = ca.vertcat(Ax, Ay, Az)
    B = ca.vertcat(Bx, By, Bz)
    uA = A / ca.norm_2(A)
    uB = B / ca.norm_2(B)
    L_tot = ca.norm_2(P - A) + R * ca.acos(ca.dot(uA, uB)) + ca.norm_2(P - B)
    V = k / 2 * (L_tot - L0) ** 2
    M, f = lagrange(ca, q, qd, T, V)
    return x, p, M, f


def _rot(ca, axis, a):
    c, s = ca.cos(a), ca.sin(a)
    rows = {0: [[1, 0, 0], [0, c, -s], [0, s, c]],
            1: [[c, 0, s], [0, 1, 0], [-s, 0, c]],
            2: [[c, -s, 0], [s, c, 0], [0, 0, 1]]}[axis]
    return ca.vertcat(*[ca.horzcat(*r) for r in rows])


def casadi_rigid_body_3d(ca):
    """N_R_B = Rx(q1) Ry(q2) Rz(q3) (body-fixed X-Y-Z, as SymPy's
    orient_body_fixed); omega in B from R^T Rdot; inertia about G in B,
    [[Ixx, Ixy, Izx], [Ixy, Iyy, Iyz], [Izx, Iyz, Izz]] (SymPy's inertia());
    Q = (d v_E/d qd)^T F N.y + (d omega/d qd)^T (-c omega)."""
    x = ca.SX.sym("x", 6)
    p = ca.SX.sym("p", 13)
    m, Ixx, Iyy, Izz, Ixy, Iyz, Izx, a, b, g, kt, F, c = [p[i] for i in range(13)]
    q, qd = x[0:3], x[3:6]
    R = ca.mtimes(ca.mtimes(_rot(ca, 0, q[0]), _rot(ca, 1, q[1])), _rot(ca, 2, q[2]))
    Rdot = ca.horzcat(*[ca.mtimes(ca.jacobian(R[:, j], q), qd) for j in range(3)])
    W = ca.mtimes(R.T, Rdot)
    w = ca.vertcat(W[2, 1], W[0, 2], W[1, 0])
    rG = ca.mtimes(R, ca.vertcat(a, 0, b))
    vG = ca.mtimes(ca.jacobian(rG, q), qd)
    I = ca.vertcat(ca.horzcat(Ixx, Ixy, Izx), ca.horzcat(Ixy, Iyy, Iyz),
                   ca.horzcat(Izx, Iyz, Izz))
    T = m / 2 * ca.dot(vG, vG) + ca.dot(w, ca.mtimes(I, w)) / 2
    V = m * g * rG[2] + kt / 2 * ca.dot(q, q)
    rE = ca.mtimes(R, ca.vertcat(a, 0, 0))
    Q = (ca.mtimes(ca.jacobian(rE, q).T, ca.vertcat(0, F, 0))
         + ca.mtimes(ca.jacobian(w, qd).T, -c * w))
    M, f = lagrange(ca, q, qd, T, V, Q)
    return x, p, M, f


MODELS = [
    dict(name="sphere_muscle", build=casadi_sphere_muscle,
         ranges=[(0.3, 2.8), (-3.0, 3.0), (-2.0, 2.0), (-2.0, 2.0)]),
    dict(name="rigid_body_3d", build=casadi_rigid_body_3d,
         ranges=[(-math.pi, math.pi), (-1.2, 1.2), (-math.pi, math.pi),
                 (-2.0, 2.0), (-2.0, 2.0), (-2.0, 2.0)]),
]

# CasADi variants: (suffix, what, Function options)
CA_JAC = [("ca_jac", "dense", {}), ("ca_jac_cse", "dense", {"cse": True}),
          ("ca_jacsp", "sparse", {}), ("ca_jacsp_cse", "sparse", {"cse": True})]
CA_RHS = [("ca_rhs", "rhs", {}), ("ca_rhs_cse", "rhs", {"cse": True})]


def gen_casadi(model, outdir):
    import casadi as ca
    x, p, M, f = model["build"](ca)
    nq = M.shape[0]
    xdot = ca.vertcat(x[nq:2 * nq], ca.solve(M, f))
    J = ca.jacobian(xdot, x)
    JT = J.T  # CCS of J^T = row-major (CSR) of J
    sp = JT.sparsity()
    out = dict(version=ca.__version__, nx=2 * nq, np=p.shape[0], variants=[],
               colind=list(sp.colind()), row=list(sp.row()), nnz=sp.nnz())
    for suffix, what, opts in CA_JAC + CA_RHS:
        name = "%s_%s" % (model["name"], suffix)
        expr = {"dense": ca.densify(JT), "sparse": JT, "rhs": xdot}[what]
        F = ca.Function(name, [x, p], [expr], opts)
        cg = ca.CodeGenerator(name + ".c", {"with_header": True})
        cg.add(F)
        cg.generate(outdir + os.sep)
        out["variants"].append(dict(
            suffix=suffix, name=name, what=what, opts=opts,
            path=os.path.join(outdir, name + ".c"),
            n_instructions=F.n_instructions(), nnz_out=F.nnz_out(0)))
    return out


# --------------------------------------------------------------------------
# sinew
# --------------------------------------------------------------------------

def run(cmd, **kw):
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw)


def sinew_binary():
    target = os.environ.get("CARGO_TARGET_DIR") or os.path.join(ROOT, "target")
    return os.path.join(os.path.abspath(os.path.join(ROOT, target)), "release", "sinew")


def emit_sinew(sinew, name, outdir):
    os.makedirs(outdir, exist_ok=True)
    run([sinew, "emit", os.path.join("examples", "models", name + ".rs"),
         "--lang", "all", "--out", outdir], cwd=ROOT)
    with open(os.path.join(outdir, name + ".json")) as fh:
        man = json.load(fh)
    return dict(dir=outdir, path=os.path.join(outdir, name + ".c"), manifest=man,
                defaults=[q["default"] for q in man["parameters"]],
                nx=man["sizes"]["nx"], np=man["sizes"]["np"], nu=man["sizes"]["nu"])


# --------------------------------------------------------------------------
# Harness
# --------------------------------------------------------------------------

HEAD = r"""
/* Generated by tests/peers/jacobian_bench.py -- checking and timing harness. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <stdint.h>
#include <string.h>
#include <time.h>
@INCLUDES@

#define RING 1024
#define NS @NS@
static volatile double sink;
static const casadi_real *ca_arg[16];
static casadi_real *ca_res[16];
static casadi_int *ca_iw;
static casadi_real *ca_w;
static casadi_int max_iw = 1, max_w = 1;

static void ca_need(casadi_int na, casadi_int nr, casadi_int ni, casadi_int nw) {
    if (na > 16 || nr > 16) { fprintf(stderr, "casadi work sizes\n"); exit(2); }
    if (ni > max_iw) max_iw = ni;
    if (nw > max_w) max_w = nw;
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Ridders' extrapolation of central differences, column j of d rhs / d x. */
typedef int (*rhs_fn)(const double *x, double *xd);
static int ridders(int nx, rhs_fn f, const double *x0, int j, double *col, double *errout) {
    enum { NTAB = 10, MAXX = 16 };
    const double CON = 1.4, CON2 = CON * CON, SAFE = 2.0;
    double a[NTAB][NTAB][MAXX], err[MAXX], xp[MAXX], xm[MAXX], fp[MAXX], fm[MAXX];
    int done[MAXX], rc = 0;
    double hh = 0.1;
    for (int k = 0; k < nx; k++) { err[k] = 1e300; done[k] = 0; col[k] = 0.0; }
    for (int i = 0; i < NTAB; i++) {
        memcpy(xp, x0, sizeof(double) * nx);
        memcpy(xm, x0, sizeof(double) * nx);
        xp[j] += hh; xm[j] -= hh;
        double h2 = xp[j] - xm[j];
        rc |= f(xp, fp); rc |= f(xm, fm);
        for (int k = 0; k < nx; k++) a[0][i][k] = (fp[k] - fm[k]) / h2;
        if (i == 0) {
            for (int k = 0; k < nx; k++) col[k] = a[0][0][k];
        } else {
            double fac = CON2;
            for (int m = 1; m <= i; m++) {
                for (int k = 0; k < nx; k++) {
                    a[m][i][k] = (a[m - 1][i][k] * fac - a[m - 1][i - 1][k]) / (fac - 1.0);
                    double e1 = fabs(a[m][i][k] - a[m - 1][i][k]);
                    double e2 = fabs(a[m][i][k] - a[m - 1][i - 1][k]);
                    double et = e1 > e2 ? e1 : e2;
                    if (!done[k] && et <= err[k]) { err[k] = et; col[k] = a[m][i][k]; }
                }
                fac *= CON2;
            }
            int all = 1;
            for (int k = 0; k < nx; k++) {
                if (fabs(a[i][i][k] - a[i - 1][i - 1][k]) >= SAFE * err[k]) done[k] = 1;
                all &= done[k];
            }
            if (all) break;
        }
        hh /= CON;
    }
    for (int k = 0; k < nx; k++) errout[k] = err[k];
    return rc;
}

static void print_vec(const char *tag, const char *model, int s, const char *var,
                      int n, const double *v, int rc) {
    printf("%s %s %d %s %d", tag, model, s, var, rc);
    for (int i = 0; i < n; i++) printf(" %.17g", v[i]);
    printf("\n");
}

struct variant { const char *model, *name; double (*run)(long); long passes; double ns[64]; };
"""

MODEL_TMPL = r"""
/* ==== @M@ ==== */
#define @M@_NXX @NX@
static const double @M@_p[@NP@] = {@P@};
static double @M@_c[@UM@_NC > 0 ? @UM@_NC : 1];
static const double @M@_ring[RING][@NX@] = {@RING@};
static const double @M@_chk[NS][@NX@] = {@CHK@};
static const casadi_int @M@_sp_colind[@NX@ + 1] = {@COLIND@};
static const casadi_int @M@_sp_row[@NNZ@] = {@ROW@};

static int @M@_rhsw(const double *x, double *xd) { return @M@_rhs(0.0, x, NULL, @M@_c, xd); }
#define CA_CALL(FN, X, OUT) (ca_arg[0] = (X), ca_arg[1] = @M@_p, ca_res[0] = (OUT), FN(ca_arg, ca_res, ca_iw, ca_w, 0))

static void @M@_setup(void) {
    casadi_int na, nr, ni, nw;
@WORK@
    @M@_prepare(@M@_p, @M@_c);
}

static void @M@_scatter(const double *nz, double *J) {
    for (int i = 0; i < @NX@ * @NX@; i++) J[i] = 0.0;
    for (int r = 0; r < @NX@; r++)
        for (casadi_int k = @M@_sp_colind[r]; k < @M@_sp_colind[r + 1]; k++)
            J[r * @NX@ + @M@_sp_row[k]] = nz[k];
}

static int @M@_check(void) {
    int bad = 0;
    double J[@NX@ * @NX@], xd[@NX@], tmp[@NX@ * @NX@], col[@NX@], err[@NX@];
    double fd[@NX@ * @NX@], fe[@NX@ * @NX@];
    for (int s = 0; s < NS; s++) {
        const double *x = @M@_chk[s];
        int rc;
        print_vec("X", "@M@", s, "x", @NX@, x, 0);
        rc = @M@_jacobian(0.0, x, NULL, @M@_c, J); bad += rc != 0;
        print_vec("J", "@M@", s, "sinew", @NX@ * @NX@, J, rc);
        rc = @M@_rhs(0.0, x, NULL, @M@_c, xd); bad += rc != 0;
        print_vec("R", "@M@", s, "sinew", @NX@, xd, rc);
@CA_CHECKS@
        rc = 0;
        for (int j = 0; j < @NX@; j++) {
            rc |= ridders(@NX@, @M@_rhsw, x, j, col, err);
            for (int i = 0; i < @NX@; i++) { fd[i * @NX@ + j] = col[i]; fe[i * @NX@ + j] = err[i]; }
        }
        bad += rc != 0;
        print_vec("J", "@M@", s, "fd", @NX@ * @NX@, fd, rc);
        print_vec("E", "@M@", s, "fd", @NX@ * @NX@, fe, rc);
    }
    return bad;
}

/* timing loops: direct calls, the same shape for every variant */
#define DEFINE_RUN(NAME, SETUP, CALL, NOUT)                                  \
    static double run_@M@_##NAME(long passes) {                            \
        double acc = 0.0, out[@NX@ * @NX@ + 1], xd[@NX@], cc[@UM@_NC > 0 ? @UM@_NC : 1]; \
        (void)xd; (void)cc;                                                  \
        SETUP;                                                               \
        for (long r = 0; r < passes; r++)                                    \
            for (int i = 0; i < RING; i++) {                                 \
                const double *x = @M@_ring[i];                               \
                acc += (double)(CALL);                                       \
                acc += out[0] + out[(NOUT) - 1];                             \
            }                                                                \
        return acc;                                                          \
    }
DEFINE_RUN(sinew_jac, (void)0, @M@_jacobian(0.0, x, NULL, @M@_c, out), @NX@ * @NX@)
DEFINE_RUN(sinew_rhs_jac, (void)0,
           @M@_rhs(0.0, x, NULL, @M@_c, xd) + @M@_jacobian(0.0, x, NULL, @M@_c, out),
           @NX@ * @NX@)
DEFINE_RUN(sinew_prep_jac, (void)0,
           (@M@_prepare(@M@_p, cc), @M@_jacobian(0.0, x, NULL, cc, out)), @NX@ * @NX@)
DEFINE_RUN(sinew_rhs, (void)0, @M@_rhs(0.0, x, NULL, @M@_c, out), @NX@)
@CA_RUNS@
#undef DEFINE_RUN
#undef CA_CALL
"""

MAIN = r"""
static struct variant V[] = {
@VARIANTS@
};
#define NV ((int)(sizeof V / sizeof V[0]))

int main(int argc, char **argv) {
    double seconds = argc > 1 ? atof(argv[1]) : 0.3;
    int reps = argc > 2 ? atoi(argv[2]) : 7;
    int check_only = argc > 3 ? atoi(argv[3]) : 0;
    if (reps < 1) reps = 1;
    if (reps > 64) reps = 64;
@SETUPS@
    ca_iw = malloc(sizeof(casadi_int) * (size_t)(max_iw + 1));
    ca_w = malloc(sizeof(casadi_real) * (size_t)(max_w + 1));
    int bad = 0;
@CHECKS@
    printf("CHECKFAILS %d\n", bad);
    fflush(stdout);
    if (check_only) return 0;

    /* warm-up and calibration */
    for (int v = 0; v < NV; v++) {
        double t0 = now();
        while (now() - t0 < 0.1) sink += V[v].run(1);
        long n = 1;
        for (;;) {
            double t = now();
            sink += V[v].run(n);
            double dt = now() - t;
            if (dt > 0.05 || n > (1L << 40)) {
                double want = seconds / dt * (double)n;
                V[v].passes = want < 1.0 ? 1 : (long)want;
                break;
            }
            n *= 2;
        }
    }
    /* measurement: all variants of all models interleaved round-robin */
    for (int r = 0; r < reps; r++)
        for (int v = 0; v < NV; v++) {
            double t = now();
            sink += V[v].run(V[v].passes);
            double dt = now() - t;
            V[v].ns[r] = dt * 1e9 / ((double)V[v].passes * RING);
        }
    for (int v = 0; v < NV; v++) {
        printf("TIME %s %s %ld", V[v].model, V[v].name, V[v].passes);
        for (int r = 0; r < reps; r++) printf(" %.4f", V[v].ns[r]);
        printf("\n");
    }
    printf("CHECKSUM %.17g\n", (double)sink);
    return 0;
}
"""

SINEW_VARIANTS = ["sinew_jac", "sinew_rhs_jac", "sinew_prep_jac", "sinew_rhs"]


def states(ranges, n, seed):
    import numpy as np
    rng = np.random.default_rng(seed)
    lo = np.array([r[0] for r in ranges])
    hi = np.array([r[1] for r in ranges])
    return lo + (hi - lo) * rng.random((n, len(ranges)))


def c_rows(rows):
    return ",".join("{" + ",".join(repr(float(v)) for v in row) + "}" for row in rows)


def write_harness(path, models, nstates):
    includes, parts, variants, setups, checks = [], [], [], [], []
    for md in models:
        m, sw, ca = md["name"], md["sinew"], md["casadi"]
        nx = sw["nx"]
        includes.append('#include "%s.h"' % m)
        work, ca_checks, ca_runs = [], [], []
        for v in ca["variants"]:
            includes.append('#include "%s.h"' % v["name"])
            work.append("    %s_work(&na, &nr, &ni, &nw); ca_need(na, nr, ni, nw);" % v["name"])
            fn = v["name"]
            if v["what"] == "rhs":
                ca_checks.append(
                    "        rc = CA_CALL(%s, x, xd); bad += rc != 0;\n"
                    '        print_vec("R", "%s", s, "%s", %d, xd, rc);' % (fn, m, v["suffix"], nx))
                nout = nx
            elif v["what"] == "dense":
                ca_checks.append(
                    "        rc = CA_CALL(%s, x, J); bad += rc != 0;\n"
                    '        print_vec("J", "%s", s, "%s", %d, J, rc);' % (fn, m, v["suffix"], nx * nx))
                nout = nx * nx
            else:
                ca_checks.append(
                    "        rc = CA_CALL(%s, x, tmp); bad += rc != 0; %s_scatter(tmp, J);\n"
                    '        print_vec("J", "%s", s, "%s", %d, J, rc);' % (fn, m, m, v["suffix"], nx * nx))
                nout = ca["nnz"]
            ca_runs.append("DEFINE_RUN(%s, (void)0, CA_CALL(%s, x, out), %d)" % (v["suffix"], fn, nout))
        ring = states(md["ranges"], RING, 2026)
        chk = states(md["ranges"], nstates, 50)
        md["chk_states"] = chk
        part = (MODEL_TMPL
                .replace("@NX@", str(nx)).replace("@NP@", str(sw["np"]))
                .replace("@P@", ", ".join(repr(float(v)) for v in sw["defaults"]))
                .replace("@RING@", c_rows(ring)).replace("@CHK@", c_rows(chk))
                .replace("@COLIND@", ", ".join(map(str, ca["colind"])))
                .replace("@NNZ@", str(ca["nnz"]))
                .replace("@ROW@", ", ".join(map(str, ca["row"])))
                .replace("@WORK@", "\n".join(work))
                .replace("@CA_CHECKS@", "\n".join(ca_checks))
                .replace("@CA_RUNS@", "\n".join(ca_runs))
                .replace("@UM@", m.upper()).replace("@M@", m))
        parts.append(part)
        for v in SINEW_VARIANTS + [v["suffix"] for v in ca["variants"]]:
            variants.append('    {"%s", "%s", run_%s_%s, 0, {0}},' % (m, v, m, v))
        setups.append("    %s_setup();" % m)
        checks.append("    bad += %s_check();" % m)
    src = (HEAD.replace("@INCLUDES@", "\n".join(includes)).replace("@NS@", str(nstates))
           + "".join(parts)
           + MAIN.replace("@VARIANTS@", "\n".join(variants))
                 .replace("@SETUPS@", "\n".join(setups))
                 .replace("@CHECKS@", "\n".join(checks)))
    with open(path, "w") as fh:
        fh.write(src)


def compile_all(outdir, sources, includes, flags):
    os.makedirs(outdir, exist_ok=True)
    objs, cmds = [], []
    for src in sources:
        obj = os.path.join(outdir, os.path.splitext(os.path.basename(src))[0] + ".o")
        cmd = [CC, *flags, *("-I" + d for d in includes), "-c", src, "-o", obj]
        cmds.append(cmd)
        subprocess.run(cmd, check=True)
        objs.append(obj)
    exe = os.path.join(outdir, "jacobian_bench")
    cmd = [CC, *flags, *objs, "-o", exe, "-lm"]
    cmds.append(cmd)
    subprocess.run(cmd, check=True)
    return exe, cmds


# --------------------------------------------------------------------------
# Checks
# --------------------------------------------------------------------------

def parse_checks(text):
    data = collections.defaultdict(dict)   # (model, s) -> {(tag, var): (rc, values)}
    fails = None
    for line in text.splitlines():
        w = line.split()
        if w[0] in ("X", "J", "R", "E"):
            data[(w[1], int(w[2]))][(w[0], w[3])] = (int(w[4]), [float(v) for v in w[5:]])
        elif w[0] == "CHECKFAILS":
            fails = int(w[1])
    return data, fails


def entry_rel(u, v, scale):
    if not (math.isfinite(u) and math.isfinite(v)):
        return math.inf
    d = abs(u - v)
    return d / max(abs(u), abs(v), scale) if d > 0 else 0.0


def rel_scale(b):
    return FLOOR * max(1.0, max(abs(v) for v in b))


def compare(a, b):
    """Worst entry of |a-b| / max(|a|, |b|, FLOOR * max(1, max|b|)): (error, index)."""
    scale = rel_scale(b)
    errs = [entry_rel(u, v, scale) for u, v in zip(a, b)]
    k = max(range(len(errs)), key=lambda i: errs[i])
    return errs[k], k


def run_checks(flag_name, data, models, fails):
    """Returns (summary lines, failure lines)."""
    lines, bad = [], []
    if fails:
        bad.append("%s: %d calls returned a nonzero code" % (flag_name, fails))
    for md in models:
        m, nx = md["name"], md["sinew"]["nx"]
        refs = [("J", v["suffix"], TOL) for v in md["casadi"]["variants"] if v["what"] != "rhs"]
        refs += [("J", "fd", TOL)]
        refs += [("R", v["suffix"], TOL_RHS) for v in md["casadi"]["variants"] if v["what"] == "rhs"]
        worst = {}
        ns = len([k for k in data if k[0] == m])
        for s in range(ns):
            d = data[(m, s)]
            for tag, ref, tol in refs:
                rc_a, a = d[(tag, "sinew")]
                rc_b, b = d[(tag, ref)]
                r, k = compare(a, b)
                if rc_a or rc_b:
                    r = math.inf
                if (tag, ref) not in worst or r > worst[(tag, ref)][0]:
                    worst[(tag, ref)] = (r, s, k)
                if r > tol:
                    x = d[("X", "x")][1]
                    msg = ["%s %s state %d x = [%s]: sinew %s vs %s worst rel %.3e > %.0e (rc %d/%d)"
                           % (flag_name, m, s, ", ".join("%.17g" % v for v in x),
                              "J" if tag == "J" else "rhs", ref, r, tol, rc_a, rc_b)]
                    scale = rel_scale(b)
                    for kk, (u, v) in enumerate(zip(a, b)):
                        rr = entry_rel(u, v, scale)
                        if rr > tol:
                            ij = "[%d][%d]" % divmod(kk, nx) if tag == "J" else "[%d]" % kk
                            extra = ""
                            if ref == "fd":
                                extra = "  (ridders error estimate %.2e)" % d[("E", "fd")][1][kk]
                            msg.append("    entry %s: sinew %.17g  %s %.17g  rel %.2e%s"
                                       % (ij, u, ref, v, rr, extra))
                    bad.append("\n".join(msg))
        # entries that sinew writes as an exact 0 while a reference has a
        # rounding residue (why the floor in the relative error is needed)
        zeros = {}
        for s in range(ns):
            d = data[(m, s)]
            a = d[("J", "sinew")][1]
            for tag, ref, _ in refs:
                if tag != "J":
                    continue
                for k, (u, v) in enumerate(zip(a, d[("J", ref)][1])):
                    if u == 0.0 and v != 0.0:
                        z = zeros.setdefault(divmod(k, nx), [set(), 0.0, set()])
                        z[0].add(s)
                        z[1] = max(z[1], abs(v))
                        z[2].add(ref)
        fd_est = max(max(data[(m, s)][("E", "fd")][1]) for s in range(ns))
        lines.append("  %-14s %-7s %d states: " % (m, flag_name, ns) + ", ".join(
            "%s vs %s %.1e" % ("J" if t == "J" else "rhs", ref, worst[(t, ref)][0])
            for t, ref, _ in refs) + "  (ridders max error estimate %.1e)" % fd_est)
        for (i, j), (cnt, mx, who) in sorted(zeros.items()):
            lines.append("    J[%d][%d]: sinew writes an exact 0, %s a nonzero value at %d of %d states "
                         "(max |value| %.1e: rounding residue)" % (i, j, "/".join(sorted(who)),
                                                                    len(cnt), ns, mx))
    return lines, bad


# --------------------------------------------------------------------------
# Report
# --------------------------------------------------------------------------

def parse_times(text):
    times = {}
    for line in text.splitlines():
        w = line.split()
        if w[0] == "TIME":
            times[(w[1], w[2])] = [float(v) for v in w[4:]]
    return times


def ops_total(c):
    return c["add/sub"] + c["mul"] + c["div"] + c["sqrt"] + c["transc"] + c["neg"]


def march_native():
    out = run([CC, "-march=native", "-Q", "--help=target"]).stdout
    for line in out.splitlines():
        if line.strip().startswith("-march="):
            return line.split()[-1]
    return "?"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=7, help="interleaved rounds (>= 5)")
    ap.add_argument("--seconds", type=float, default=0.3,
                    help="target seconds per round per variant")
    ap.add_argument("--states", type=int, default=50, help="random states for the checks")
    ap.add_argument("--no-build", action="store_true",
                    help="do not run cargo build --release --bin sinew first")
    ap.add_argument("--sinew", metavar="BIN", help="sinew binary (implies --no-build)")
    args = ap.parse_args()
    if args.rounds < 5:
        sys.exit("--rounds must be at least 5")

    sinew = os.path.abspath(args.sinew) if args.sinew else sinew_binary()
    if not args.sinew and not args.no_build:
        print("cargo build --release --bin sinew ...", flush=True)
        subprocess.run(["cargo", "build", "--release", "--bin", "sinew"], cwd=ROOT, check=True)
    if not os.path.isfile(sinew):
        sys.exit("sinew binary not found: %s" % sinew)
    sinew_version = run([sinew, "--version"]).stdout.strip()
    try:
        head = run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT).stdout.strip()
        dirty = run(["git", "status", "--porcelain", "--", "codegen"], cwd=ROOT).stdout.strip()
        sinew_version += " (built from %s%s)" % (head, ", codegen/ with uncommitted changes" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        pass

    os.makedirs(BUILD, exist_ok=True)
    cadir = os.path.join(BUILD, "casadi")
    os.makedirs(cadir, exist_ok=True)
    models = [dict(md) for md in MODELS]
    for md in models:
        print("sinew emit %s, CasADi codegen ..." % md["name"], flush=True)
        md["sinew"] = emit_sinew(sinew, md["name"], os.path.join(BUILD, "sinew", md["name"]))
        md["casadi"] = gen_casadi(md, cadir)
        if md["casadi"]["nx"] != md["sinew"]["nx"] or md["casadi"]["np"] != md["sinew"]["np"]:
            sys.exit("%s: CasADi model and sinew model sizes differ" % md["name"])
        if md["sinew"]["nu"] != 0:
            sys.exit("%s: the harness assumes NU = 0" % md["name"])
    ca_version = models[0]["casadi"]["version"]

    harness = os.path.join(BUILD, "harness.c")
    write_harness(harness, models, args.states)
    sources = [harness]
    includes = [cadir]
    for md in models:
        sources.append(md["sinew"]["path"])
        includes.append(md["sinew"]["dir"])
        sources += [v["path"] for v in md["casadi"]["variants"]]

    check_lines, timings, all_cmds = [], {}, {}
    exes = {}
    for fname, flags in FLAG_SETS:
        print("compiling (%s %s) ..." % (CC, " ".join(flags)), flush=True)
        exes[fname], all_cmds[fname] = compile_all(os.path.join(BUILD, fname), sources,
                                                   includes, flags)
    # all checks first (both builds), then timing
    for fname, _ in FLAG_SETS:
        print("checking (%s, %d states per model) ..." % (fname, args.states), flush=True)
        out = run([exes[fname], "0", "1", "1"]).stdout
        data, fails = parse_checks(out)
        lines, bad = run_checks(fname, data, models, fails)
        check_lines += lines
        if bad:
            sys.stderr.write("\n*** JACOBIAN CHECK FAILED -- no timing done ***\n")
            sys.stderr.write("\n".join(bad) + "\n")
            sys.stderr.write("\n".join(lines) + "\n")
            return 1
    for fname, _ in FLAG_SETS:
        print("timing (%s, %d rounds x ~%.2f s per variant) ..." % (fname, args.rounds, args.seconds),
              flush=True)
        out = run([exes[fname], str(args.seconds), str(args.rounds)]).stdout
        timings[fname] = parse_times(out)

    # ---- operation counts ----
    ops = {}
    for md in models:
        m = md["name"]
        with open(md["sinew"]["path"]) as fh:
            sf = rb.c_functions(fh.read())
        o_jac, o_rhs, o_prep = (rb.count_ops(sf, m + s) for s in ("_jacobian", "_rhs", "_prepare"))
        ops[(m, "sinew_jac")] = o_jac
        ops[(m, "sinew_rhs_jac")] = o_jac + o_rhs
        ops[(m, "sinew_prep_jac")] = o_jac + o_prep
        ops[(m, "sinew_rhs")] = o_rhs
        for v in md["casadi"]["variants"]:
            ops[(m, v["suffix"])] = rb.ops_of(v["path"], v["name"])

    labels = {
        "sinew_jac": "sinew jacobian",
        "sinew_rhs_jac": "sinew rhs + jacobian",
        "sinew_prep_jac": "sinew prepare+jacobian",
        "sinew_rhs": "sinew rhs",
        "ca_jac": "casadi J dense",
        "ca_jac_cse": "casadi J dense, cse",
        "ca_jacsp": "casadi J sparse",
        "ca_jacsp_cse": "casadi J sparse, cse",
        "ca_rhs": "casadi xdot",
        "ca_rhs_cse": "casadi xdot, cse",
    }
    jac_variants = [v for v, _, _ in CA_JAC]
    out = []
    out.append("jacobian benchmark: J = d xdot / d x, sinew's generated exact Jacobian vs CasADi's "
               "(SX, jacobian(xdot, x) with xdot = [qd; solve(M, f)])")
    out.append("%s  %s; casadi %s; python %s; cpu: %s (%d logical)" % (
        datetime.date.today().isoformat(), sinew_version, ca_version, platform.python_version(),
        rb.cpu_name(), os.cpu_count() or 0))
    gcc_version = run([CC, "-dumpfullversion"]).stdout.strip()
    out.append("compiler: %s %s; flag sets: %s (-march=native = %s); every translation unit "
               "compiled with the same flags, no LTO" % (
                   CC, gcc_version, ", ".join(" ".join(f) for _, f in FLAG_SETS), march_native()))
    out.append("ring: %d random states per model, parameters at defaults; %d rounds x ~%.2f s per "
               "variant, all variants interleaved; median ns per call (min..max over rounds)"
               % (RING, args.rounds, args.seconds))
    out.append("sinew prepare hoisted (once per parameter set) except in 'prepare+jacobian'; "
               "casadi takes p as an input and recomputes parameter-only terms every call")
    out.append("")
    for md in models:
        m, nx = md["name"], md["sinew"]["nx"]
        ca = md["casadi"]
        out.append("%s: NX = %d, J has %d structural nonzeros of %d; casadi n_instructions: %s"
                   % (m, nx, ca["nnz"], nx * nx, ", ".join(
                       "%s %d" % (v["suffix"], v["n_instructions"]) for v in ca["variants"])))
        hdr = "  %-24s %9s %17s %9s %17s | %6s %6s %4s %4s %6s %4s %6s" % (
            "variant", "-O3", "(min..max)", "native", "(min..max)",
            "add", "mul", "div", "sqrt", "transc", "neg", "total")
        out.append(hdr)
        out.append("  " + "-" * (len(hdr) - 2))
        for v in SINEW_VARIANTS + [v["suffix"] for v in ca["variants"]]:
            row = "  %-24s" % labels[v]
            for fname, _ in FLAG_SETS:
                ts = timings[fname][(m, v)]
                row += " %9.1f %17s" % (statistics.median(ts), "(%.1f..%.1f)" % (min(ts), max(ts)))
            c = ops[(m, v)]
            row += " | %6d %6d %4d %4d %6d %4d %6d" % (c["add/sub"], c["mul"], c["div"], c["sqrt"],
                                                     c["transc"], c["neg"], ops_total(c))
            out.append(row)
        out.append("")

    out.append("ratios (median of per-round ratios, min..max); CasADi jac = the fastest of its "
               "four J variants for that flag set:")
    status = []
    hdr = "  %-14s %-7s %-22s %24s %30s" % ("model", "flags", "CasADi jac (ns)",
                                            "CasADi_jac / sinew_jac", "CasADi_jac / (sinew rhs+jac)")
    out.append(hdr)
    out.append("  " + "-" * (len(hdr) - 2))
    for md in models:
        m = md["name"]
        for fname, _ in FLAG_SETS:
            t = timings[fname]
            best = min(jac_variants, key=lambda v: statistics.median(t[(m, v)]))
            r1 = [a / b for a, b in zip(t[(m, best)], t[(m, "sinew_jac")])]
            r2 = [a / b for a, b in zip(t[(m, best)], t[(m, "sinew_rhs_jac")])]
            out.append("  %-14s %-7s %-22s %8.2f %15s %14.2f %15s" % (
                m, fname, "%s %.1f" % (best, statistics.median(t[(m, best)])),
                statistics.median(r1), "(%.2f..%.2f)" % (min(r1), max(r1)),
                statistics.median(r2), "(%.2f..%.2f)" % (min(r2), max(r2))))
            status.append((m, fname, statistics.median(r1), statistics.median(r2)))
    out.append("")
    out.append("targets: (1) CasADi_jac / sinew_jac >= 2; (2) CasADi_jac / (sinew rhs + jac) > 1")
    for m, fname, r1, r2 in status:
        out.append("  %-14s %-7s (1) %-8s %6.2f   (2) %-8s %6.2f" % (
            m, fname, "met" if r1 >= 2 else "NOT MET", r1, "met" if r2 > 1 else "NOT MET", r2))
    out.append("")
    out.append("checks (worst over the states of the entry-wise relative error |a-b| / max(|a|, |b|, "
               "%.0e * max(1, max|J|)); tolerance J %.0e, rhs %.0e), all passed:" % (FLOOR, TOL, TOL_RHS))
    out.extend(check_lines)
    out.append("  fd = central differences of sinew's rhs, Ridders-extrapolated")
    out.append("")
    out.append("op counts: rhs_bench.py's counter on the C text (sinew's sin/cos kernel counted as the "
               "libm calls it replaces), before gcc folding; 'rhs + jacobian' and 'prepare+jacobian' "
               "are sums of the functions' counts")

    def rel(cmd):
        return " ".join(re.sub(re.escape(ROOT) + r"/?", "", a) or "." for a in cmd)
    out.append("build (from the repository root), -O3 set; the native set is the same with "
               "-O3 -march=native:")
    out.extend("  " + rel(c) for c in all_cmds["O3"])
    text = "\n".join(out) + "\n"
    print()
    print(text, end="")
    with open(RESULTS, "w") as fh:
        fh.write(text)
    print("(written to %s)" % os.path.relpath(RESULTS, ROOT))
    return 0


if __name__ == "__main__":
    sys.exit(main())
