"""Reference wrapping data for sinew, computed with OpenSim (Python API).

Produces tests/reference/wrapping/opensim.json.

Every case is the same one-degree-of-freedom model: a body "arm" pinned to
ground about ground z through the origin (coordinate "q"; identity parent and
child frames, so a point p fixed in the arm is at Rz(q) p in ground).  A
PathSpring's GeometryPath runs from "origin" (on ground, at A) to "insertion"
(on the arm, at p_body) and carries one wrap object (quadrant "all", method
"hybrid"), a WrapSphere or a WrapCylinder, on ground or on the arm.

At each q (qdot = 1.3 rad/s) the script records OpenSim's

    length             GeometryPath.getLength
    moment_arm         GeometryPath.computeMomentArm(state, q)
    lengthening_speed  GeometryPath.getLengtheningSpeed (after realizeVelocity)
    wraps              getCurrentPath has more than the two fixed points

beside an independent numpy closed form ("closed_form_length",
"closed_form_wraps"): the tangent-line / great-circle length around a
sphere, and the same in the cylinder's cross-section with the axial rise
added in quadrature (exact only when both ends share the same z, case 5).

The summary holds per case the max |OpenSim - closed form| (overall, and
without the samples where they differ by more than 1e-6, whose q's are
listed), and the check that OpenSim's moment arm is -dL/dq (central
difference of OpenSim's own length).  "timing" holds the median ns per
Python call of (set q, realizePosition, getLength, computeMomentArm) for
cases 1 and 5.

Rerun (from the repository root):

    python3 tests/reference/opensim_wrapping.py

Requires opensim==4.6 (PyPI wheel) and numpy.  Deterministic: fixed q lists,
a fresh model per case, samples evaluated in ascending q.  (Timings of course
vary from machine to machine.)
"""

import json
import math
import os
import sys
import time

sys.dont_write_bytecode = True

import numpy as np  # noqa: E402
import opensim as osim  # noqa: E402

QDOT = 1.3
# Tolerance above which OpenSim and the closed form are said to disagree.
AGREE_TOL = 1e-6
# Step of the central difference used to check the moment-arm sign.
FD_STEP = 1e-6
# Extra q's for sphere_collinear, bracketing the collinear tie at q = 0.
COLLINEAR_EXTRA = [s * e for e in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-8)
                   for s in (1.0, -1.0)] + [0.0]
TIMING_CALLS = 3000
TIMING_WARMUP = 200

CASES = [
    dict(name="sphere_partial", kind="sphere", radius=0.04,
         center=[0.0, 0.0, 0.0], center_on="ground",
         origin=[-0.15, 0.02, 0.01], insertion_body=[0.15, 0.0, -0.01]),
    dict(name="sphere_collinear", kind="sphere", radius=0.04,
         center=[0.0, 0.0, 0.0], center_on="ground",
         origin=[-0.15, 0.0, 0.02], insertion_body=[0.15, 0.0, -0.02]),
    dict(name="sphere_inside", kind="sphere", radius=0.04,
         center=[0.1, 0.0, 0.0], center_on="ground",
         origin=[0.1, -0.2, 0.01], insertion_body=[0.1, 0.0, 0.0]),
    dict(name="sphere_on_body", kind="sphere", radius=0.03,
         center=[0.05, 0.0, 0.0], center_on="arm",
         origin=[-0.1, 0.05, 0.0], insertion_body=[0.15, -0.02, 0.01]),
    dict(name="cylinder_planar", kind="cylinder", radius=0.03,
         center=[0.0, 0.0, 0.0], center_on="ground",
         origin=[-0.15, 0.02, 0.0], insertion_body=[0.15, 0.0, 0.0]),
    dict(name="cylinder_rise", kind="cylinder", radius=0.03,
         center=[0.0, 0.0, 0.0], center_on="ground",
         origin=[-0.15, 0.02, 0.05], insertion_body=[0.15, 0.0, -0.04]),
]
# Cylinder length: long enough that the path never reaches an end cap.
CYLINDER_LENGTH = 10.0
AXIS = [0.0, 0.0, 1.0]


def q_values(case):
    """401 q's uniform on [-pi, pi], built as pi*k/200 so that q = 0 and the
    +-pi ends are exact and the grid is symmetric (np.linspace gives 4e-16
    instead of 0 in the middle)."""
    qs = [math.pi * k / 200.0 for k in range(-200, 201)]
    if case["name"] == "sphere_collinear":
        qs = sorted(set(qs) | set(COLLINEAR_EXTRA))
    return qs


def vec3(v):
    return osim.Vec3(float(v[0]), float(v[1]), float(v[2]))


def build_model(case):
    """The pinned arm, a PathSpring (only its GeometryPath matters) and one
    wrap object.  Returns (model, state, coordinate, path)."""
    model = osim.Model()
    model.setName("wrap_" + case["name"])
    model.setGravity(osim.Vec3(0.0, 0.0, 0.0))  # irrelevant: no dynamics

    arm = osim.Body("arm", 1.0, osim.Vec3(0.0), osim.Inertia(0.01, 0.01, 0.01))
    model.addBody(arm)
    # Parent frame = ground origin, child frame = arm origin, both identity.
    pin = osim.PinJoint("pin", model.getGround(), osim.Vec3(0.0), osim.Vec3(0.0),
                        arm, osim.Vec3(0.0), osim.Vec3(0.0))
    pin.updCoordinate().setName("q")
    model.addJoint(pin)

    spring = osim.PathSpring("path", 0.1, 1.0, 0.0)
    path = spring.updGeometryPath()
    path.appendNewPathPoint("origin", model.getGround(), vec3(case["origin"]))
    path.appendNewPathPoint("insertion", arm, vec3(case["insertion_body"]))

    if case["kind"] == "sphere":
        wrap = osim.WrapSphere()
    else:
        wrap = osim.WrapCylinder()
        wrap.set_length(CYLINDER_LENGTH)
    wrap.setName("wrap")
    wrap.set_radius(case["radius"])
    wrap.set_translation(vec3(case["center"]))
    # Identity orientation: the cylinder axis (local z) is the host's z.
    wrap.set_xyz_body_rotation(osim.Vec3(0.0, 0.0, 0.0))
    wrap.set_quadrant("all")
    host = arm if case["center_on"] == "arm" else model.getGround()
    host.addWrapObject(wrap)
    path.addPathWrap(wrap)
    path.getWrapSet().get(0).setMethod(osim.PathWrap.hybrid)

    model.addForce(spring)
    state = model.initSystem()
    coord = model.getCoordinateSet().get("q")
    return model, state, coord, path


def rz(q, p):
    c, s = math.cos(q), math.sin(q)
    return np.array([c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]])


def closed_form(case, q):
    """Independent length: straight unless the segment passes the obstacle,
    then tangent + arc + tangent (in the cross-section for the cylinder, with
    the axial rise added in quadrature).  Returns (length, wraps)."""
    A = np.array(case["origin"], dtype=float)
    B = rz(q, case["insertion_body"])
    C = np.array(case["center"], dtype=float)
    if case["center_on"] == "arm":
        C = rz(q, C)
    R = case["radius"]
    straight = float(np.linalg.norm(B - A))
    a, b = A - C, B - C
    dz = 0.0
    if case["kind"] == "cylinder":
        # Axis is ground z (identity orientation, ground-fixed): project out z.
        dz = b[2] - a[2]
        a = np.array([a[0], a[1], 0.0])
        b = np.array([b[0], b[1], 0.0])
    na, nb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
    if na <= R or nb <= R:
        return straight, False
    gamma = math.atan2(float(np.linalg.norm(np.cross(a, b))), float(np.dot(a, b)))
    alpha = math.acos(R / na)
    beta = math.acos(R / nb)
    if gamma <= alpha + beta:
        return straight, False
    lp = math.sqrt(na * na - R * R) + math.sqrt(nb * nb - R * R) + R * (gamma - alpha - beta)
    if case["kind"] == "cylinder":
        return math.sqrt(lp * lp + dz * dz), True
    return lp, True


def opensim_sample(model, state, coord, path, q):
    coord.setValue(state, q)
    coord.setSpeedValue(state, QDOT)
    model.realizeVelocity(state)
    length = path.getLength(state)
    moment_arm = path.computeMomentArm(state, coord)
    speed = path.getLengtheningSpeed(state)
    # Origin + insertion = 2 points; a wrap adds its two tangent points.
    wraps = path.getCurrentPath(state).getSize() > 2
    return length, moment_arm, speed, wraps


def opensim_length(model, state, coord, path, q):
    coord.setValue(state, q)
    model.realizePosition(state)
    return path.getLength(state)


def run_case(case):
    model, state, coord, path = build_model(case)
    samples = []
    for q in q_values(case):
        length, moment_arm, speed, wraps = opensim_sample(model, state, coord, path, q)
        cf, cf_wraps = closed_form(case, q)
        samples.append(dict(q=q, length=length, moment_arm=moment_arm,
                            lengthening_speed=speed, closed_form_length=cf,
                            wraps=wraps, closed_form_wraps=cf_wraps))

    # Moment-arm convention: compare with -dL/dq of OpenSim's own length,
    # and lengthening speed with dL/dq * qdot.  Done after all samples so the
    # extra evaluations do not sit between them.
    ma_err, spd_err = [], []
    for smp in samples:
        q = smp["q"]
        lp = opensim_length(model, state, coord, path, q + FD_STEP)
        lm = opensim_length(model, state, coord, path, q - FD_STEP)
        dldq = (lp - lm) / (2.0 * FD_STEP)
        ma_err.append(abs(smp["moment_arm"] + dldq))
        spd_err.append(abs(smp["lengthening_speed"] - QDOT * dldq))
    return model, state, coord, path, samples, ma_err, spd_err


def summarize(case, samples, ma_err, spd_err):
    diffs = [abs(s["length"] - s["closed_form_length"]) for s in samples]
    bad = [s["q"] for s, d in zip(samples, diffs) if d > AGREE_TOL]
    good = [d for d in diffs if d <= AGREE_TOL]
    wrap_mismatch = [s["q"] for s in samples if s["wraps"] != s["closed_form_wraps"]]
    ma_sorted = sorted(ma_err)
    return dict(
        samples=len(samples),
        max_abs_length_diff=max(diffs),
        q_of_max_abs_length_diff=samples[diffs.index(max(diffs))]["q"],
        max_abs_length_diff_agreeing=max(good) if good else None,
        disagree_tol=AGREE_TOL,
        disagree_count=len(bad),
        disagree_q=bad,
        wraps_mismatch_count=len(wrap_mismatch),
        wraps_mismatch_q=wrap_mismatch,
        opensim_wrapping_samples=sum(1 for s in samples if s["wraps"]),
        # Sign check: moment_arm == -dL/dq (central difference, step FD_STEP).
        moment_arm_plus_dLdq_max=ma_sorted[-1],
        moment_arm_plus_dLdq_median=ma_sorted[len(ma_sorted) // 2],
        moment_arm_plus_dLdq_count_over_1e_6=sum(1 for e in ma_err if e > 1e-6),
        lengthening_speed_minus_qdot_dLdq_max=max(spd_err),
        fd_step=FD_STEP,
    )


def time_calls(model, state, coord, path, q0):
    """Median ns per Python call of (set q, realizePosition, getLength,
    computeMomentArm), and of the same without computeMomentArm.  q moves by
    1e-9 rad each call so the position stage, and with it the cached path,
    is invalidated and really recomputed (the lengths are checked to differ).
    setValue(..., False) skips the assembly step: with no constraints there
    is nothing to enforce, and we want the path cost, not the assembler's."""
    def one(i, with_ma):
        q = q0 + 1e-9 * (i % 1000)
        t0 = time.perf_counter_ns()
        coord.setValue(state, q, False)
        model.realizePosition(state)
        length = path.getLength(state)
        if with_ma:
            path.computeMomentArm(state, coord)
        t1 = time.perf_counter_ns()
        return t1 - t0, length

    out = {}
    for key, with_ma in (("length_and_moment_arm", True), ("length_only", False)):
        for i in range(TIMING_WARMUP):
            one(i, with_ma)
        times, lengths = [], []
        for i in range(TIMING_CALLS):
            dt, length = one(i + 1, with_ma)
            times.append(dt)
            lengths.append(length)
        times.sort()
        out[key] = dict(
            median_ns=float(times[len(times) // 2]),
            p10_ns=float(times[len(times) // 10]),
            p90_ns=float(times[9 * len(times) // 10]),
            calls=TIMING_CALLS,
            distinct_lengths=len(set(lengths)),
        )
    out["q0"] = q0
    out["wraps_at_q0"] = bool(path.getCurrentPath(state).getSize() > 2)
    return out


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    out_dir = os.path.join(here, "wrapping")
    os.makedirs(out_dir, exist_ok=True)

    cases_out, summary, timing = [], {}, {}
    for case in CASES:
        model, state, coord, path, samples, ma_err, spd_err = run_case(case)
        summary[case["name"]] = summarize(case, samples, ma_err, spd_err)
        if case["name"] in ("sphere_partial", "cylinder_planar"):
            # q0 = 0.1 rad: both paths wrap there, so the timing includes it.
            timing[case["name"]] = time_calls(model, state, coord, path, 0.1)
        entry = dict(name=case["name"], kind=case["kind"], radius=case["radius"],
                     center=case["center"], center_on=case["center_on"], axis=AXIS,
                     origin=case["origin"], insertion_body=case["insertion_body"],
                     samples=samples)
        if case["kind"] == "cylinder":
            entry["cylinder_length"] = CYLINDER_LENGTH
        cases_out.append(entry)

    timing["note"] = ("median wall time per Python call, ns; includes the "
                      "SWIG/Python call overhead; machine-dependent")
    doc = {
        "generator": "tests/reference/opensim_wrapping.py",
        "opensim_version": osim.GetVersion(),
        "qdot": QDOT,
        "conventions": {
            "moment_arm": "OpenSim computeMomentArm; equals -dL/dq (see summary)",
            "wraps": "OpenSim getCurrentPath has more than 2 points",
            "closed_form_wraps": "closed form took the wrapping branch",
            "wrap_method": "hybrid",
            "quadrant": "all",
        },
        "cases": cases_out,
        "summary": summary,
        "timing": timing,
    }
    path = os.path.join(out_dir, "opensim.json")
    with open(path, "w") as f:
        json.dump(doc, f, indent=1)  # json writes floats with repr
        f.write("\n")
    print("wrote", os.path.relpath(path))
    for name, s in summary.items():
        print(f"{name:17s} max|d|={s['max_abs_length_diff']:.3e} "
              f"agreeing max={s['max_abs_length_diff_agreeing']} "
              f"disagree={s['disagree_count']} wrapmismatch={s['wraps_mismatch_count']} "
              f"ma+dLdq max={s['moment_arm_plus_dLdq_max']:.2e} "
              f"med={s['moment_arm_plus_dLdq_median']:.2e}")
    for name in ("sphere_partial", "cylinder_planar"):
        t = timing[name]
        print(name, {k: t[k]["median_ns"] for k in ("length_and_moment_arm", "length_only")})


if __name__ == "__main__":
    main()
