"""Peer benchmark: sinew's generated rhs against Pinocchio's ABA on kinematic chains.

What it measures
----------------
The cost of one forward-dynamics evaluation of an N-link serial chain:
sinew's generated C function  <model>_rhs(t, x, u, c, xdot)  (x = [q; qd] ->
xdot = [qd; M^-1 f], the LDL^T solve of M qdd = f included) against
Pinocchio 4.1's articulated-body algorithm  pinocchio.aba(model, data, q, v,
tau)  with tau = 0 (the same qdd).

Two families of chains, every link l = 1, m = 1, no springs, no damping:

  * planar   N links hanging by relative angles about z (each link's frame
             A_i = A_{i-1}.orient_axis(A_{i-1}.z, q_i)), exactly like
             codegen/src/samples.rs's n_link_chain without its spring:
             rigid body at l_i/2 * A_i.x, inertia(A_i, 0, 0, I_i) with
             I_i = 0.08, next joint at l_i * A_i.x, gravity(-g * N.y),
             g = 9.81.  Pinocchio: JointModelRZ.
  * spatial  the joint axes cycle x, y, z (A1 about N.x, A2 about A1.y,
             A3 about A2.z, A4 about A3.x, ...); rigid body at l_i/2 * A_i.x
             with central inertia diag(0.02, 0.08, 0.08) in A_i, next joint
             at l_i * A_i.x, gravity(-g * N.z).  Pinocchio: JointModelRX /
             RY / RZ in turn.

The script writes the sinew model sources itself (target/tree-bench/
<family>_<N>/<family>_<N>.rs) and builds the same chains with Pinocchio's
Model API (addJoint with an SE3 placement of l_{i-1} along the parent's x,
appendBodyToJoint with Inertia(m, lever = [l_i/2, 0, 0], diag(...)),
model.gravity set to match).  sinew's q are the relative joint angles, which
is what Pinocchio's revolute joint positions are, so q, qd and qdd are
compared entry by entry.

Checks (before any timing; a failure makes the exit status 1)
-------------------------------------------------------------
  1. `SINEW eval MODEL` at --checks random states (q in [-pi, pi], qd in
     [-2, 2], JSON lines {"q":[...],"qd":[...]} on stdin): its "qdd" against
     pinocchio.aba, max_i |a_i - b_i| / max(1, max_i |b_i|) <= 1e-9.
  2. The compiled C rhs (both flag sets) on every state of the timing ring,
     the same measure against pinocchio.aba, and xdot[0:N] == qd exactly; no
     nonzero return code.

Timing
------
  * sinew: the generated <model>.c and a harness are separate translation
    units (no LTO), compiled by gcc with -O3, and again with -O3
    -march=native.  The harness calls <model>_prepare once (parameters at
    their defaults) and then <model>_rhs over a ring of --ring varied states
    (the same ring Pinocchio gets), passes calibrated to about --seconds per
    repetition; ns per call.
  * Pinocchio, three ways:
      - "batched": pinocchio.abaInParallel(1, ModelPool(model, 1), Q, V, TAU,
        A) on the whole ring as (N x ring) Fortran-order matrices: one Python
        call, then a C++ loop of aba(model, data, q.col(i), v.col(i),
        tau.col(i), Convention::WORLD) over the columns on one OpenMP thread.
        This is Pinocchio's C++ speed as shipped in the wheel (its compiled
        instantiation, the wheel's own compiler flags), with the Python call
        amortised over the ring.  It is the number the ratios use.
      - "py": a Python loop of pinocchio.aba(model, data, q, v, tau) over the
        ring, with the default Convention.LOCAL and with Convention.WORLD.
      - "py-ovh": the Python-loop WORLD time minus the Python call overhead,
        estimated in the same round as  py_WORLD(1 joint) - batched(1 joint)
        (a one-joint chain of the same family).
    The wheel ships no C++ benchmark program for aba, and it ships
    Pinocchio's headers but not Eigen's, so no header-compiled
    (-march=native) Pinocchio is measured here.
  * --rounds rounds, each timing every variant once in turn (sinew -O3,
    sinew native, Pinocchio batched N, batched 1, py LOCAL N, py WORLD N,
    py WORLD 1); medians over the rounds are reported, and the per-round
    ratios Pinocchio batched / sinew.

Code size: the sinew rhs operation counts (add, mul, div, sqrt, transcendental;
from the <model>.json manifest that `sinew emit` writes beside the C), the size
of <model>.c in bytes, the wall time of `gcc -O2 -c <model>.c`, and the wall time
of `sinew emit` itself (parse, derive, optimise, render).

How to run (from the repository root)
-------------------------------------
    pip install pin==4.1.0
    python3 tests/peers/tree_bench.py [--sinew target/release/sinew] [--sizes 8,12,20]
        [--families planar,spatial] [--rounds 7] [--seconds 0.2] [--ring 1024] [--checks 16]

Requirements: Python 3, numpy, gcc, pin 4.1.0 (module pinocchio), a built sinew
binary.  Build artefacts go to target/tree-bench/; the table is printed and
written to tests/peers/tree_bench_results.txt.  Everything runs one process
at a time (one thread for Pinocchio as well).
"""

import argparse
import gc
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
BUILD = os.path.join(ROOT, "target", "tree-bench")
RESULTS = os.path.join(HERE, "tree_bench_results.txt")
DEFAULT_SINEW = os.path.join(
    os.environ.get("CARGO_TARGET_DIR") or os.path.join(ROOT, "target"), "release", "sinew")

CC = "gcc"
FLAGSETS = [("O3", ["-O3"]), ("native", ["-O3", "-march=native"])]
COMPILE_TIME_FLAGS = ["-O2"]

L, MASS, G = 1.0, 1.0, 9.81
PLANAR_I = 0.08
SPATIAL_I = (0.02, 0.08, 0.08)
AXES = "xyz"
TOL = 1e-9


# --------------------------------------------------------------------------
# Model sources (sinew) and models (Pinocchio)
# --------------------------------------------------------------------------

def model_name(family, n):
    return "%s_%d" % (family, n)


def planar_source(n):
    """codegen/src/samples.rs's n_link_chain(n) without the spring and its output."""
    s = ["fn %s() {" % model_name("planar", n)]
    for i in range(1, n + 1):
        s.append("    let q%d = coordinate(%.2f, 0.0);" % (i, 0.1 * i))
    for i in range(1, n + 1):
        s.append("    let l%d = parameter(%r);" % (i, L))
        s.append("    let m%d = parameter(%r);" % (i, MASS))
        s.append("    let I%d = parameter(%r);" % (i, PLANAR_I))
    s.append("    let g = parameter(%r);" % G)
    s.append("    let N = ReferenceFrame::inertial();")
    s.append("    let O = Point::fixed();")
    frame, joint = "N", "O"
    for i in range(1, n + 1):
        s.append("    let A{i} = {f}.orient_axis({f}.z, q{i});".format(i=i, f=frame))
        s.append("    let G{i} = {j}.locate(l{i} / 2 * A{i}.x);".format(i=i, j=joint))
        s.append("    let P{i} = {j}.locate(l{i} * A{i}.x);".format(i=i, j=joint))
        s.append("    rigid_body(G{i}, A{i}, m{i}, inertia(A{i}, 0, 0, I{i}));".format(i=i))
        frame, joint = "A%d" % i, "P%d" % i
    s.append("    gravity(-g * N.y);")
    s.append("}")
    return "\n".join(s) + "\n"


def spatial_source(n):
    s = ["fn %s() {" % model_name("spatial", n)]
    for i in range(1, n + 1):
        s.append("    let q%d = coordinate(%.2f, 0.0);" % (i, 0.1 * i))
    for i in range(1, n + 1):
        s.append("    let l%d = parameter(%r);" % (i, L))
        s.append("    let m%d = parameter(%r);" % (i, MASS))
        for ax, v in zip(("Ixx", "Iyy", "Izz"), SPATIAL_I):
            s.append("    let %s%d = parameter(%r);" % (ax, i, v))
    s.append("    let g = parameter(%r);" % G)
    s.append("    let N = ReferenceFrame::inertial();")
    s.append("    let O = Point::fixed();")
    frame, joint = "N", "O"
    for i in range(1, n + 1):
        ax = AXES[(i - 1) % 3]
        s.append("    let A{i} = {f}.orient_axis({f}.{a}, q{i});".format(i=i, f=frame, a=ax))
        s.append("    let G{i} = {j}.locate(l{i} / 2 * A{i}.x);".format(i=i, j=joint))
        s.append("    let P{i} = {j}.locate(l{i} * A{i}.x);".format(i=i, j=joint))
        s.append("    rigid_body(G{i}, A{i}, m{i}, inertia(A{i}, Ixx{i}, Iyy{i}, Izz{i}));"
                 .format(i=i))
        frame, joint = "A%d" % i, "P%d" % i
    s.append("    gravity(-g * N.z);")
    s.append("}")
    return "\n".join(s) + "\n"


SOURCES = {"planar": planar_source, "spatial": spatial_source}


def pin_model(family, n):
    import pinocchio as pin
    model = pin.Model()
    parent = 0
    for i in range(1, n + 1):
        if family == "planar":
            joint = pin.JointModelRZ()
            rot_inertia = np.diag([0.0, 0.0, PLANAR_I])
        else:
            joint = [pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ][(i - 1) % 3]()
            rot_inertia = np.diag(SPATIAL_I)
        # joint i sits at l_{i-1} along the parent's x axis (the root at the origin)
        placement = pin.SE3(np.eye(3), np.array([L if i > 1 else 0.0, 0.0, 0.0]))
        jid = model.addJoint(parent, joint, placement, "j%d" % i)
        model.appendBodyToJoint(
            jid, pin.Inertia(MASS, np.array([L / 2, 0.0, 0.0]), rot_inertia), pin.SE3.Identity())
        parent = jid
    g = np.array([0.0, -G, 0.0]) if family == "planar" else np.array([0.0, 0.0, -G])
    model.gravity = pin.Motion(g, np.zeros(3))
    return model


def random_states(rng, n, count):
    q = rng.uniform(-np.pi, np.pi, (count, n))
    qd = rng.uniform(-2.0, 2.0, (count, n))
    return q, qd


def relerr(a, b):
    """max_i |a_i - b_i| / max(1, max_i |b_i|) for one state."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if not np.all(np.isfinite(a)):
        return float("inf")
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


# --------------------------------------------------------------------------
# The C harness
# --------------------------------------------------------------------------

HARNESS = r"""
/* Generated by tests/peers/tree_bench.py -- timing harness for @MODEL@. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "@MODEL@.h"

#define NQ @UP@_NQ
#define NX @UP@_NX
static const double P[@UP@_NP > 0 ? @UP@_NP : 1] = {@PARAMS@};
static double C[@UP@_NC > 0 ? @UP@_NC : 1];
static double *ring;
static long R;
static volatile double sink;

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double run(long passes) {
    double acc = 0.0, xd[NX];
    for (long r = 0; r < passes; r++)
        for (long i = 0; i < R; i++) {
            acc += @MODEL@_rhs(0.0, ring + i * NX, NULL, C, xd);
            acc += xd[NQ] + xd[NX - 1];
        }
    return acc;
}

int main(int argc, char **argv) {
    if (argc < 3) { fprintf(stderr, "usage: %s RING.bin check OUT.bin | calibrate SECONDS | time PASSES REPS\n", argv[0]); return 2; }
    FILE *fh = fopen(argv[1], "rb");
    if (!fh) { perror(argv[1]); return 2; }
    fseek(fh, 0, SEEK_END);
    long bytes = ftell(fh);
    fseek(fh, 0, SEEK_SET);
    R = bytes / (long)(sizeof(double) * NX);
    ring = malloc(sizeof(double) * (size_t)(R * NX));
    if (!ring || R < 1 || fread(ring, sizeof(double) * NX, (size_t)R, fh) != (size_t)R) { fprintf(stderr, "bad ring\n"); return 2; }
    fclose(fh);
    @MODEL@_prepare(P, C);

    if (!strcmp(argv[2], "check") && argc > 3) {
        FILE *out = fopen(argv[3], "wb");
        if (!out) { perror(argv[3]); return 2; }
        int fails = 0;
        double xd[NX];
        for (long i = 0; i < R; i++) {
            fails += @MODEL@_rhs(0.0, ring + i * NX, NULL, C, xd) != 0;
            fwrite(xd, sizeof(double), NX, out);
        }
        fclose(out);
        printf("FAILS %d\n", fails);
    } else if (!strcmp(argv[2], "calibrate") && argc > 3) {
        double seconds = atof(argv[3]);
        double t0 = now();
        while (now() - t0 < 0.1) sink += run(1);
        long n = 1;
        for (;;) {
            double t = now();
            sink += run(n);
            double dt = now() - t;
            if (dt > 0.05 || n > (1L << 40)) {
                double want = seconds / dt * (double)n;
                printf("PASSES %ld\n", want < 1.0 ? 1L : (long)want);
                break;
            }
            n *= 2;
        }
    } else if (!strcmp(argv[2], "time") && argc > 4) {
        long passes = atol(argv[3]);
        int reps = atoi(argv[4]);
        sink += run(passes / 4 > 0 ? passes / 4 : 1); /* warm-up */
        printf("TIME");
        for (int r = 0; r < reps; r++) {
            double t = now();
            sink += run(passes);
            double dt = now() - t;
            printf(" %.4f", dt * 1e9 / ((double)passes * (double)R));
        }
        printf("\n");
    } else {
        fprintf(stderr, "bad arguments\n");
        return 2;
    }
    printf("CHECKSUM %.17g\n", (double)sink);
    return 0;
}
"""


def run(cmd, timeout=None, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kw)


def rel(path):
    return os.path.relpath(path, ROOT) if os.path.isabs(path) else path


# --------------------------------------------------------------------------
# Pinocchio timing
# --------------------------------------------------------------------------

class PinBench:
    """Pinocchio's aba over the ring: batched (C++ loop) and Python loop."""

    def __init__(self, model, Q, V):
        import pinocchio as pin
        self.pin = pin
        self.model = model
        self.data = model.createData()
        self.pool = pin.ModelPool(model, 1)
        self.Q = np.asfortranarray(Q.T)          # nq x ring, column per state
        self.V = np.asfortranarray(V.T)
        self.T = np.zeros_like(self.V, order="F")
        self.A = np.zeros_like(self.V, order="F")
        self.qs = [np.ascontiguousarray(q) for q in Q]
        self.vs = [np.ascontiguousarray(v) for v in V]
        self.tau = np.zeros(model.nv)
        self.ring = len(self.qs)
        self.calls = {}

    def batched_once(self):
        self.pin.abaInParallel(1, self.pool, self.Q, self.V, self.T, self.A)
        return self.A

    def _time_batched(self, calls):
        f, pool, Q, V, T, A = self.pin.abaInParallel, self.pool, self.Q, self.V, self.T, self.A
        t = time.perf_counter()
        for _ in range(calls):
            f(1, pool, Q, V, T, A)
        return time.perf_counter() - t

    def _time_py(self, passes, conv):
        aba, model, data, tau = self.pin.aba, self.model, self.data, self.tau
        pairs = list(zip(self.qs, self.vs))
        t = time.perf_counter()
        if conv is None:
            for _ in range(passes):
                for q, v in pairs:
                    aba(model, data, q, v, tau)
        else:
            for _ in range(passes):
                for q, v in pairs:
                    aba(model, data, q, v, tau, conv)
        return time.perf_counter() - t

    def _timer(self, kind):
        W = self.pin.Convention.WORLD
        return {"batched": lambda k: self._time_batched(k),
                "py_local": lambda k: self._time_py(k, None),
                "py_world": lambda k: self._time_py(k, W)}[kind]

    def calibrate(self, kind, seconds):
        f = self._timer(kind)
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < 0.05:
            f(1)
        n = 1
        while True:
            dt = f(n)
            if dt > 0.05:
                break
            n *= 2
        self.calls[kind] = max(1, int(round(seconds / dt * n)))

    def time(self, kind):
        """ns per aba call."""
        k = self.calls[kind]
        f = self._timer(kind)
        gc_was = gc.isenabled()
        gc.disable()
        try:
            f(max(1, k // 8))  # warm-up
            dt = f(k)
        finally:
            if gc_was:
                gc.enable()
        return dt * 1e9 / (k * self.ring)


# --------------------------------------------------------------------------
# One chain
# --------------------------------------------------------------------------

def bench_chain(family, n, args, sinew, one_joint, log):
    import pinocchio as pin
    name = model_name(family, n)
    bdir = os.path.join(BUILD, name)
    cdir = os.path.join(bdir, "c")
    os.makedirs(cdir, exist_ok=True)
    row = dict(family=family, n=n, name=name, ok=True, notes=[])
    src = os.path.join(bdir, name + ".rs")
    with open(src, "w") as fh:
        fh.write(SOURCES[family](n))

    # ---- sinew emit ----
    log("  %s: sinew emit ..." % name)
    t0 = time.perf_counter()
    try:
        r = run([sinew, "emit", src, "--out", cdir, "--lang", "c"], timeout=args.timeout)
    except subprocess.TimeoutExpired:
        row.update(ok=False, error="sinew emit timed out after %g s" % args.timeout)
        return row
    row["emit_s"] = time.perf_counter() - t0
    if r.returncode != 0:
        row.update(ok=False, error="sinew emit failed: " + (r.stderr.strip() or r.stdout.strip())[:500])
        return row
    row["emit_table"] = r.stdout
    cfile, hfile, jfile = (os.path.join(cdir, name + e) for e in (".c", ".h", ".json"))
    with open(jfile) as fh:
        manifest = json.load(fh)
    rhs = next(f for f in manifest["functions"] if f["name"] == "rhs")
    row["ops"] = rhs["ops"]
    row["c_bytes"] = os.path.getsize(cfile)
    row["h_bytes"] = os.path.getsize(hfile)
    nq, nx = manifest["sizes"]["nq"], manifest["sizes"]["nx"]
    if nq != n or nx != 2 * n:
        row.update(ok=False, error="unexpected sizes %r" % manifest["sizes"])
        return row
    names = [c["name"] for c in manifest["coordinates"]]
    if names != ["q%d" % i for i in range(1, n + 1)]:
        row.update(ok=False, error="unexpected coordinate order %r" % names)
        return row
    params = [p["default"] for p in manifest["parameters"]]

    model = pin_model(family, n)
    data = model.createData()
    rng = np.random.default_rng(20260 + 1000 * (family == "spatial") + n)

    # ---- check 1: sinew eval against pinocchio.aba ----
    log("  %s: sinew eval at %d random states ..." % (name, args.checks))
    qc, qdc = random_states(rng, n, args.checks)
    lines = "".join(json.dumps({"q": list(map(float, q)), "qd": list(map(float, v))}) + "\n"
                    for q, v in zip(qc, qdc))
    t0 = time.perf_counter()
    try:
        r = run([sinew, "eval", src], input=lines, timeout=args.timeout)
    except subprocess.TimeoutExpired:
        row.update(ok=False, error="sinew eval timed out")
        return row
    row["eval_s"] = time.perf_counter() - t0
    answers = [json.loads(l) for l in r.stdout.splitlines() if l.strip()]
    worst = 0.0
    if r.returncode != 0 or len(answers) != args.checks or any("error" in a for a in answers):
        row["ok"] = False
        row["notes"].append("sinew eval failed: %s" % (r.stderr.strip() or r.stdout[:300]))
        worst = float("inf")
    else:
        for a, q, v in zip(answers, qc, qdc):
            ref = pin.aba(model, data, q, v, np.zeros(n))
            worst = max(worst, relerr(a["qdd"], ref))
    row["eval_err"] = worst
    row["ok"] &= worst <= TOL

    # ---- the ring ----
    Q, V = random_states(rng, n, args.ring)
    X = np.ascontiguousarray(np.hstack([Q, V]))
    ring_file = os.path.join(bdir, "ring.bin")
    X.tofile(ring_file)
    ref = np.array([pin.aba(model, data, q, v, np.zeros(n)) for q, v in zip(Q, V)])

    # ---- compile ----
    up = name.upper()
    harness = os.path.join(bdir, "harness.c")
    with open(harness, "w") as fh:
        fh.write(HARNESS.replace("@MODEL@", name).replace("@UP@", up)
                 .replace("@PARAMS@", ", ".join(repr(float(p)) for p in params)))
    log("  %s: gcc %s -c (%d bytes of C) ..." % (name, " ".join(COMPILE_TIME_FLAGS), row["c_bytes"]))
    obj = os.path.join(bdir, name + "_O2.o")
    t0 = time.perf_counter()
    subprocess.run([CC, *COMPILE_TIME_FLAGS, "-c", cfile, "-o", obj], check=True)
    row["gcc_O2_s"] = time.perf_counter() - t0
    row["cmds"] = ["%s %s -c %s -o %s" % (CC, " ".join(COMPILE_TIME_FLAGS), rel(cfile), rel(obj))]
    exes = {}
    row["gcc_s"] = {}
    for tag, flags in FLAGSETS:
        log("  %s: gcc %s ..." % (name, " ".join(flags)))
        mobj = os.path.join(bdir, "%s_%s.o" % (name, tag))
        hobj = os.path.join(bdir, "harness_%s.o" % tag)
        exe = os.path.join(bdir, "bench_%s" % tag)
        cmds = [[CC, *flags, "-c", cfile, "-o", mobj],
                [CC, *flags, "-I" + cdir, "-c", harness, "-o", hobj],
                [CC, *flags, mobj, hobj, "-o", exe, "-lm"]]
        t0 = time.perf_counter()
        subprocess.run(cmds[0], check=True)
        row["gcc_s"][tag] = time.perf_counter() - t0
        for c in cmds[1:]:
            subprocess.run(c, check=True)
        row["cmds"] += [" ".join(rel(a) if a.startswith(ROOT) else
                                 ("-I" + rel(a[2:]) if a.startswith("-I" + ROOT) else a)
                                 for a in c) for c in cmds]
        exes[tag] = exe

    # ---- check 2: compiled rhs on the whole ring ----
    row["c_err"] = {}
    for tag, exe in exes.items():
        out = os.path.join(bdir, "xdot_%s.bin" % tag)
        r = run([exe, ring_file, "check", out])
        fails = int(re.search(r"FAILS (\d+)", r.stdout).group(1)) if r.returncode == 0 else -1
        xd = np.fromfile(out, dtype=np.float64).reshape(-1, nx) if r.returncode == 0 else None
        if xd is None or xd.shape[0] != args.ring:
            err = float("inf")
        else:
            err = max(relerr(a, b) for a, b in zip(xd[:, n:], ref))
            if not np.array_equal(xd[:, :n], V):
                err = float("inf")
                row["notes"].append("%s: xdot[0:N] != qd" % tag)
        if fails:
            row["notes"].append("%s: %d nonzero return codes" % (tag, fails))
        row["c_err"][tag] = err
        row["ok"] &= err <= TOL and fails == 0

    # ---- Pinocchio setup and its own consistency (batched WORLD vs py LOCAL) ----
    pb = PinBench(model, Q, V)
    A = pb.batched_once()
    row["pin_batched_vs_local"] = max(relerr(a, b) for a, b in zip(A.T, ref))
    row["ok"] &= row["pin_batched_vs_local"] <= TOL

    # ---- timing ----
    log("  %s: calibrating ..." % name)
    passes = {}
    for tag, exe in exes.items():
        r = run([exe, ring_file, "calibrate", str(args.seconds)])
        passes[tag] = int(re.search(r"PASSES (\d+)", r.stdout).group(1))
    for kind in ("batched", "py_local", "py_world"):
        pb.calibrate(kind, args.seconds)
    if "batched" not in one_joint.calls:
        for kind in ("batched", "py_world"):
            one_joint.calibrate(kind, args.seconds)

    series = {k: [] for k in ("sinew_O3", "sinew_native", "pin_batched", "pin_batched_1",
                              "pin_py_local", "pin_py_world", "pin_py_world_1")}
    log("  %s: %d rounds ..." % (name, args.rounds))
    for _ in range(args.rounds):
        for tag, exe in exes.items():
            r = run([exe, ring_file, "time", str(passes[tag]), "1"])
            series["sinew_" + tag].append(float(r.stdout.split()[1]))
        series["pin_batched"].append(pb.time("batched"))
        series["pin_batched_1"].append(one_joint.time("batched"))
        series["pin_py_local"].append(pb.time("py_local"))
        series["pin_py_world"].append(pb.time("py_world"))
        series["pin_py_world_1"].append(one_joint.time("py_world"))
    ovh = [a - b for a, b in zip(series["pin_py_world_1"], series["pin_batched_1"])]
    series["overhead"] = ovh
    series["pin_py_corr"] = [a - o for a, o in zip(series["pin_py_world"], ovh)]
    series["ratio_O3"] = [p / s for p, s in zip(series["pin_batched"], series["sinew_O3"])]
    series["ratio_native"] = [p / s for p, s in zip(series["pin_batched"], series["sinew_native"])]
    series["ratio_py_corr"] = [p / s for p, s in zip(series["pin_py_corr"], series["sinew_O3"])]
    row["series"] = series
    row["med"] = {k: statistics.median(v) for k, v in series.items()}
    return row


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


def report(rows, args, sinew, sinew_version):
    import pinocchio as pin
    gcc_version = run([CC, "-dumpfullversion"]).stdout.strip()
    out = []
    out.append("tree benchmark: sinew rhs (x -> [qd; M^-1 f]) vs Pinocchio aba (tau = 0) on N-link chains")
    out.append("sinew: %s (%s)" % (rel(os.path.abspath(sinew)) if os.path.abspath(sinew).startswith(ROOT)
                                   else sinew, sinew_version))
    out.append("pinocchio %s, numpy %s, python %s; cpu: %s (%d logical)"
               % (pin.__version__, np.__version__, platform.python_version(), cpu_name(),
                  os.cpu_count() or 0))
    out.append("gcc %s; sinew C and harness separate translation units, no LTO; "
               "ring of %d random states (q in [-pi,pi], qd in [-2,2]); %d rounds x ~%.2f s per variant, "
               "interleaved; medians (ns per call)" % (gcc_version, args.ring, args.rounds, args.seconds))
    out.append("")
    out.append("sinew O3 / native: generated rhs, gcc -O3 / gcc -O3 -march=native (prepare hoisted)")
    out.append("pin batched: pinocchio.abaInParallel, 1 thread, C++ loop over the ring (Convention.WORLD), "
               "the wheel's compiled code")
    out.append("pin py LOCAL / WORLD: Python loop of pinocchio.aba(model, data, q, v, tau[, Convention.WORLD])")
    out.append("pin py-ovh: py WORLD minus the Python call overhead, "
               "overhead = py WORLD(1 joint) - batched(1 joint), same round")
    out.append("ratio: pin batched / sinew (> 1: sinew is faster), median of the per-round ratios")
    out.append("")
    hdr = ("%-8s %3s | %9s %9s | %9s %9s %9s %9s %8s | %8s %8s %8s" %
           ("family", "N", "sinew O3", "native", "pin batch", "py LOCAL", "py WORLD",
            "py-ovh", "overhead", "ratio O3", "r native", "r py-ovh"))
    out.append(hdr)
    out.append("-" * len(hdr))
    for r in rows:
        if "med" not in r:
            out.append("%-8s %3d | %s" % (r["family"], r["n"], r.get("error", "not measured")))
            continue
        m = r["med"]
        out.append("%-8s %3d | %9.1f %9.1f | %9.1f %9.1f %9.1f %9.1f %8.1f | %8.2f %8.2f %8.2f" % (
            r["family"], r["n"], m["sinew_O3"], m["sinew_native"], m["pin_batched"],
            m["pin_py_local"], m["pin_py_world"], m["pin_py_corr"], m["overhead"],
            m["ratio_O3"], m["ratio_native"], m["ratio_py_corr"]))
    out.append("")
    hdr = ("%-8s %3s | %7s %7s %5s %5s %6s %8s | %10s | %9s %9s %9s | %8s" %
           ("family", "N", "add", "mul", "div", "sqrt", "transc", "total", "C bytes",
            "gcc -O2 s", "-O3 s", "native s", "emit s"))
    out.append("sinew rhs operations (from <model>.json), generated C size, compile and emit wall times:")
    out.append(hdr)
    out.append("-" * len(hdr))
    for r in rows:
        if "ops" not in r:
            continue
        o = r["ops"]
        out.append("%-8s %3d | %7d %7d %5d %5d %6d %8d | %10d | %9.2f %9.2f %9.2f | %8.2f" % (
            r["family"], r["n"], o["add"], o["mul"], o["div"], o["sqrt"], o["transcendental"],
            o["total"], r["c_bytes"], r["gcc_O2_s"], r["gcc_s"].get("O3", float("nan")),
            r["gcc_s"].get("native", float("nan")), r["emit_s"]))
    out.append("")
    out.append("per-round ratios pin batched / sinew O3 (and / sinew native):")
    for r in rows:
        if "series" in r:
            s = r["series"]
            out.append("  %-8s %3d  O3: %s   native: %s" % (
                r["family"], r["n"], " ".join("%.2f" % v for v in s["ratio_O3"]),
                " ".join("%.2f" % v for v in s["ratio_native"])))
    out.append("per-round Python call overhead of pinocchio.aba (ns) = py WORLD(1) - batched(1):")
    for r in rows:
        if "series" in r:
            s = r["series"]
            out.append("  %-8s %3d  %s   (py WORLD(1) %.1f, batched(1) %.1f)" % (
                r["family"], r["n"], " ".join("%.0f" % v for v in s["overhead"]),
                statistics.median(s["pin_py_world_1"]), statistics.median(s["pin_batched_1"])))
    out.append("")
    ok_all = True
    out.append("checks (max_i |a_i - b_i| / max(1, max_i |b_i|) per state, worst state; tolerance %.0e):" % TOL)
    for r in rows:
        ok_all &= r["ok"]
        if "eval_err" not in r:
            out.append("  %-8s %3d  FAIL: %s" % (r["family"], r["n"], r.get("error", "?")))
            continue
        ce = r.get("c_err", {})
        out.append("  %-8s %3d  sinew eval vs pin.aba (%d states) %.1e; C rhs vs pin.aba (ring) O3 %s "
                   "native %s; pin batched WORLD vs LOCAL %s  %s" % (
                       r["family"], r["n"], args.checks, r["eval_err"],
                       "%.1e" % ce["O3"] if "O3" in ce else "-",
                       "%.1e" % ce["native"] if "native" in ce else "-",
                       "%.1e" % r["pin_batched_vs_local"] if "pin_batched_vs_local" in r else "-",
                       "ok" if r["ok"] else "FAIL"))
        for note in r["notes"]:
            out.append("      " + note)
    out.append("")
    out.append("command: python3 tests/peers/tree_bench.py " + " ".join(sys.argv[1:]))
    out.append("build of the last chain (from the repository root):")
    last = next((r for r in reversed(rows) if "cmds" in r), None)
    if last:
        out.extend("  " + c for c in last["cmds"])
    return "\n".join(out) + "\n", ok_all


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sinew", metavar="PATH", default=DEFAULT_SINEW,
                    help="sinew binary (default target/release/sinew)")
    ap.add_argument("--sizes", default="8,12,20", help="comma-separated N (default 8,12,20)")
    ap.add_argument("--families", default="planar,spatial", help="planar,spatial (default both)")
    ap.add_argument("--rounds", type=int, default=7, help="interleaved rounds (median is reported)")
    ap.add_argument("--seconds", type=float, default=0.2,
                    help="target seconds per variant per round")
    ap.add_argument("--ring", type=int, default=1024, help="states in the timing ring")
    ap.add_argument("--checks", type=int, default=16, help="random states for the sinew eval check")
    ap.add_argument("--timeout", type=float, default=3600.0,
                    help="seconds allowed for one `sinew emit` / `sinew eval`")
    ap.add_argument("--no-write", action="store_true",
                    help="print the table only, do not write tests/peers/tree_bench_results.txt")
    args = ap.parse_args()

    sinew = os.path.abspath(args.sinew)
    if not os.path.isfile(sinew):
        sys.exit("sinew binary not found: %s" % sinew)
    try:
        import pinocchio  # noqa: F401
    except ImportError:
        sys.exit("pinocchio not found: pip install pin==4.1.0")
    sizes = [int(s) for s in args.sizes.split(",") if s.strip()]
    families = [f.strip() for f in args.families.split(",") if f.strip()]
    for f in families:
        if f not in SOURCES:
            sys.exit("unknown family %r (planar, spatial)" % f)
    sinew_version = run([sinew, "--version"]).stdout.strip() or "?"
    os.makedirs(BUILD, exist_ok=True)

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    rows = []
    for family in families:
        one = pin_model(family, 1)
        rng = np.random.default_rng(7)
        q1, v1 = random_states(rng, 1, args.ring)
        one_joint = PinBench(one, q1, v1)
        for n in sizes:
            log("%s N = %d" % (family, n))
            rows.append(bench_chain(family, n, args, sinew, one_joint, log))

    text, ok = report(rows, args, args.sinew, sinew_version)
    print()
    print(text, end="")
    if not args.no_write:
        with open(RESULTS, "w") as fh:
            fh.write(text)
        print("(written to %s)" % rel(RESULTS))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
