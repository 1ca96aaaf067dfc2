"""Reference data for kinematic trees written with RELATIVE joint angles.

Builds each model of tests/reference/trees/*.rs independently in SymPy and
writes tests/reference/trees/<name>.json in the format of
tests/reference/double_pendulum.json:

    planar_chain_3, planar_chain_6
        N links hanging from a fixed pivot, link i turned from link i-1 about
        z by q_i; ground-to-tip spring with a damper along it; a damper in
        joint 2 written as the torque pair -b*q2'*N.z on A2, +b*q2'*N.z on A1.
    spatial_chain_3, spatial_chain_6
        3-D chain, joint i about the parent's x, y, z axis in turn, full
        central inertia tensors, mass centres l/2*x + d*z, next joint at
        l*x + e*y of each link, gravity -g*N.z, force F*N.y at the tip.
    branched_tree
        torso on a slider (x) with three relative angles, a 2-link left arm
        with a point-mass hand and a 3-link right arm branching at two
        shoulder points, spring between the hands, damper on the slider.
    cart_pendulum
        cart (particle) on a slider carrying a relative-angle double pendulum.

Method: sympy.physics.mechanics.KanesMethod with generalized speeds u = q'
(kd_eqs q' - u = 0), no simplify.  With u = q' Kane's equations are exactly
Lagrange's, so mass_matrix and forcing are LagrangesMethod's M and f
(M q'' = f, f the full forcing).  Frames get angular velocities u_i*axis
relative to their parent and points get velocities by v2pt_theory (the slider
point C: u_x*N.x).  Gravity and springs enter Kane as forces; T is the sum of
the bodies' kinetic energies and V = sum m*g*height + k/2*(L - L0)**2 is
written out separately.  As a self-check every model is also derived with
LagrangesMethod (velocities by differentiating positions, gravity and springs
through V, dampers/torques/forces as forcelist) and M, f, T, V and the outputs
of both are compared at the first 10 points before writing (this is the slow
part: about 2-3 minutes each for the 6-link chains and the tree).

Points: 200 per model, random.Random(SEED + i) for the i-th model in MODELS;
q, q' uniform in the ranges given per model; every parameter is its default
(read from the .rs file, whose declaration order is also the "parameters"
order) times uniform(0.8, 1.2).  Draws are rejected when a rigid body's
central inertia tensor is not positive definite or breaks the triangle
inequality of its principal moments (planar links, inertia(A, 0, 0, I), are
exempt), or when a spring is shorter than 1e-3.  Expressions are evaluated
with mpmath at 40 digits (lambdify, cse) and rounded to Python floats; qdd is
solved from M and f at 40 digits.  "sympy_derive_seconds" is the wall time of
KanesMethod construction + kanes_equations + mass_matrix + forcing.

Rerun (from the repository root; about 10 minutes, one model by naming it):

    python3 tests/reference/sympy_trees.py [model ...]

Requires sympy==1.14.0 (mpmath ships with it).
"""

import json
import os
import random
import re
import sys
import time

import mpmath
import sympy as sp
from sympy.physics.mechanics import (
    KanesMethod,
    LagrangesMethod,
    Particle,
    Point,
    ReferenceFrame,
    RigidBody,
    dynamicsymbols,
    inertia,
)

SEED = 20270301
N_POINTS = 200
DPS = 40
GENERATOR = f"sympy {sp.__version__} KanesMethod (u = q')"
OUT_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "trees")

t = dynamicsymbols._t
half = sp.Rational(1, 2)


def mag(vec):
    return sp.sqrt(vec.dot(vec))


def rs_parameters(name):
    """(names, defaults) of `let NAME = parameter(VALUE);` in declaration order."""
    src = open(os.path.join(OUT_DIR, name + ".rs")).read()
    found = re.findall(r"let\s+(\w+)\s*=\s*parameter\(\s*([-+0-9.eE]+)\s*\)", src)
    return [n for n, _ in found], [float(v) for _, v in found]


class Kin:
    """Builds frames and points either for Kane (speeds u) or Lagrange (q')."""

    def __init__(self, mode, coords, speeds):
        self.mode = mode
        self.N = ReferenceFrame("N")
        self.O = Point("O")
        self.O.set_vel(self.N, 0)
        self.speed = dict(zip(coords, speeds))  # coordinate -> its speed symbol
        self.count = 0

    def frame(self, parent, axis, q):
        self.count += 1
        F = ReferenceFrame(f"F{self.count}")
        F.orient_axis(parent, axis, q)
        if self.mode == "kane":
            F.set_ang_vel(parent, self.speed[q] * axis)
        return F

    def point(self, base, vec, frame):
        """Point base + vec, vec fixed in `frame` (base moves with frame too)."""
        self.count += 1
        P = base.locatenew(f"P{self.count}", vec)
        if self.mode == "kane":
            P.v2pt_theory(base, self.N, frame)
        else:
            P.set_vel(self.N, P.pos_from(self.O).dt(self.N))
        return P

    def slider(self, x, axis):
        self.count += 1
        C = self.O.locatenew(f"P{self.count}", x * axis)
        if self.mode == "kane":
            C.set_vel(self.N, self.speed[x] * axis)
        else:
            C.set_vel(self.N, C.pos_from(self.O).dt(self.N))
        return C


class Model:
    """Collects bodies, loads, V, outputs for one build mode."""

    def __init__(self, kin, gravity_vec):
        self.kin = kin
        self.bodies = []
        self.loads = []        # always-applied loads (dampers, torques, forces)
        self.cons_loads = []   # conservative loads for Kane (gravity, springs)
        self.V = sp.S.Zero
        self.g = gravity_vec   # gravitational acceleration vector
        self.inertias = []     # (names of Ixx..Izx) for validity checks
        self.springs = []      # spring lengths, must stay > 1e-3
        self.outputs = {}

    def _mass(self, P, m):
        self.cons_loads.append((P, m * self.g))
        self.V += -m * self.g.dot(P.pos_from(self.kin.O))

    def rigid_body(self, G, F, m, I_tuple):
        Ixx, Iyy, Izz = I_tuple[:3]
        ixy, iyz, izx = (I_tuple[3:] + (0, 0, 0))[:3]
        I = inertia(F, Ixx, Iyy, Izz, ixy=ixy, iyz=iyz, izx=izx)
        self.bodies.append(RigidBody(f"B{len(self.bodies)}", G, F, m, (I, G)))
        self._mass(G, m)

    def particle(self, P, m):
        self.bodies.append(Particle(f"B{len(self.bodies)}", P, m))
        self._mass(P, m)

    def spring(self, A, B, k, L0):
        """Linear spring between points A and B (force along B - A)."""
        r = B.pos_from(A)
        L = mag(r)
        tension = k * (L - L0)
        self.cons_loads.append((B, -tension * r / L))
        self.cons_loads.append((A, tension * r / L))
        self.V += k * half * (L - L0) ** 2
        self.springs.append(L)
        return L

    def damper_along(self, A, B, c):
        """Viscous damper on the distance |B - A|: force -c*Ldot along it."""
        N = self.kin.N
        r = B.pos_from(A)
        L = mag(r)
        Ldot = r.dot(B.vel(N) - A.vel(N)) / L
        self.loads.append((B, -c * Ldot * r / L))
        self.loads.append((A, c * Ldot * r / L))

    def T(self):
        return sum(b.kinetic_energy(self.kin.N) for b in self.bodies)


# --------------------------------------------------------------------------
# The models
# --------------------------------------------------------------------------

def planar_chain(n):
    name = f"planar_chain_{n}"

    def build(mode, q, s, P):
        kin = Kin(mode, q, s)
        N, O = kin.N, kin.O
        mdl = Model(kin, -P["g"] * N.y)
        frames, prev, parent = [], O, N
        for i in range(n):
            j = i + 1
            A = kin.frame(parent, parent.z, q[i])
            G = kin.point(prev, P[f"l{j}"] / 2 * A.x, A)
            Pj = kin.point(prev, P[f"l{j}"] * A.x, A)
            mdl.rigid_body(G, A, P[f"m{j}"], (0, 0, P[f"I{j}"]))
            frames.append(A)
            prev, parent = Pj, A
        C = O.locatenew("C", P["cx"] * N.x + P["cy"] * N.y)
        C.set_vel(N, 0)
        L = mdl.spring(C, prev, P["k"], P["L0"])
        mdl.damper_along(C, prev, P["c"])
        mdl.loads.append((frames[1], -P["b"] * s[1] * N.z))
        mdl.loads.append((frames[0], P["b"] * s[1] * N.z))
        mdl.outputs = {"L": L, "tip_height": prev.pos_from(O).dot(N.y)}
        return mdl

    return dict(
        model=name, coord_names=[f"q{i+1}" for i in range(n)], build=build,
        q_ranges=[(-3.0, 3.0)] * n, qd_ranges=[(-3.0, 3.0)] * n,
        rigid_inertias=[], lagrange_check=True,
    )


def spatial_chain(n):
    name = f"spatial_chain_{n}"

    def build(mode, q, s, P):
        kin = Kin(mode, q, s)
        N, O = kin.N, kin.O
        mdl = Model(kin, -P["g"] * N.z)
        prev, parent = O, N
        for i in range(n):
            j = i + 1
            axis = (parent.x, parent.y, parent.z)[i % 3]
            A = kin.frame(parent, axis, q[i])
            G = kin.point(prev, P[f"l{j}"] / 2 * A.x + P[f"d{j}"] * A.z, A)
            Pj = kin.point(prev, P[f"l{j}"] * A.x + P[f"e{j}"] * A.y, A)
            mdl.rigid_body(G, A, P[f"m{j}"], tuple(
                P[f"{c}{j}"] for c in ("Ixx", "Iyy", "Izz", "Ixy", "Iyz", "Izx")))
            prev, parent = Pj, A
        mdl.loads.append((prev, P["F"] * N.y))
        mdl.outputs = {
            "tip_height": prev.pos_from(O).dot(N.z),
            "tip_y": prev.pos_from(O).dot(N.y),
        }
        return mdl

    return dict(
        model=name, coord_names=[f"q{i+1}" for i in range(n)], build=build,
        q_ranges=[(-3.0, 3.0)] * n, qd_ranges=[(-2.0, 2.0)] * n,
        rigid_inertias=[tuple(f"{c}{j}" for c in
                              ("Ixx", "Iyy", "Izz", "Ixy", "Iyz", "Izx"))
                        for j in range(1, n + 1)],
        lagrange_check=True,
    )


def branched_tree():
    names = ["x", "t1", "t2", "t3", "a1", "a2", "b1", "b2", "b3"]

    def build(mode, q, s, P):
        x, t1, t2, t3, a1, a2, b1, b2, b3 = q
        kin = Kin(mode, q, s)
        N, O = kin.N, kin.O
        mdl = Model(kin, -P["g"] * N.z)
        T1 = kin.frame(N, N.x, t1)
        T2 = kin.frame(T1, T1.y, t2)
        T = kin.frame(T2, T2.z, t3)
        LU = kin.frame(T, T.x, a1)
        LF = kin.frame(LU, LU.y, a2)
        RU = kin.frame(T, T.y, b1)
        RF = kin.frame(RU, RU.x, b2)
        RH = kin.frame(RF, RF.z, b3)

        C = kin.slider(x, N.x)
        mdl.particle(C, P["mc"])
        mdl.loads.append((C, -P["c"] * s[0] * N.x))  # damper on x

        GT = kin.point(C, P["hT"] * T.z, T)
        mdl.rigid_body(GT, T, P["mT"], tuple(
            P[nm] for nm in ("ITxx", "ITyy", "ITzz", "ITxy", "ITyz", "ITzx")))

        SL = kin.point(C, P["hL"] * T.z + P["wL"] * T.y, T)
        GLU = kin.point(SL, -P["lLU"] / 2 * LU.z, LU)
        EL = kin.point(SL, -P["lLU"] * LU.z, LU)
        GLF = kin.point(EL, -P["lLF"] / 2 * LF.z, LF)
        HL = kin.point(EL, -P["lLF"] * LF.z, LF)
        mdl.rigid_body(GLU, LU, P["mLU"], (P["ILUx"], P["ILUy"], P["ILUz"]))
        mdl.rigid_body(GLF, LF, P["mLF"], (P["ILFx"], P["ILFy"], P["ILFz"]))
        mdl.particle(HL, P["mLH"])

        SR = kin.point(C, P["hR"] * T.z - P["wR"] * T.y, T)
        GRU = kin.point(SR, -P["lRU"] / 2 * RU.z, RU)
        ER = kin.point(SR, -P["lRU"] * RU.z, RU)
        GRF = kin.point(ER, -P["lRF"] / 2 * RF.z, RF)
        WR = kin.point(ER, -P["lRF"] * RF.z, RF)
        GRH = kin.point(WR, P["lRH"] / 2 * RH.x, RH)
        HR = kin.point(WR, P["lRH"] * RH.x, RH)
        mdl.rigid_body(GRU, RU, P["mRU"], (P["IRUx"], P["IRUy"], P["IRUz"]))
        mdl.rigid_body(GRF, RF, P["mRF"], (P["IRFx"], P["IRFy"], P["IRFz"]))
        mdl.rigid_body(GRH, RH, P["mRH"], (P["IRHx"], P["IRHy"], P["IRHz"]))

        L = mdl.spring(HL, HR, P["k"], P["L0"])
        mdl.outputs = {"L": L, "torso_height": GT.pos_from(O).dot(N.z)}
        return mdl

    ri = [("ITxx", "ITyy", "ITzz", "ITxy", "ITyz", "ITzx")]
    for b in ("LU", "LF", "RU", "RF", "RH"):
        ri.append((f"I{b}x", f"I{b}y", f"I{b}z"))
    return dict(
        model="branched_tree", coord_names=names, build=build,
        q_ranges=[(-1.0, 1.0)] + [(-0.8, 0.8)] * 3 + [(-2.0, 2.0)] * 5,
        qd_ranges=[(-2.0, 2.0)] * 9,
        rigid_inertias=ri, lagrange_check=True,
    )


def cart_pendulum():
    def build(mode, q, s, P):
        x, q1, q2 = q
        kin = Kin(mode, q, s)
        N, O = kin.N, kin.O
        mdl = Model(kin, -P["g"] * N.y)
        A = kin.frame(N, N.z, q1)
        B = kin.frame(A, A.z, q2)
        C = kin.slider(x, N.x)
        mdl.particle(C, P["mc"])
        G1 = kin.point(C, P["l1"] / 2 * A.x, A)
        P1 = kin.point(C, P["l1"] * A.x, A)
        G2 = kin.point(P1, P["l2"] / 2 * B.x, B)
        P2 = kin.point(P1, P["l2"] * B.x, B)
        mdl.rigid_body(G1, A, P["m1"], (0, 0, P["I1"]))
        mdl.rigid_body(G2, B, P["m2"], (0, 0, P["I2"]))
        mdl.outputs = {
            "tip_height": P2.pos_from(O).dot(N.y),
            "tip_x": P2.pos_from(O).dot(N.x),
        }
        return mdl

    return dict(
        model="cart_pendulum", coord_names=["x", "q1", "q2"], build=build,
        q_ranges=[(-1.0, 1.0), (-3.0, 3.0), (-3.0, 3.0)],
        qd_ranges=[(-2.0, 2.0), (-3.0, 3.0), (-3.0, 3.0)],
        rigid_inertias=[], lagrange_check=True,
    )


MODELS = [
    planar_chain(3), planar_chain(6), spatial_chain(3), spatial_chain(6),
    branched_tree(), cart_pendulum(),
]


# --------------------------------------------------------------------------
# Derivation
# --------------------------------------------------------------------------

def derive_kane(spec):
    n = len(spec["coord_names"])
    q = dynamicsymbols(" ".join(spec["coord_names"]))
    q = list(q) if n > 1 else [q]
    u = list(dynamicsymbols(" ".join(f"u_{nm}" for nm in spec["coord_names"])))
    names, defaults = rs_parameters(spec["model"])
    syms = sp.symbols(names)
    P = dict(zip(names, syms))
    mdl = spec["build"]("kane", q, u, P)
    t0 = time.perf_counter()
    kane = KanesMethod(mdl.kin.N, q_ind=q, u_ind=u,
                       kd_eqs=[qi.diff(t) - ui for qi, ui in zip(q, u)])
    kane.kanes_equations(mdl.bodies, mdl.cons_loads + mdl.loads)
    M = kane.mass_matrix
    f = kane.forcing
    secs = time.perf_counter() - t0
    return dict(q=q, u=u, names=names, defaults=defaults, syms=syms,
                M=M, f=f, T=mdl.T(), V=mdl.V, outputs=mdl.outputs,
                springs=mdl.springs, seconds=secs)


def derive_lagrange(spec, q, syms, names):
    qd = [qi.diff(t) for qi in q]
    P = dict(zip(names, syms))
    mdl = spec["build"]("lagrange", q, qd, P)
    T = mdl.T()
    lm = LagrangesMethod(T - mdl.V, q, forcelist=mdl.loads or None,
                         frame=mdl.kin.N)
    lm.form_lagranges_equations()
    return dict(M=lm.mass_matrix, f=lm.forcing, T=T, V=mdl.V,
                outputs=mdl.outputs)


# --------------------------------------------------------------------------
# Numerical evaluation
# --------------------------------------------------------------------------

def make_evaluator(d, q, u, params, out_names):
    n = len(q)
    q_syms = sp.symbols(f"q_0:{n}")
    qd_syms = sp.symbols(f"qd_0:{n}")
    rep_d = {qi.diff(t): s for qi, s in zip(q, qd_syms)}
    rep_d.update({ui: s for ui, s in zip(u, qd_syms)})
    rep_q = {qi: s for qi, s in zip(q, q_syms)}

    def plain(expr):
        expr = sp.sympify(expr).xreplace(rep_d).xreplace(rep_q)
        left = expr.atoms(sp.Derivative) | {
            a for a in expr.atoms(sp.Function) if a.args == (t,)}
        assert not left, left
        return expr

    exprs = ([plain(e) for e in d["M"]] + [plain(e) for e in d["f"]]
             + [plain(d["T"]), plain(d["V"])]
             + [plain(d["outputs"][nm]) for nm in out_names]
             + [plain(L) for L in d.get("springs", [])])
    fn = sp.lambdify(list(q_syms) + list(qd_syms) + list(params), exprs,
                     modules="mpmath", cse=True)
    n_out = len(out_names)

    def evaluate(qv, qdv, pv):
        vals = fn(*[mpmath.mpf(x) for x in list(qv) + list(qdv) + list(pv)])
        M = mpmath.matrix(n, n)
        for i in range(n):
            for j in range(n):
                M[i, j] = vals[i * n + j]
        f = mpmath.matrix([vals[n * n + i] for i in range(n)])
        rest = vals[n * n + n:]
        return dict(M=M, f=f, T=rest[0], V=rest[1],
                    outputs=dict(zip(out_names, rest[2:2 + n_out])),
                    springs=rest[2 + n_out:])

    return evaluate


def to_float(x):
    if isinstance(x, mpmath.mpc):
        assert abs(x.imag) < mpmath.mpf(10) ** (-30) * (1 + abs(x.real)), x
        x = x.real
    v = float(x)
    assert v == v and abs(v) != float("inf"), x
    return v


def inertia_ok(p, keys):
    """Positive definite, principal moments satisfy the triangle inequality."""
    vals = [p[k] for k in keys] + [0.0] * (6 - len(keys))
    Ixx, Iyy, Izz, Ixy, Iyz, Izx = [mpmath.mpf(v) for v in vals]
    # sympy's inertia(): off-diagonal entries of the tensor are ixy etc.
    I = mpmath.matrix([[Ixx, Ixy, Izx], [Ixy, Iyy, Iyz], [Izx, Iyz, Izz]])
    ev = sorted(mpmath.eigsy(I)[0])
    return ev[0] > 0 and ev[0] + ev[1] >= ev[2]


def generate(spec, index):
    name = spec["model"]
    d = derive_kane(spec)
    print(f"{name}: KanesMethod derivation took {d['seconds']:.3f} s", flush=True)
    q, u, names, syms = d["q"], d["u"], d["names"], d["syms"]
    out_names = list(d["outputs"])
    t0 = time.perf_counter()
    evaluate = make_evaluator(d, q, u, syms, out_names)
    print(f"  lambdify took {time.perf_counter() - t0:.1f} s", flush=True)

    rng = random.Random(SEED + index)
    n = len(q)
    points, redraws = [], 0
    while len(points) < N_POINTS:
        qv = [rng.uniform(lo, hi) for lo, hi in spec["q_ranges"]]
        qdv = [rng.uniform(lo, hi) for lo, hi in spec["qd_ranges"]]
        pv = [dv * rng.uniform(0.8, 1.2) for dv in d["defaults"]]
        p = dict(zip(names, pv))
        if not all(inertia_ok(p, keys) for keys in spec["rigid_inertias"]):
            redraws += 1
            continue
        res = evaluate(qv, qdv, pv)
        if any(L <= mpmath.mpf("1e-3") for L in res["springs"]):
            redraws += 1
            continue
        qdd = mpmath.lu_solve(res["M"], res["f"])
        points.append(dict(
            q=qv, qd=qdv, params=p,
            M=[[to_float(res["M"][i, j]) for j in range(n)] for i in range(n)],
            f=[to_float(res["f"][i]) for i in range(n)],
            qdd=[to_float(qdd[i]) for i in range(n)],
            T=to_float(res["T"]), V=to_float(res["V"]),
            outputs={nm: to_float(res["outputs"][nm]) for nm in out_names},
        ))
    print(f"  {len(points)} points ({redraws} redraws), "
          f"evaluation took {time.perf_counter() - t0:.1f} s", flush=True)

    if spec["lagrange_check"]:
        t1 = time.perf_counter()
        lg = derive_lagrange(spec, q, syms, names)
        ev2 = make_evaluator(lg, q, [], syms, out_names)
        worst = 0.0
        for pt in points[:10]:
            r2 = ev2(pt["q"], pt["qd"], [pt["params"][nm] for nm in names])
            pairs = ([(pt["M"][i][j], r2["M"][i, j]) for i in range(n) for j in range(n)]
                     + [(pt["f"][i], r2["f"][i]) for i in range(n)]
                     + [(pt["T"], r2["T"]), (pt["V"], r2["V"])]
                     + [(pt["outputs"][nm], r2["outputs"][nm]) for nm in out_names])
            for a, b in pairs:
                worst = max(worst, abs(a - to_float(b)) / max(1.0, abs(a)))
        print(f"  LagrangesMethod cross-check ({time.perf_counter() - t1:.1f} s): "
              f"worst relative difference {worst:.2e}", flush=True)
        assert worst < 1e-13, worst

    data = {
        "model": name,
        "generator": GENERATOR,
        "coordinates": spec["coord_names"],
        "parameters": names,
        "outputs": out_names,
        "seed": SEED + index,
        "sympy_derive_seconds": d["seconds"],
        "points": points,
    }
    path = os.path.join(OUT_DIR, name + ".json")
    with open(path, "w") as fh:
        json.dump(data, fh, indent=1)
        fh.write("\n")
    print(f"  wrote {path}", flush=True)


def main():
    mpmath.mp.dps = DPS
    wanted = set(sys.argv[1:])
    for index, spec in enumerate(MODELS):
        if wanted and spec["model"] not in wanted:
            continue
        generate(spec, index)


if __name__ == "__main__":
    main()
