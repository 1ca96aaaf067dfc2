"""Check the tree fixtures in tests/reference/trees/ against a sinew binary.

    python3 tests/reference/check_trees_with_cli.py PATH/TO/sinew [--points N] [model ...]

For every model (default: every trees/*.json that has a .rs beside it) the
first N points (default 20; 0 = all 200) are fed to `sinew eval MODEL.rs` as
JSON lines {"q":[...], "qd":[...], "params":{...}}; M, f, qdd, T, V and every
output must agree with the fixture to |delta| <= 1e-11 * max(1, |ref|).
Prints the worst relative error per model; exits 1 on any disagreement.
"""

import argparse
import glob
import json
import os
import subprocess
import sys

TOL = 1e-11
HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "trees")


def flat(prefix, value):
    if isinstance(value, list):
        for i, v in enumerate(value):
            yield from flat(f"{prefix}[{i}]", v)
    elif isinstance(value, dict):
        for k, v in value.items():
            yield from flat(f"{prefix}.{k}", v)
    else:
        yield prefix, value


def check(binary, name, npoints):
    data = json.load(open(os.path.join(HERE, name + ".json")))
    points = data["points"] if npoints == 0 else data["points"][:npoints]
    lines = "".join(
        json.dumps({"q": p["q"], "qd": p["qd"], "params": p["params"]}) + "\n"
        for p in points)
    run = subprocess.run([binary, "eval", os.path.join(HERE, name + ".rs")],
                         input=lines, capture_output=True, text=True)
    if run.returncode != 0:
        print(f"{name}: sinew eval failed ({run.returncode}): {run.stderr.strip()}")
        return False, float("inf")
    got = [json.loads(line) for line in run.stdout.splitlines() if line.strip()]
    if len(got) != len(points):
        print(f"{name}: {len(got)} results for {len(points)} points")
        return False, float("inf")
    worst, worst_at, bad = 0.0, "", 0
    for k, (ref, res) in enumerate(zip(points, got)):
        for key in ("M", "f", "qdd", "T", "V", "outputs"):
            r = dict(flat(key, ref[key]))
            s = dict(flat(key, res.get(key)))
            if set(r) != set(s):
                print(f"{name} point {k}: {key} entries differ: {sorted(r)} vs {sorted(s)}")
                bad += 1
                continue
            for path, rv in r.items():
                rel = abs(s[path] - rv) / max(1.0, abs(rv))
                if rel > worst:
                    worst, worst_at = rel, f"point {k} {path}: sinew {s[path]!r}, ref {rv!r}"
                if rel > TOL:
                    bad += 1
                    if bad <= 10:
                        print(f"{name} point {k} {path}: sinew {s[path]!r}, "
                              f"ref {rv!r} (rel {rel:.2e})")
    status = "ok" if bad == 0 else f"FAILED ({bad} entries)"
    print(f"{name}: {len(points)} points, worst relative error {worst:.2e} "
          f"[{worst_at}] {status}")
    return bad == 0, worst


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary")
    ap.add_argument("models", nargs="*")
    ap.add_argument("--points", type=int, default=20)
    args = ap.parse_intermixed_args()
    names = args.models or sorted(
        os.path.basename(p)[:-5] for p in glob.glob(os.path.join(HERE, "*.json"))
        if os.path.exists(p[:-5] + ".rs"))
    ok = True
    for name in names:
        ok &= check(args.binary, name, args.points)[0]
    print("all models agree" if ok else "DISAGREEMENT")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
