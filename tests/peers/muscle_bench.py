"""Peer benchmark: one rhs evaluation of an elbow moved by two De Groote 2016
musculotendons, sinew's generated C against SymPy 1.14 (KanesMethod + cse +
ccode) of the same model.

The model
---------
examples/models/elbow_muscles.rs without the wrapping, so that SymPy can
build it exactly: one coordinate `elbow` (F = N.orient_axis(N.z, elbow)), a
forearm rigid body (m 1.5, l 0.3, mass centre -l/2 F.y, central inertia
diag(m l^2/12, 0.0005, m l^2/12) in F), gravity -9.81 N.y, joint damping
-0.05 elbow', a flexor (FIBER_LENGTH_EXPLICIT, l_T_slack 0.17, F_M_max 200,
l_M_opt 0.12) from E + (0.02, 0.25) to E + 0.015 F.x - 0.04 F.y and an
extensor (RIGID_TENDON, l_T_slack 0.17, F_M_max 400, l_M_opt 0.09) from
E + (-0.02, 0.25) to E - 0.02 F.x + 0.01 F.y, both LinearPathway, each with
FirstOrderActivationDeGroote2016.with_defaults.  The activations carry
.initial_activation(0.05) / .default_excitation(0.05) as in the example: they
change only the initial state and the default input (sinew needs an
activation > 0 to find the flexor's equilibrium fiber length at start), not
the rhs.

x = [elbow, elbow', l_M_tilde_flexor, a_flexor, a_extensor], u = [e_flexor,
e_extensor] (sinew's order, checked against the generated header).

  * sinew   `sinew emit MODEL --lang c`; <m>_prepare(p, c) once with the
            header's parameter defaults, then <m>_rhs(t, x, u, c, xdot).
            g, m_fore, l_fore, c_joint are sinew parameters (as in the
            example), so they reach the rhs through c[].
  * SymPy   sympy.physics.mechanics / biomechanics: LinearPathway,
            MusculotendonDeGroote2016.with_defaults(..., musculotendon_dynamics
            =..., tendon_slack_length=Float, ...), loads from to_loads(),
            gravity and a damping torque on F, KanesMethod (q = elbow,
            u = elbow_u, kd: q' = u); qdd = forcing / mass_matrix (1x1),
            zdot = flexor.rhs() ++ extensor.rhs(); curve functions .doit(),
            q' -> u, dynamicsymbols -> x[i], u[i]; sympy.cse over
            [qdot, qdd, zdot]; C99 ccode of every temporary and output inside
            void sympy_rhs(const double *x, const double *u, double *xdot).
            All numbers (including g, m, l, c) are sympy Floats, so SymPy
            folds them at derivation time: SymPy's C has no parameter
            argument.

Both rhs are separate translation units called through an external symbol from
one harness (no LTO), compiled with gcc -std=c99 and exactly the same flags:
-O3, and -O3 -march=native.

Checks first (the script stops if one fails): at 50 random states (and on the
whole timing ring) every xdot component of the two agrees to <= 1e-9 relative
(|a - b| <= 1e-9 max(|a|, |b|)), sinew returns 0, all finite; both builds of a
side agree with each other.

Timing: a ring of 1024 states (elbow in [0.2, 2.0], speed in [-2, 2],
l_M_tilde in [0.6, 1.3], activations in [0.05, 1], excitations in [0, 1];
numpy seed fixed).  One round = PASSES passes over the ring of one variant;
inside a harness run the rounds of sinew and SymPy alternate (start side
swapped every round), and the harness runs of the two flag sets alternate
RUNS times; reported: best (and median) round in ns per rhs evaluation.

Operation counts: sinew from its manifest (functions -> rhs -> ops.total,
sinew's own count: add/mul/div/sqrt/transcendental/other); SymPy by
sympy.count_ops over the cse output (the right-hand sides of the temporaries
plus the reduced expressions, visual breakdown printed: SUB, NEG, DIV and POW
(x**2, sqrt, 1/x) are separate kinds there), so the two totals are counted by
different rules and are only roughly comparable.

Derivation time: sinew `show` and `emit` wall time (best of 5 runs, process
start included; `sinew --version` wall time given as the process-start floor);
SymPy: model + KanesMethod, rhs assembly (doit, substitutions), cse, ccode,
each timed in this process (one run, after imports).

How to run (from the repository root)
-------------------------------------
    python3 tests/peers/muscle_bench.py [--no-build]

Requirements: Python 3, gcc, cargo, `pip install sympy==1.14.0 numpy`.  Runs
`cargo build --release --bin sinew` first unless --no-build; uses
$CARGO_TARGET_DIR/release/sinew when CARGO_TARGET_DIR is set.  Work files in a
temporary directory; the table is printed and written to
tests/peers/muscle_bench_results.txt.  About 20 s.
"""

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

sys.dont_write_bytecode = True

import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
RESULTS = os.path.join(HERE, "muscle_bench_results.txt")

NAME = "elbow_straight"
RING = 1024
NCHECK = 50
PASSES = 300          # passes over the ring per timed round
ROUNDS_PER_RUN = 4    # rounds per variant inside one harness run
RUNS = 5              # harness runs per flag set, flag sets alternating
TOL = 1e-9
SEED = 20240601

FLAGSETS = [("-O3", ["-O3"]), ("-O3 -march=native", ["-O3", "-march=native"])]

SINEW_MODEL = """\
fn elbow_straight() {
    let elbow = coordinate(0.3, 0.0); // flexion from hanging straight down

    let g = parameter(9.81);
    let m_fore = parameter(1.5);
    let l_fore = parameter(0.30);
    let c_joint = parameter(0.05); // joint damping, N m s

    let N = ReferenceFrame::inertial();
    let E = Point::fixed();
    let F = N.orient_axis(N.z, elbow);
    let G = E.locate(-l_fore / 2 * F.y);
    rigid_body(G, F, m_fore, inertia(F, m_fore * l_fore * l_fore / 12, 0.0005, m_fore * l_fore * l_fore / 12));
    gravity(-g * N.y);
    generalized_force(elbow, -c_joint * elbow.dt());

    let flexor_origin = E.locate(0.02 * N.x + 0.25 * N.y);
    let flexor_insertion = E.locate(0.015 * F.x - 0.04 * F.y);
    let flexor_path = LinearPathway::new(flexor_origin, flexor_insertion);
    let flexor_act = FirstOrderActivationDeGroote2016::with_defaults("flexor")
        .initial_activation(0.05)
        .default_excitation(0.05);
    let flexor = MusculotendonDeGroote2016::with_defaults("flexor", flexor_path, flexor_act)
        .musculotendon_dynamics(FIBER_LENGTH_EXPLICIT)
        .tendon_slack_length(0.17)
        .peak_isometric_force(200.0)
        .optimal_fiber_length(0.12);
    actuator(flexor);

    // Extensor: straight from the back of the upper arm to the olecranon.
    let extensor_origin = E.locate(-0.02 * N.x + 0.25 * N.y);
    let olecranon = E.locate(-0.02 * F.x + 0.01 * F.y);
    let extensor_path = LinearPathway::new(extensor_origin, olecranon);
    let extensor_act = FirstOrderActivationDeGroote2016::with_defaults("extensor")
        .initial_activation(0.05)
        .default_excitation(0.05);
    let extensor = MusculotendonDeGroote2016::with_defaults("extensor", extensor_path, extensor_act)
        .tendon_slack_length(0.17)
        .peak_isometric_force(400.0)
        .optimal_fiber_length(0.09);
    actuator(extensor);
}
"""

EXPECTED_STATES = ["l_M_tilde_flexor", "a_flexor", "a_extensor"]
EXPECTED_INPUTS = ["e_flexor", "e_extensor"]


def run(cmd, **kw):
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw)


def sinew_binary():
    target = os.environ.get("CARGO_TARGET_DIR") or os.path.join(ROOT, "target")
    return os.path.join(os.path.abspath(os.path.join(ROOT, target)), "release", "sinew")


# --------------------------------------------------------------------------
# SymPy side
# --------------------------------------------------------------------------

def sympy_side():
    """Derive the model with KanesMethod, cse, ccode.  Returns the C source,
    timings and op counts."""
    t_import = time.perf_counter()
    import sympy as sp
    from sympy.physics.biomechanics import (
        FirstOrderActivationDeGroote2016, MusculotendonDeGroote2016,
        MusculotendonFormulation)
    from sympy.physics.mechanics import (
        KanesMethod, LinearPathway, Point, ReferenceFrame, RigidBody,
        dynamicsymbols, inertia)
    from sympy.printing.c import C99CodePrinter
    times = {"import": time.perf_counter() - t_import}
    Fl = sp.Float

    t0 = time.perf_counter()
    q = dynamicsymbols("elbow")
    u = dynamicsymbols("elbow_u")
    N = ReferenceFrame("N")
    E = Point("E")
    E.set_vel(N, 0)
    F = ReferenceFrame("F")
    F.orient_axis(N, N.z, q)
    F.set_ang_vel(N, u * N.z)
    m, l, g, c = Fl(1.5), Fl(0.3), Fl(9.81), Fl(0.05)
    G = E.locatenew("G", -l / 2 * F.y)
    G.v2pt_theory(E, N, F)
    I = inertia(F, m * l**2 / 12, Fl(0.0005), m * l**2 / 12)
    forearm = RigidBody("forearm", G, F, m, (I, G))

    def fixed(name, vec):
        P = E.locatenew(name, vec)
        P.set_vel(N, 0)
        return P

    def on_forearm(name, vec):
        P = E.locatenew(name, vec)
        P.v2pt_theory(E, N, F)
        return P

    flexor_origin = fixed("flexor_origin", Fl(0.02) * N.x + Fl(0.25) * N.y)
    flexor_insertion = on_forearm("flexor_insertion", Fl(0.015) * F.x - Fl(0.04) * F.y)
    extensor_origin = fixed("extensor_origin", -Fl(0.02) * N.x + Fl(0.25) * N.y)
    olecranon = on_forearm("olecranon", -Fl(0.02) * F.x + Fl(0.01) * F.y)
    flexor_act = FirstOrderActivationDeGroote2016.with_defaults("flexor")
    extensor_act = FirstOrderActivationDeGroote2016.with_defaults("extensor")
    flexor = MusculotendonDeGroote2016.with_defaults(
        "flexor", LinearPathway(flexor_origin, flexor_insertion), flexor_act,
        musculotendon_dynamics=MusculotendonFormulation.FIBER_LENGTH_EXPLICIT,
        tendon_slack_length=Fl(0.17), peak_isometric_force=Fl(200.0),
        optimal_fiber_length=Fl(0.12))
    extensor = MusculotendonDeGroote2016.with_defaults(
        "extensor", LinearPathway(extensor_origin, olecranon), extensor_act,
        musculotendon_dynamics=MusculotendonFormulation.RIGID_TENDON,
        tendon_slack_length=Fl(0.17), peak_isometric_force=Fl(400.0),
        optimal_fiber_length=Fl(0.09))
    loads = [(G, -m * g * N.y), (F, -c * u * N.z)]
    loads += list(flexor.to_loads()) + list(extensor.to_loads())
    kane = KanesMethod(N, q_ind=[q], u_ind=[u], kd_eqs=[q.diff() - u])
    kane.kanes_equations([forearm], loads)
    times["kane"] = time.perf_counter() - t0

    # Full rhs in plain symbols.
    t0 = time.perf_counter()
    X = sp.symbols("x0:5")
    U = sp.symbols("u0:2")
    states = list(flexor.state_vars) + list(extensor.state_vars)
    inputs = list(flexor.input_vars) + list(extensor.input_vars)
    assert [str(s.func) for s in states] == EXPECTED_STATES, states
    assert [str(s.func) for s in inputs] == EXPECTED_INPUTS, inputs
    assert not flexor.constants and not extensor.constants
    rep = {q: X[0], u: X[1], states[0]: X[2], states[1]: X[3], states[2]: X[4],
           inputs[0]: U[0], inputs[1]: U[1]}

    def plain(e):
        e = e.doit().xreplace({q.diff(): u})
        return e.xreplace(rep)

    qdd = plain(kane.forcing[0, 0]) / plain(kane.mass_matrix[0, 0])
    zdot = [plain(e) for e in list(flexor.rhs()) + list(extensor.rhs())]
    exprs = [X[1], qdd] + zdot
    for e in exprs:
        assert e.free_symbols <= set(X) | set(U), e.free_symbols
        assert not e.atoms(sp.Derivative)
    times["rhs"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    replacements, reduced = sp.cse(exprs)
    times["cse"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    names = {X[i]: sp.Symbol(f"x[{i}]") for i in range(5)}
    names.update({U[i]: sp.Symbol(f"u[{i}]") for i in range(2)})
    printer = C99CodePrinter()
    body = []
    for sym, rhs in replacements:
        body.append(f"    const double {sym} = {printer.doprint(rhs.xreplace(names))};")
    for i, e in enumerate(reduced):
        body.append(f"    xdot[{i}] = {printer.doprint(e.xreplace(names))};")
    csrc = ("#include <math.h>\n\n"
            "void sympy_rhs(const double *x, const double *u, double *xdot) {\n"
            + "\n".join(body) + "\n}\n")
    times["ccode"] = time.perf_counter() - t0

    per = [sp.count_ops(r) for _, r in replacements] + [sp.count_ops(e) for e in reduced]
    visual = sp.count_ops([r for _, r in replacements] + list(reduced), visual=True)
    numeric = sp.lambdify(list(X) + list(U), exprs, "numpy")
    return dict(version=sp.__version__, csrc=csrc, times=times, ops=int(sum(per)), numeric=numeric,
                ops_visual=str(visual), ntemps=len(replacements),
                functions=sorted({f.func.__name__ for e in exprs for f in e.atoms(sp.Function)}))


# --------------------------------------------------------------------------
# Harness
# --------------------------------------------------------------------------

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "elbow_straight.h"
#include "data.h"

void sympy_rhs(const double *x, const double *u, double *xdot);

static double p[ELBOW_STRAIGHT_NP > 0 ? ELBOW_STRAIGHT_NP : 1];
static double c[ELBOW_STRAIGHT_NC > 0 ? ELBOW_STRAIGHT_NC : 1];
volatile double sink;

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double round_sinew(long passes, int *bad) {
    double xdot[5];
    int rc = 0;
    double t0 = now();
    for (long k = 0; k < passes; ++k) {
        double acc = 0.0;
        for (int i = 0; i < RING; ++i) {
            rc |= elbow_straight_rhs(0.0, ring_x + 5 * i, ring_u + 2 * i, c, xdot);
            acc += xdot[0] + xdot[1] + xdot[2] + xdot[3] + xdot[4];
        }
        sink += acc;
    }
    double t1 = now();
    *bad |= rc;
    return 1e9 * (t1 - t0) / ((double)passes * RING);
}

static double round_sympy(long passes) {
    double xdot[5];
    double t0 = now();
    for (long k = 0; k < passes; ++k) {
        double acc = 0.0;
        for (int i = 0; i < RING; ++i) {
            sympy_rhs(ring_x + 5 * i, ring_u + 2 * i, xdot);
            acc += xdot[0] + xdot[1] + xdot[2] + xdot[3] + xdot[4];
        }
        sink += acc;
    }
    double t1 = now();
    return 1e9 * (t1 - t0) / ((double)passes * RING);
}

static void dump(const char *set, const double *xs, const double *us, int n) {
    double a[5], b[5];
    for (int i = 0; i < n; ++i) {
        int rc = elbow_straight_rhs(0.0, xs + 5 * i, us + 2 * i, c, a);
        sympy_rhs(xs + 5 * i, us + 2 * i, b);
        printf("%s %d %d", set, i, rc);
        for (int j = 0; j < 5; ++j) printf(" %.17g", a[j]);
        for (int j = 0; j < 5; ++j) printf(" %.17g", b[j]);
        printf("\n");
    }
}

int main(int argc, char **argv) {
    memcpy(p, defaults, sizeof defaults);
    elbow_straight_prepare(p, c);
    if (argc == 2 && strcmp(argv[1], "dump") == 0) {
        dump("check", check_x, check_u, NCHECK);
        dump("ring", ring_x, ring_u, RING);
        return 0;
    }
    if (argc != 4 || strcmp(argv[1], "time") != 0) {
        fprintf(stderr, "usage: %s dump | time PASSES ROUNDS\n", argv[0]);
        return 2;
    }
    long passes = atol(argv[2]);
    int rounds = atoi(argv[3]), bad = 0;
    round_sinew(passes / 4 + 1, &bad);   /* warm-up */
    round_sympy(passes / 4 + 1);
    for (int r = 0; r < rounds; ++r)
        for (int j = 0; j < 2; ++j) {
            int v = (r + j) % 2;
            double ns = v == 0 ? round_sinew(passes, &bad) : round_sympy(passes);
            printf("%s %.4f\n", v == 0 ? "sinew" : "sympy", ns);
        }
    fprintf(stderr, "sink %g\n", sink);
    return bad ? 1 : 0;
}
"""


def c_array(name, values):
    body = ",\n".join("  " + ", ".join(f"{v:.17g}" for v in values[i:i + 5])
                      for i in range(0, len(values), 5))
    return f"static const double {name}[{len(values)}] = {{\n{body}\n}};\n"


def states(rng, n, numeric, stats):
    """n states drawn uniformly from the box, keeping only those where the
    SymPy rhs (numpy lambdify, independent of both C codes) is finite: in a
    part of the box the flexor's tendon is so stretched that the inverse
    force-velocity curve's sinh overflows (l_M_tilde' = +-inf in both codes)."""
    xs, us = [], []
    while sum(len(x) for x in xs) < n:
        m = 2 * n
        x = np.column_stack([rng.uniform(0.2, 2.0, m), rng.uniform(-2.0, 2.0, m),
                             rng.uniform(0.6, 1.3, m), rng.uniform(0.05, 1.0, m),
                             rng.uniform(0.05, 1.0, m)])
        u = rng.uniform(0.0, 1.0, (m, 2))
        with np.errstate(all="ignore"):
            val = numeric(*x.T, *u.T)
        ok = np.all([np.isfinite(np.broadcast_to(v, (m,))) for v in val], axis=0)
        stats["drawn"] += m
        stats["rejected"] += int((~ok).sum())
        xs.append(x[ok])
        us.append(u[ok])
    return np.concatenate(xs)[:n], np.concatenate(us)[:n]


def read_header(path):
    """State, input and parameter lists from the header comment."""
    sections, cur = {}, None
    with open(path) as fh:
        for line in fh:
            s = line.strip().lstrip("*").strip()
            for key in ("Coordinates", "First-order states", "Inputs", "Parameters p"):
                if s.startswith(key):
                    cur = key
                    sections[cur] = []
                    break
            else:
                if cur and s and s[0].isdigit():
                    sections[cur].append(s.split()[1:])
                else:
                    cur = None
    return sections


def build(tmp, sinew, sym):
    src = os.path.join(tmp, NAME + ".sinew")
    with open(src, "w") as fh:
        fh.write(SINEW_MODEL)
    run([sinew, "emit", src, "--lang", "c", "--out", tmp])
    with open(os.path.join(tmp, NAME + ".json")) as fh:
        manifest = json.load(fh)
    hdr = read_header(os.path.join(tmp, NAME + ".h"))
    assert [r[0] for r in hdr["Coordinates"]] == ["elbow"], hdr
    assert [r[0] for r in hdr["First-order states"]] == EXPECTED_STATES, hdr
    assert [r[0] for r in hdr["Inputs"]] == EXPECTED_INPUTS, hdr
    assert [s["name"] for s in manifest["states"]] == EXPECTED_STATES
    sizes = manifest["sizes"]
    assert (sizes["nq"], sizes["nz"], sizes["nx"], sizes["nu"]) == (1, 3, 5, 2), sizes
    defaults = [p["default"] for p in manifest["parameters"]]
    assert defaults == [float(r[2]) for r in hdr["Parameters p"]], (defaults, hdr)
    rhs_ops = next(f["ops"] for f in manifest["functions"] if f["name"] == "rhs")
    with open(os.path.join(tmp, NAME + ".c")) as fh:
        ctext = fh.read()
    start = ctext.index(f"int {NAME}_rhs(")
    rhs_ops["calls"] = call_counts(ctext[start:ctext.index("\n}\n", start)])

    rng = np.random.default_rng(SEED)
    stats = {"drawn": 0, "rejected": 0}
    ring_x, ring_u = states(rng, RING, sym["numeric"], stats)
    check_x, check_u = states(rng, NCHECK, sym["numeric"], stats)
    sym["reject"] = stats
    with open(os.path.join(tmp, "data.h"), "w") as fh:
        fh.write(f"#define RING {RING}\n#define NCHECK {NCHECK}\n")
        fh.write(c_array("defaults", defaults))
        fh.write(c_array("ring_x", ring_x.ravel()))
        fh.write(c_array("ring_u", ring_u.ravel()))
        fh.write(c_array("check_x", check_x.ravel()))
        fh.write(c_array("check_u", check_u.ravel()))
    with open(os.path.join(tmp, "sympy_rhs.c"), "w") as fh:
        fh.write(sym["csrc"])
    with open(os.path.join(tmp, "harness.c"), "w") as fh:
        fh.write(HARNESS)
    exes = {}
    for label, flags in FLAGSETS:
        tag = label.replace(" ", "").replace("-", "_")
        objs = []
        for unit in (NAME, "sympy_rhs", "harness"):
            obj = os.path.join(tmp, f"{unit}{tag}.o")
            run(["gcc", "-std=c99", *flags, "-I", tmp, "-c",
                 os.path.join(tmp, unit + ".c"), "-o", obj])
            objs.append(obj)
        exe = os.path.join(tmp, "harness" + tag)
        run(["gcc", "-std=c99", *flags, *objs, "-o", exe, "-lm"])
        exes[label] = exe
    return exes, rhs_ops, defaults, src


def call_counts(text):
    """Math-function call sites in a C function's text."""
    import re
    names = re.findall(r"\b([A-Za-z_][A-Za-z_0-9]*)\s*\(", text)
    skip = {"if", "for", "while", "return", "isfinite", "sympy_rhs", f"{NAME}_rhs"}
    counts = {}
    for n in names:
        if n not in skip:
            counts[n] = counts.get(n, 0) + 1
    return " ".join(f"{k}:{v}" for k, v in sorted(counts.items()))


def parse_dump(text):
    out = {}
    for line in text.splitlines():
        f = line.split()
        out.setdefault(f[0], []).append((int(f[2]), [float(v) for v in f[3:8]],
                                         [float(v) for v in f[8:13]]))
    return {k: (np.array([r[0] for r in v]), np.array([r[1] for r in v]),
                np.array([r[2] for r in v])) for k, v in out.items()}


def check(exes):
    """Both sides agree (per component, relative) on the check set and the ring,
    in every build.  Returns the worst relative difference per set (-O3)."""
    worst = {}
    base = None
    for label, exe in exes.items():
        data = parse_dump(run([exe, "dump"]).stdout)
        for key, (rc, a, b) in data.items():
            assert (rc == 0).all(), f"{label} {key}: sinew rc != 0"
            assert np.isfinite(a).all() and np.isfinite(b).all(), f"{label} {key}: non-finite"
            scale = np.maximum(np.abs(a), np.abs(b))
            diff = np.abs(a - b)
            rel = np.where(scale > 0, diff / np.where(scale > 0, scale, 1.0), 0.0)
            bad = np.argwhere(rel > TOL)
            assert len(bad) == 0, (f"{label} {key}: sinew and SymPy differ, worst rel "
                                   f"{rel.max():.3e} at state {bad[0][0]} component {bad[0][1]}: "
                                   f"{a[tuple(bad[0])]!r} vs {b[tuple(bad[0])]!r}")
            worst[(label, key)] = (float(rel.max()), rel.max(axis=0),
                                   float(np.abs(a).max(axis=0).max()))
        if base is None:
            base = data
        else:
            for key in data:
                for side in (1, 2):
                    d = np.abs(data[key][side] - base[key][side])
                    s = np.maximum(np.abs(base[key][side]), 1e-300)
                    assert (d <= 1e-12 * s + 1e-300).all(), f"{label} differs from -O3 ({key})"
    return worst, base


def time_runs(exes):
    times = {(label, side): [] for label in exes for side in ("sinew", "sympy")}
    for r in range(RUNS):
        order = list(exes.items()) if r % 2 == 0 else list(reversed(list(exes.items())))
        for label, exe in order:
            out = run([exe, "time", str(PASSES), str(ROUNDS_PER_RUN)]).stdout
            for line in out.splitlines():
                side, ns = line.split()
                times[(label, side)].append(float(ns))
    return times


def wall(cmd, n=5):
    best = float("inf")
    for _ in range(n):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        best = min(best, time.perf_counter() - t0)
    return best


def machine_line(sympy_version):
    cpu = "?"
    with open("/proc/cpuinfo") as fh:
        for line in fh:
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    nproc = run(["nproc"]).stdout.strip()
    gcc = run(["gcc", "-dumpfullversion"]).stdout.strip()
    date = datetime.datetime.now().strftime("%Y-%m-%d %H:%M")
    return (f"{date}  machine: nproc {nproc}, {cpu}  gcc {gcc}  sympy {sympy_version}"
            f"  python {platform.python_version()}  numpy {np.__version__}")


def march_native():
    out = run(["gcc", "-march=native", "-Q", "--help=target"]).stdout
    for line in out.splitlines():
        if line.strip().startswith("-march="):
            return line.split()[-1]
    return "?"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--no-build", action="store_true",
                    help="do not run cargo build --release --bin sinew first")
    args = ap.parse_args()
    if not args.no_build:
        subprocess.run(["cargo", "build", "--release", "--bin", "sinew"], cwd=ROOT, check=True)
    sinew = sinew_binary()
    if not os.path.exists(sinew):
        sys.exit(f"sinew binary not found at {sinew}")
    sinew_version = run([sinew, "--version"]).stdout.strip()

    sym = sympy_side()
    with tempfile.TemporaryDirectory(prefix="muscle_bench_") as tmp:
        exes, rhs_ops, defaults, src = build(tmp, sinew, sym)
        worst, data = check(exes)
        times = time_runs(exes)
        t_show = wall([sinew, "show", src])
        t_emit = wall([sinew, "emit", src, "--lang", "c", "--out", os.path.join(tmp, "again")])
        t_version = wall([sinew, "--version"])

    L = [machine_line(sym["version"])]
    L.append(f"muscle_bench: rhs of an elbow with two De Groote 2016 musculotendons "
             f"(flexor FIBER_LENGTH_EXPLICIT, extensor RIGID_TENDON, straight paths); "
             f"{sinew_version} vs SymPy {sym['version']} KanesMethod + cse + ccode")
    L.append(f"x = [elbow, elbow', l_M_tilde_flexor, a_flexor, a_extensor], "
             f"u = [e_flexor, e_extensor]; sinew parameters at defaults {defaults}")
    L.append(f"gcc -std=c99, each rhs its own translation unit (no LTO); -march=native = "
             f"{march_native()}; ring of {RING} states, {PASSES} passes per round; "
             f"best (median) of {RUNS * ROUNDS_PER_RUN} rounds, sides and flag sets interleaved")
    L.append("")
    L.append(f"  {'flags':20s}{'sinew ns/eval':>22s}{'SymPy ns/eval':>22s}{'SymPy/sinew':>14s}")
    for label, _ in FLAGSETS:
        a, b = times[(label, "sinew")], times[(label, "sympy")]
        cell = lambda t: f"{min(t):8.2f} ({statistics.median(t):7.2f})"  # noqa: E731
        L.append(f"  {label:20s}{cell(a):>22s}{cell(b):>22s}"
                 f"{min(b) / min(a):>9.2f} ({statistics.median(b) / statistics.median(a):.2f})")
    L.append("")
    L.append(f"operation counts: sinew manifest rhs ops.total {rhs_ops['total']} (add "
             f"{rhs_ops['add']} mul {rhs_ops['mul']} div {rhs_ops['div']} sqrt {rhs_ops['sqrt']} "
             f"transc {rhs_ops['transcendental']} other {rhs_ops['other']})")
    L.append(f"                  SymPy sum of sympy.count_ops over the cse output "
             f"({sym['ntemps']} temporaries + 5 outputs): {sym['ops']} = {sym['ops_visual']}")
    L.append("                  (different rules: count_ops has SUB/NEG apart from ADD and "
             "counts x**2, sqrt and 1/x as POW; sinew counts its own C expression tree)")
    L.append(f"math calls in the C text of the rhs: sinew {rhs_ops['calls']} "
             f"({NAME}_sincos is sinew's inline polynomial kernel, not libm); "
             f"SymPy {call_counts(sym['csrc'])} (gcc merges sin+cos into one sincos; "
             f"pow(x, 2) becomes x*x)")
    st = sym["times"]
    L.append(f"derivation: sinew show {t_show * 1e3:.1f} ms, sinew emit (C + header + manifest) "
             f"{t_emit * 1e3:.1f} ms wall, best of 5, process start included (sinew --version "
             f"{t_version * 1e3:.1f} ms)")
    L.append(f"            SymPy model + KanesMethod {st['kane'] * 1e3:.0f} ms, rhs assembly "
             f"(doit, subs) {st['rhs'] * 1e3:.0f} ms, cse {st['cse'] * 1e3:.0f} ms  -> "
             f"Kane + cse {(st['kane'] + st['cse']) * 1e3:.0f} ms, all "
             f"{(st['kane'] + st['rhs'] + st['cse']) * 1e3:.0f} ms; ccode "
             f"{st['ccode'] * 1e3:.0f} ms (import of sympy.physics {st['import'] * 1e3:.0f} ms "
             f"not counted)")
    L.append("")
    for key in ("check", "ring"):
        rel, per, _ = worst[("-O3", key)]
        n = NCHECK if key == "check" else RING
        L.append(f"check ({n} {'random' if key == 'check' else 'ring'} states, -O3 and -O3 "
                 f"-march=native): max |sinew - SymPy| / max(|.|) = {rel:.2e} "
                 f"(per component {', '.join(f'{v:.1e}' for v in per)}), tolerance {TOL:g}; "
                 f"sinew rc 0, all finite")
    _, a, b = data["ring"][0], data["ring"][1], data["ring"][2]
    rj = sym["reject"]
    L.append(f"states: drawn uniformly from the box, {rj['rejected']}/{rj['drawn']} "
             f"({100 * rj['rejected'] / rj['drawn']:.1f}%) rejected because the SymPy rhs "
             f"(numpy) is not finite there (flexor: sinh overflow in the inverse "
             f"force-velocity curve; both C codes give inf there, sinew returns 2); "
             f"kept ring states with |l_M_tilde'| > 1e3: "
             f"{int((np.abs(data['ring'][1][:, 2]) > 1e3).sum())}/{RING}")
    L.append(f"ring magnitudes: max |xdot| per component (sinew) "
             f"{', '.join(f'{v:.3g}' for v in np.abs(a).max(axis=0))}")
    L.append(f"SymPy functions in the rhs: {', '.join(sym['functions'])}")
    text = "\n".join(L) + "\n"
    print(text, end="")
    with open(RESULTS, "w") as fh:
        fh.write(text)


if __name__ == "__main__":
    main()
