#!/usr/bin/env python3
"""Batched against one-state evaluation on every model of the zoo.

For each model in examples/models: `sinew emit --lang c`, then one C
harness times, over the same ring of 1024 states near the initial state
(parameters and inputs at their defaults, prepare hoisted):

  * one state at a time: `<model>_rhs` over the ring, the results summed;
  * batched: `<model>_rhs_batch(1024, ...)` on the ring in
    structure-of-arrays layout (component i of state k at X[i*n + k]).

Both are checked equal bit for bit first (the batch promises the
one-state bits per lane).  Flag sets: gcc -O3, gcc -O3 -march=native, and
the latter with -fno-math-errno (gcc vectorizes sqrt only without errno);
rounds interleaved, median of the rounds, ns per state.  The issue's
target is a per-state throughput of at least 3x the one-state call.

    python3 tests/peers/batch_bench.py [--rounds 9] [--models a,b]

Writes tests/peers/batch_bench_results.txt (with --models: target/ only).
Needs only gcc and a release build of sinew (built first).
"""

import argparse
import json
import os
import platform
import random
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
MODELS_DIR = os.path.join(ROOT, "examples", "models")
BUILD = os.path.join(ROOT, "target", "peers", "batch")
RESULTS = os.path.join(HERE, "batch_bench_results.txt")
RING = 1024
FLAGSETS = [
    ("-O3", ["-O3"]),
    ("-O3 -march=native", ["-O3", "-march=native"]),
    ("-O3 -march=native -fno-math-errno", ["-O3", "-march=native", "-fno-math-errno"]),
]

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "@m@.h"
#define NX @UP@_NX
#define NU_ (@UP@_NU > 0 ? @UP@_NU : 1)
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
static const double p[] = {@p@};
static const double x0[] = {@x0@};
static const double u0[] = {@u0@};
static double ring[@RING@][NX], X[NX * @RING@], U[NU_ * @RING@], XD[NX * @RING@], XS[NX * @RING@];
static volatile double sink;
int main(int argc, char **argv) {
    double c[@UP@_NC + 1], u[NU_];
    long passes = argc > 1 ? atol(argv[1]) : 200;
    int rounds = argc > 2 ? atoi(argv[2]) : 5;
    @m@_prepare(p, c);
    unsigned long long s = 12345;
    for (int k = 0; k < @RING@; k++) {
        for (int i = 0; i < NX; i++) {
            s = s * 6364136223846793005ULL + 1442695040888963407ULL;
            double r = (double)(s >> 11) / 9007199254740992.0 - 0.5;
            ring[k][i] = x0[i] + 0.2 * r * (1.0 + (x0[i] < 0 ? -x0[i] : x0[i]));
            X[i * @RING@ + k] = ring[k][i];
        }
        for (int i = 0; i < NU_; i++) U[i * @RING@ + k] = u0[i];
    }
    for (int i = 0; i < NU_; i++) u[i] = u0[i];
    /* Keep the states both functions accept: a ring of valid states. */
    int n = 0;
    for (int k = 0; k < @RING@; k++) {
        double xd[NX];
        if (@m@_rhs(0.0, ring[k], u, c, xd) == 0) {
            if (n != k) {
                memcpy(ring[n], ring[k], sizeof ring[k]);
            }
            n++;
        }
    }
    for (int k = 0; k < n; k++) for (int i = 0; i < NX; i++) X[i * n + k] = ring[k][i];
    for (int k = 0; k < n; k++) for (int i = 0; i < NU_; i++) U[i * n + k] = u0[i];
    size_t failed = 0;
    if (@m@_rhs_batch((size_t)n, 0.0, X, @UARG@, c, XD, &failed) != 0) { printf("BATCHFAIL %zu\n", failed); return 1; }
    for (int k = 0; k < n; k++) {
        double xd[NX];
        @m@_rhs(0.0, ring[k], u, c, xd);
        for (int i = 0; i < NX; i++) XS[i * n + k] = xd[i];
    }
    if (memcmp(XD, XS, sizeof(double) * NX * (size_t)n) != 0) { printf("BITS differ\n"); return 1; }
    printf("VALID %d\n", n);
    for (int r = 0; r < rounds; r++) {
        double acc = 0.0, t0 = now();
        for (long q = 0; q < passes; q++)
            for (int k = 0; k < n; k++) {
                double xd[NX];
                @m@_rhs(0.0, ring[k], u, c, xd);
                for (int i = 0; i < NX; i++) acc += xd[i];
            }
        double one = (now() - t0) / ((double)passes * n) * 1e9;
        t0 = now();
        for (long q = 0; q < passes; q++) {
            @m@_rhs_batch((size_t)n, 0.0, X, @UARG@, c, XD, NULL);
            for (int i = 0; i < NX; i++) acc += XD[i * n + (int)(q % n)];
        }
        double batch = (now() - t0) / ((double)passes * n) * 1e9;
        sink = acc;
        printf("ROUND %.4f %.4f\n", one, batch);
    }
    return 0;
}
"""


def run(cmd, **kw):
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw)


def lit(values):
    return ", ".join(repr(float(v)) for v in values) or "0.0"


def prepare(model, sinew):
    d = os.path.join(BUILD, model)
    os.makedirs(d, exist_ok=True)
    run([sinew, "emit", os.path.join(MODELS_DIR, model + ".rs"), "--lang", "all", "--out", d])
    with open(os.path.join(d, model + ".json")) as fh:
        man = json.load(fh)
    q = [c["initial_value"] for c in man["coordinates"]]
    qd = [c["initial_speed"] for c in man["coordinates"]]
    z = [s["initial"] for s in man.get("states", [])]
    u = [i["default"] for i in man.get("inputs", [])]
    src = (HARNESS.replace("@m@", model).replace("@UP@", model.upper())
           .replace("@RING@", str(RING))
           .replace("@p@", lit(p["default"] for p in man["parameters"]))
           .replace("@x0@", lit(q + qd + z)).replace("@u0@", lit(u))
           .replace("@UARG@", "U" if u else "NULL"))
    with open(os.path.join(d, "harness.c"), "w") as fh:
        fh.write(src)
    ops = next(f["ops"]["total"] for f in man["functions"] if f["name"] == "rhs")
    return d, ops


def build(model, d, tag, flags):
    exe = os.path.join(d, "bench_" + tag)
    run(["gcc", "-std=c99", *flags, "-I", d, os.path.join(d, "harness.c"),
         os.path.join(d, model + ".c"), "-o", exe, "-lm"])
    return exe


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--passes", type=int, default=0, help="passes per round (0: calibrated)")
    ap.add_argument("--models", default="")
    args = ap.parse_args()
    run(["cargo", "build", "--release", "-q", "--bin", "sinew"], cwd=ROOT)
    sinew = os.path.join(ROOT, "target", "release", "sinew")
    models = args.models.split(",") if args.models else sorted(
        f[:-3] for f in os.listdir(MODELS_DIR) if f.endswith(".rs"))
    rows = {}
    for m in models:
        d, ops = prepare(m, sinew)
        exes = {}
        for label, flags in FLAGSETS:
            tag = label.replace(" ", "").replace("-", "_").replace("=", "")
            exes[label] = build(m, d, tag, flags)
        # Calibrate: about 0.1 s per variant per round.
        out = run([exes["-O3"], "20", "1"]).stdout
        one = float(out.split("ROUND")[1].split()[0])
        passes = args.passes or max(5, int(0.1e9 / (one * RING)))
        per = {label: [] for label, _ in FLAGSETS}
        valid = None
        for _ in range(args.rounds):
            for label, _ in FLAGSETS:
                out = run([exes[label], str(passes), "1"]).stdout
                valid = int(out.split("VALID")[1].split()[0])
                o, b = (float(v) for v in out.split("ROUND")[1].split()[:2])
                per[label].append((o, b))
        rows[m] = (ops, valid, per)
        print("%s done" % m, flush=True)
    lines = []
    lines.append("Batched (<model>_rhs_batch, SoA, 1024 states) against one state at a time (<model>_rhs over the same ring)")
    lines.append("date: %s UTC; machine: %s, %s; gcc: %s" % (
        time.strftime("%Y-%m-%d %H:%M", time.gmtime()), platform.node() and "vm", platform.processor() or platform.machine(),
        run(["gcc", "-dumpfullversion"]).stdout.strip()))
    lines.append("command: python3 tests/peers/batch_bench.py" + (" --models " + args.models if args.models else ""))
    lines.append("ns per state, median over %d interleaved rounds; ratio = one-state / batch per round, median; "
                 "bits checked equal first" % args.rounds)
    lines.append("")
    hdr = "%-22s %6s %5s" % ("model", "ops", "valid")
    for label, _ in FLAGSETS:
        hdr += " | %-23s" % label
    lines.append(hdr)
    lines.append("%-22s %6s %5s" % ("", "", "") + "".join(" | %7s %7s %7s" % ("one", "batch", "ratio") for _ in FLAGSETS))
    logs = {label: [] for label, _ in FLAGSETS}
    for m in models:
        ops, valid, per = rows[m]
        line = "%-22s %6d %5d" % (m, ops, valid)
        for label, _ in FLAGSETS:
            o = statistics.median(x[0] for x in per[label])
            b = statistics.median(x[1] for x in per[label])
            r = statistics.median(x[0] / x[1] for x in per[label])
            logs[label].append(r)
            line += " | %7.2f %7.2f %6.2fx" % (o, b, r)
        lines.append(line)
    gm = "%-22s %6s %5s" % ("geometric mean", "", "")
    for label, _ in FLAGSETS:
        xs = logs[label]
        g = 1.0
        for x in xs:
            g *= x
        g **= 1.0 / len(xs)
        gm += " | %22.2fx" % g
    lines.append(gm)
    miss = {label: [m for m, r in zip(models, logs[label]) if r < 3.0] for label, _ in FLAGSETS}
    for label, _ in FLAGSETS:
        lines.append("target >= 3x per state, %s: %s" % (
            label, "met on every model" if not miss[label] else "missed by " + ", ".join(miss[label])))
    text = "\n".join(lines) + "\n"
    print(text)
    dest = RESULTS if not args.models else os.path.join(BUILD, "batch_bench_results_subset.txt")
    with open(dest, "w") as fh:
        fh.write(text)


if __name__ == "__main__":
    sys.exit(main())
