"""Peer benchmark: one wrapped path's length + moment arm, sinew's C vs OpenSim.

What it measures
----------------
The cost of evaluating the length L(q) and the moment arm -dL/dq of ONE
muscle path that wraps over one obstacle, on a one-degree-of-freedom model
(a body pinned to the inertial frame about z, coordinate q; the path runs
from A, fixed in the ground, to P, fixed in the body):

  sphere_wrap    WrappingSphere, R = 0.04 at the pin;
                 A = (-0.15, 0.02, 0.01) in N, P = (0.15, 0, -0.01) in B
  cylinder_wrap  WrappingCylinder, R = 0.03 at the pin, axis N.z;
                 A = (-0.15, 0.02, 0) in N, P = (0.15, 0, 0) in B

  * sinew    `sinew emit MODEL --lang c`: <name>_outputs(x, c, y) with
             x = [q, qdot], y = [length, moment_arm], no parameters.  Each
             model is its own translation unit called through an external
             symbol (no LTO), built with gcc -std=c99 at -O2, -O3 and
             -O3 -march=native.  Timed over a ring of 1024 states, one pass =
             1024 calls; a round = PASSES passes; rounds of all variants
             (model x ring) interleaved inside a run, and runs of the three
             builds interleaved round-robin (RUNS times); reported: best
             round (and the median round) in ns per evaluation.
  * OpenSim  4.6 Python API: the same model built by build_model() of
             tests/reference/opensim_wrapping.py (PinJoint about ground z,
             PathSpring whose GeometryPath carries one WrapSphere /
             WrapCylinder of length 10, quadrant "all", method hybrid).  Per
             call: coord.setValue(s, q, False); realizePosition;
             getLength; computeMomentArm, with q stepping through the same
             ring so the path is recomputed every call.  A round is
             OSIM_PASSES passes over each ring (>= 3000 calls), and the
             OpenSim rounds are interleaved with the sinew harness runs so
             both sides sample the same spells of machine load.  Reported,
             for the best (and worst) round, in microseconds: the median
             over the round's calls, and the "ring mean" (mean over the
             ring's states of each state's median), which keeps the ring's
             mix of wrapping and straight states as sinew's ring mean does.
             The Python/SWIG overhead is estimated by the same loop with the
             four API calls replaced by four s.getTime() calls (a trivial
             bound method; its best round's median), and OpenSim is also
             reported with that subtracted.

Two rings of states (qdot = 1.3 everywhere; outputs do not depend on it):
  ring   q_k = -pi + 2 pi k / 1023, k = 0..1023: wrapping and straight states
         (the wrapping fraction is printed);
  q0.1   q_k = 0.1 + 1e-9 k: every state wraps (the setting of the timing in
         tests/reference/opensim_wrapping.py).

Checks (the script stops if one fails): every sinew output on both rings is
finite with return code 0; sinew's length equals the numpy closed form
(tangent + arc + tangent, in the cross-section for the cylinder) to 1e-12 at
all 2 x 1024 states; sinew's moment arm equals -dL/dq of the closed form
(central difference) to 1e-5 (the difference is the finite-difference error,
largest where the path starts to wrap); OpenSim agrees with sinew on length
(1e-9) and moment arm (1e-6) and on which states wrap.  The outputs' op
count is the one sinew writes in its JSON manifest.

How to run (from the repository root)
-------------------------------------
    python3 tests/peers/wrap_bench.py [--no-build]

Requirements: Python 3, gcc, cargo, `pip install opensim==4.6 numpy`.  The
script runs `cargo build --release --bin sinew` first (skip with --no-build)
and uses $CARGO_TARGET_DIR/release/sinew when CARGO_TARGET_DIR is set,
target/release/sinew otherwise.  Models, generated C and binaries live in a
temporary directory.  The table is printed and written to
tests/peers/wrap_bench_results.txt.  About 10-15 s.
"""

import argparse
import datetime
import importlib.util
import json
import math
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
RESULTS = os.path.join(HERE, "wrap_bench_results.txt")
OPENSIM_REF = os.path.join(ROOT, "tests", "reference", "opensim_wrapping.py")

RING = 1024
QDOT = 1.3
PASSES = 1000          # passes over the ring per timed round (~1M calls)
ROUNDS_PER_RUN = 3     # rounds per variant inside one harness run
RUNS = 9               # rounds of (one harness run per build, one OpenSim round)
OSIM_WARMUP_PASSES = 1  # untimed passes over each ring first
OSIM_PASSES = 3         # passes over the ring per kind per round (3072 calls)
LENGTH_TOL = 1e-12     # sinew vs closed form
FD_TOL = 1e-5          # sinew moment arm vs central difference of closed form
FD_STEP = 1e-6
OSIM_LENGTH_TOL = 1e-9
OSIM_MA_TOL = 1e-6

FLAGSETS = [("-O2", ["-O2"]), ("-O3", ["-O3"]),
            ("-O3 -march=native", ["-O3", "-march=native"])]

# The two models, in sinew's language.  The geometry dicts below describe the
# same paths for the closed form and for OpenSim's build_model().
MODELS = {
    "sphere_wrap": """\
fn sphere_wrap() {
    let q = coordinate(0.1, 1.3);
    let N = ReferenceFrame::inertial();
    let O = Point::fixed();
    let B = N.orient_axis(N.z, q);
    rigid_body(O, B, 1.0, inertia(B, 1.0, 1.0, 1.0));
    let A = O.locate(-0.15 * N.x + 0.02 * N.y + 0.01 * N.z);
    let P = O.locate(0.15 * B.x - 0.01 * B.z);
    let path = WrappingSphere::new(0.04, O).wrap(A, P);
    output("length", path.length());
    output("moment_arm", path.moment_arm(q));
}
""",
    "cylinder_wrap": """\
fn cylinder_wrap() {
    let q = coordinate(0.1, 1.3);
    let N = ReferenceFrame::inertial();
    let O = Point::fixed();
    let B = N.orient_axis(N.z, q);
    rigid_body(O, B, 1.0, inertia(B, 1.0, 1.0, 1.0));
    let A = O.locate(-0.15 * N.x + 0.02 * N.y);
    let P = O.locate(0.15 * B.x);
    let path = WrappingCylinder::new(0.03, O, N.z).wrap(A, P);
    output("length", path.length());
    output("moment_arm", path.moment_arm(q));
}
""",
}
GEOMETRY = {
    "sphere_wrap": dict(name="sphere_wrap", kind="sphere", radius=0.04,
                        center=[0.0, 0.0, 0.0], center_on="ground",
                        origin=[-0.15, 0.02, 0.01], insertion_body=[0.15, 0.0, -0.01]),
    "cylinder_wrap": dict(name="cylinder_wrap", kind="cylinder", radius=0.03,
                          center=[0.0, 0.0, 0.0], center_on="ground",
                          origin=[-0.15, 0.02, 0.0], insertion_body=[0.15, 0.0, 0.0]),
}
RINGS = ["ring", "q0.1"]

# --------------------------------------------------------------------------
# Harness: one C file for both models; "dump" prints every output on both
# rings, "time" prints one line per timed round.
# --------------------------------------------------------------------------

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "sphere_wrap.h"
#include "cylinder_wrap.h"

#define RING 1024
static const char *RING_NAMES[2] = {"ring", "q0.1"};
static double xs[2][2 * RING];
volatile double sink;

static void fill_rings(void) {
    const double pi = 3.14159265358979323846;
    for (int k = 0; k < RING; ++k) {
        xs[0][2 * k] = -pi + 2.0 * pi * (double)k / (double)(RING - 1);
        xs[1][2 * k] = 0.1 + 1e-9 * (double)k;
        xs[0][2 * k + 1] = xs[1][2 * k + 1] = 1.3;
    }
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* One round: PASSES passes over a ring, returns ns per evaluation.  The sum
   stays in a register inside a pass and goes to the volatile sink after it,
   so every output is consumed without a memory round trip per call; the
   calls cross a translation unit, so they cannot be dropped either. */
#define DEFINE_MODEL(m, M)                                                    \
static double c_##m[M##_NC > 0 ? M##_NC : 1];                                 \
static double round_##m(const double *x, long passes, int *bad) {             \
    double y[M##_NY];                                                         \
    int rc = 0;                                                               \
    double t0 = now();                                                        \
    for (long p = 0; p < passes; ++p) {                                       \
        double acc = 0.0;                                                     \
        for (int k = 0; k < RING; ++k) {                                      \
            rc |= m##_outputs(x + M##_NX * k, c_##m, y);                      \
            acc += y[0] + y[1];                                               \
        }                                                                     \
        sink += acc;                                                          \
    }                                                                         \
    double t1 = now();                                                        \
    *bad |= rc;                                                               \
    return 1e9 * (t1 - t0) / ((double)passes * RING);                         \
}                                                                             \
static void dump_##m(void) {                                                  \
    double y[M##_NY];                                                         \
    for (int r = 0; r < 2; ++r)                                               \
        for (int k = 0; k < RING; ++k) {                                      \
            int rc = m##_outputs(xs[r] + M##_NX * k, c_##m, y);               \
            printf("%s %s %.17g %d %.17g %.17g\n", #m, RING_NAMES[r],         \
                   xs[r][M##_NX * k], rc, y[0], y[1]);                        \
        }                                                                     \
}

DEFINE_MODEL(sphere_wrap, SPHERE_WRAP)
DEFINE_MODEL(cylinder_wrap, CYLINDER_WRAP)

int main(int argc, char **argv) {
    double p_dummy[1] = {0.0}; /* NP = 0 for both models */
    fill_rings();
    sphere_wrap_prepare(p_dummy, c_sphere_wrap);
    cylinder_wrap_prepare(p_dummy, c_cylinder_wrap);
    if (argc == 2 && strcmp(argv[1], "dump") == 0) {
        dump_sphere_wrap();
        dump_cylinder_wrap();
        return 0;
    }
    if (argc != 4 || strcmp(argv[1], "time") != 0) {
        fprintf(stderr, "usage: %s dump | time PASSES ROUNDS\n", argv[0]);
        return 2;
    }
    long passes = atol(argv[2]);
    int rounds = atoi(argv[3]), bad = 0;
    /* Warm-up: caches, branch predictors, CPU clock. */
    for (int r = 0; r < 2; ++r) {
        round_sphere_wrap(xs[r], passes / 4 + 1, &bad);
        round_cylinder_wrap(xs[r], passes / 4 + 1, &bad);
    }
    /* Variants interleaved, starting variant rotated by round. */
    for (int i = 0; i < rounds; ++i)
        for (int j = 0; j < 4; ++j) {
            int v = (i + j) % 4, r = v % 2;
            double ns = v < 2 ? round_sphere_wrap(xs[r], passes, &bad)
                              : round_cylinder_wrap(xs[r], passes, &bad);
            printf("%s %s %.4f\n", v < 2 ? "sphere_wrap" : "cylinder_wrap",
                   RING_NAMES[r], ns);
        }
    fprintf(stderr, "sink %g\n", sink);
    return bad ? 1 : 0;
}
"""


def run(cmd, **kw):
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw)


def sinew_binary():
    target = os.environ.get("CARGO_TARGET_DIR") or os.path.join(ROOT, "target")
    return os.path.join(os.path.abspath(os.path.join(ROOT, target)), "release", "sinew")


def build_sinew_side(tmp, sinew):
    """Write the models, emit C, compile one harness per flag set."""
    ops = {}
    for name, text in MODELS.items():
        src = os.path.join(tmp, name + ".sinew")
        with open(src, "w") as fh:
            fh.write(text)
        run([sinew, "emit", src, "--lang", "c", "--out", tmp])
        with open(os.path.join(tmp, name + ".json")) as fh:
            manifest = json.load(fh)
        ops[name] = next(f["ops"] for f in manifest["functions"] if f["name"] == "outputs")
    with open(os.path.join(tmp, "harness.c"), "w") as fh:
        fh.write(HARNESS)
    exes = {}
    for label, flags in FLAGSETS:
        tag = label.replace(" ", "").replace("-", "_")
        objs = []
        for unit in list(MODELS) + ["harness"]:
            obj = os.path.join(tmp, f"{unit}{tag}.o")
            run(["gcc", "-std=c99", *flags, "-I", tmp, "-c",
                 os.path.join(tmp, unit + ".c"), "-o", obj])
            objs.append(obj)
        exe = os.path.join(tmp, "harness" + tag)
        run(["gcc", "-std=c99", *flags, *objs, "-o", exe, "-lm"])
        exes[label] = exe
    return exes, ops


def parse_dump(text):
    """{(model, ring): (q, rc, length, moment_arm) arrays}."""
    rows = {}
    for line in text.splitlines():
        m, ring, q, rc, y0, y1 = line.split()
        rows.setdefault((m, ring), []).append((float(q), int(rc), float(y0), float(y1)))
    return {k: tuple(np.array(c) for c in zip(*v)) for k, v in rows.items()}


# --------------------------------------------------------------------------
# Closed form (independent of both codes)
# --------------------------------------------------------------------------

def rz(q, p):
    c, s = math.cos(q), math.sin(q)
    return np.array([c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]])


def closed_form(g, q):
    """(length, wraps): tangent + arc + tangent if the straight segment would
    pass through the obstacle, else the straight distance.  For the cylinder
    it is done in the cross-section perpendicular to z (both ends at z = 0)."""
    A = np.array(g["origin"])
    B = rz(q, g["insertion_body"])
    C = np.array(g["center"])
    R = g["radius"]
    a, b = A - C, B - C
    if g["kind"] == "cylinder":
        assert a[2] == 0.0 and b[2] == 0.0, "closed form assumes no axial rise"
        a[2] = b[2] = 0.0
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    straight = float(np.linalg.norm(B - A))
    if na <= R or nb <= R:
        return straight, False
    gamma = math.atan2(np.linalg.norm(np.cross(a, b)), np.dot(a, b))
    alpha, beta = math.acos(R / na), math.acos(R / nb)
    if gamma <= alpha + beta:
        return straight, False
    return (math.sqrt(na * na - R * R) + math.sqrt(nb * nb - R * R)
            + R * (gamma - alpha - beta)), True


def check_sinew(name, data):
    """Finite, rc 0, length vs closed form, moment arm vs -dL/dq.  Returns
    per ring (wrap count, max |dL|, max |d moment arm|) and the wrap flags."""
    g = GEOMETRY[name]
    out = {}
    for ring in RINGS:
        q, rc, length, ma = data[(name, ring)]
        assert len(q) == RING and (rc == 0).all(), f"{name} {ring}: nonzero return code"
        assert np.isfinite(length).all() and np.isfinite(ma).all(), f"{name} {ring}: not finite"
        cf = [closed_form(g, qi) for qi in q]
        cf_len = np.array([c[0] for c in cf])
        wraps = np.array([c[1] for c in cf])
        dl = np.abs(length - cf_len)
        assert dl.max() <= LENGTH_TOL, f"{name} {ring}: |L - closed form| = {dl.max():.3e}"
        fd = np.array([-(closed_form(g, qi + FD_STEP)[0] - closed_form(g, qi - FD_STEP)[0])
                       / (2 * FD_STEP) for qi in q])
        dm = np.abs(ma - fd)
        assert dm.max() <= FD_TOL, f"{name} {ring}: |moment arm + dL/dq| = {dm.max():.3e}"
        out[ring] = dict(wraps=wraps, max_dl=float(dl.max()), max_dma_fd=float(dm.max()))
    return out


def time_sinew_run(exes, times):
    """One harness run per build (round-robin); appends to
    times[(label, model, ring)] the ns/eval of each round."""
    for label, exe in exes.items():
        res = run([exe, "time", str(PASSES), str(ROUNDS_PER_RUN)])
        for line in res.stdout.splitlines():
            m, ring, ns = line.split()
            times.setdefault((label, m, ring), []).append(float(ns))


# --------------------------------------------------------------------------
# OpenSim
# --------------------------------------------------------------------------

def load_opensim_reference():
    """build_model() of tests/reference/opensim_wrapping.py (imported, not
    copied, so both files build the same OpenSim model)."""
    spec = importlib.util.spec_from_file_location("opensim_wrapping", OPENSIM_REF)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


class OpenSimBench:
    """One OpenSim model: agreement checks at construction, then timed rounds
    (round()) that main() interleaves with the sinew runs, so both sides see
    the same spells of machine load; the best round is reported."""

    KINDS = [("ring", "ring"), ("q0.1", "q0.1"), ("overhead", "ring")]

    def __init__(self, ref, name, sinew_data):
        self.version = ref.osim.GetVersion()
        self.model, self.state, self.coord, self.path = ref.build_model(GEOMETRY[name])
        self.qlists = {r: [float(q) for q in sinew_data[(name, r)][0]] for r in RINGS}
        self.agree = {}
        # Agreement with sinew at every state of both rings (and wrap flags).
        for ring, qs in self.qlists.items():
            _, _, length, ma = sinew_data[(name, ring)]
            ol, om, ow = [], [], []
            for q in qs:
                self.coord.setValue(self.state, q, False)
                self.model.realizePosition(self.state)
                ol.append(self.path.getLength(self.state))
                om.append(self.path.computeMomentArm(self.state, self.coord))
                ow.append(self.path.getCurrentPath(self.state).getSize() > 2)
            dl = float(np.abs(np.array(ol) - length).max())
            dm = float(np.abs(np.array(om) - ma).max())
            assert dl <= OSIM_LENGTH_TOL, f"{name} {ring}: |OpenSim L - sinew L| = {dl:.3e}"
            assert dm <= OSIM_MA_TOL, f"{name} {ring}: |OpenSim r - sinew r| = {dm:.3e}"
            self.agree[ring] = dict(max_dl=dl, max_dma=dm, wraps=np.array(ow))
        self.rounds = {k: [] for k, _ in self.KINDS}   # per round: stats dict
        self.distinct = {k: set() for k, _ in self.KINDS}
        for _ in range(OSIM_WARMUP_PASSES):
            for key, ring in self.KINDS:
                self._pass(key, self.qlists[ring])

    def _pass(self, key, qs):
        """One pass over a ring; per-call ns and the set of lengths."""
        perf = time.perf_counter_ns
        model, state, coord, path = self.model, self.state, self.coord, self.path
        ts, lengths = [], set()
        if key == "overhead":
            # Same loop shape and four bound-method calls, but trivial ones.
            for q in qs:
                t0 = perf()
                state.getTime()
                state.getTime()
                state.getTime()
                state.getTime()
                t1 = perf()
                ts.append(t1 - t0)
            return ts, lengths
        for q in qs:
            # Consecutive q's differ, so every call invalidates the position
            # stage and the path is recomputed.
            t0 = perf()
            coord.setValue(state, q, False)
            model.realizePosition(state)
            length = path.getLength(state)
            path.computeMomentArm(state, coord)
            t1 = perf()
            ts.append(t1 - t0)
            lengths.add(length)
        return ts, lengths

    def round(self):
        passes = {k: [] for k, _ in self.KINDS}
        for _ in range(OSIM_PASSES):               # kinds interleaved pass by pass
            for key, ring in self.KINDS:
                ts, lengths = self._pass(key, self.qlists[ring])
                passes[key].append(ts)
                self.distinct[key] |= lengths
        for key, ps in passes.items():
            arr = np.array(ps, dtype=float) / 1000.0   # us, shape (passes, RING)
            self.rounds[key].append(dict(
                # the brief's figure: median over the round's calls
                median=float(np.median(arr)),
                # commensurate with sinew's ring mean: mean over the states of
                # each state's median (robust to interrupts, keeps the mix)
                state_mean=float(np.median(arr, axis=0).mean())))

    def best(self, key, stat):
        """(best round, worst round) of a statistic, us."""
        vals = [r[stat] for r in self.rounds[key]]
        return min(vals), max(vals)


# --------------------------------------------------------------------------
# Report
# --------------------------------------------------------------------------

def machine_line(osim_version):
    cpu = "?"
    with open("/proc/cpuinfo") as fh:
        for line in fh:
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    nproc = run(["nproc"]).stdout.strip()
    gcc = run(["gcc", "-dumpfullversion"]).stdout.strip()
    date = datetime.datetime.now().strftime("%Y-%m-%d %H:%M")
    return (f"{date}  machine: nproc {nproc}, {cpu}  gcc {gcc}  opensim {osim_version}"
            f"  python {platform.python_version()}  numpy {np.__version__}")


def march_native():
    out = run(["gcc", "-march=native", "-Q", "--help=target"]).stdout
    for line in out.splitlines():
        if line.strip().startswith("-march="):
            return line.split()[-1]
    return "?"


def report(sinew_version, osim_res, sinew_checks, times, ops):
    L = []
    L.append(machine_line(osim_res["sphere_wrap"].version))
    L.append(f"wrap_bench: one wrapped path, length + moment arm per evaluation; {sinew_version}")
    L.append(f"sinew: gcc -std=c99, -march=native = {march_native()}; ring of {RING} states, "
             f"{PASSES} passes per round, best (median) of {RUNS * ROUNDS_PER_RUN} rounds, "
             f"builds and variants interleaved")
    L.append(f"OpenSim: Python, per call setValue(s,q,False)+realizePosition+getLength+"
             f"computeMomentArm; a round = {OSIM_PASSES} passes over each ring "
             f"({OSIM_PASSES * RING} calls) interleaved with the overhead loop; best (worst) of "
             f"{RUNS} rounds, interleaved with the sinew runs")
    L.append("  'median of calls' = median over a round's calls; 'ring mean' = mean over the "
             "ring's states of each state's median (commensurate with sinew's ring mean); "
             "'- ovh' subtracts the best overhead round")
    L.append("rings: 'ring' q = -pi + 2pi k/1023 (wrapping + straight); "
             "'q0.1' q = 0.1 + 1e-9 k (all wrap)")
    for name in MODELS:
        o = osim_res[name]
        ck = sinew_checks[name]
        op = ops[name]
        L.append("")
        L.append(f"{name}  (outputs ops, sinew manifest: total {op['total']} = add {op['add']} "
                 f"mul {op['mul']} div {op['div']} sqrt {op['sqrt']} transc "
                 f"{op['transcendental']} other {op['other']})")
        hdr = [f"ring ({ck['ring']['wraps'].mean() * 100:.1f}% wrap)",
               f"q0.1 ({ck['q0.1']['wraps'].mean() * 100:.0f}% wrap)"]
        L.append(f"  {'':40s}{hdr[0]:>24s}{hdr[1]:>24s}")
        for label, _ in FLAGSETS:
            cells = []
            for ring in RINGS:
                t = times[(label, name, ring)]
                cells.append(f"{min(t):8.2f} ({statistics.median(t):7.2f})")
            L.append(f"  {'sinew C ' + label + ', ns/eval':40s}{cells[0]:>24s}{cells[1]:>24s}")
        ov = o.best("overhead", "median")[0]
        o3 = [min(times[("-O3", name, r)]) for r in RINGS]

        def row(label, vals, fmt="{:24.2f}", extra=""):
            L.append(f"  {label:40s}" + "".join(fmt.format(v) for v in vals) + extra)

        for stat, what in (("median", "median of calls"), ("state_mean", "ring mean")):
            raw = [o.best(r, stat)[0] for r in RINGS]
            worst = [o.best(r, stat)[1] for r in RINGS]
            net = [x - ov for x in raw]
            row(f"OpenSim {what}, us/call", [f"{a:8.2f} ({b:7.2f})" for a, b in zip(raw, worst)],
                fmt="{:>24s}")
            row(f"OpenSim {what} - ovh, us/call", net,
                extra=f"   (overhead {ov * 1000:.0f} ns: 4 x s.getTime())"
                if stat == "median" else "")
            ratios = [f"{1000 * raw[i] / o3[i]:.0f}x / {1000 * net[i] / o3[i]:.0f}x"
                      for i in range(2)]
            row(f"ratio {what} / sinew -O3, raw/-ovh", ratios, fmt="{:>24s}")
        mism = sum(int((o.agree[r]["wraps"] != ck[r]["wraps"]).sum()) for r in RINGS)
        L.append(f"  checks (both rings): max|L - closed form| "
                 f"{max(ck[r]['max_dl'] for r in RINGS):.1e}, "
                 f"max|r + dL/dq (closed form, central diff)| "
                 f"{max(ck[r]['max_dma_fd'] for r in RINGS):.1e}; OpenSim vs sinew "
                 f"max|dL| {max(o.agree[r]['max_dl'] for r in RINGS):.1e}, "
                 f"max|dr| {max(o.agree[r]['max_dma'] for r in RINGS):.1e}")
        L.append(f"  wrapping on 'ring': {int(ck['ring']['wraps'].sum())}/{RING} states "
                 f"(closed form; OpenSim's getCurrentPath disagrees on {mism}); OpenSim "
                 f"distinct lengths in the timed calls: ring {len(o.distinct['ring'])}, "
                 f"q0.1 {len(o.distinct['q0.1'])}")
    return "\n".join(L) + "\n"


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

    with tempfile.TemporaryDirectory(prefix="wrap_bench_") as tmp:
        exes, ops = build_sinew_side(tmp, sinew)
        data = parse_dump(run([exes["-O3"], "dump"]).stdout)
        # The other builds must compute the same numbers (up to rounding).
        for label, exe in exes.items():
            other = parse_dump(run([exe, "dump"]).stdout)
            for key, (_, _, l0, m0) in data.items():
                _, _, l1, m1 = other[key]
                assert np.abs(l1 - l0).max() <= 1e-13 and np.abs(m1 - m0).max() <= 1e-12, \
                    f"{label} differs from -O3 on {key}"
        checks = {name: check_sinew(name, data) for name in MODELS}

        ref = load_opensim_reference()
        osim_res = {name: OpenSimBench(ref, name, data) for name in MODELS}
        for name in MODELS:
            for ring in RINGS:
                mism = int((osim_res[name].agree[ring]["wraps"]
                            != checks[name][ring]["wraps"]).sum())
                assert mism == 0, f"{name} {ring}: OpenSim and closed form disagree on wrapping"

        # Timing: sinew builds and OpenSim rounds interleaved.
        times = {}
        for _ in range(RUNS):
            time_sinew_run(exes, times)
            for bench in osim_res.values():
                bench.round()

    text = report(sinew_version, osim_res, checks, times, ops)
    print(text, end="")
    with open(RESULTS, "w") as fh:
        fh.write(text)


if __name__ == "__main__":
    main()
