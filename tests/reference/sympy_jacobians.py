"""Exact Jacobians of the state derivative, generated independently with SymPy.

For every model below this writes tests/reference/jacobians/<model>.json with
the state derivative xdot(x, u) and its Jacobians with respect to the state x
and the inputs u, where

    x    = [q; qd; z]                     (coordinates, speeds, first-order states)
    xdot = [qd; qdd; zdot],   qdd = M^-1 f (SymPy convention M qdd = f, f the full
                                            forcing: everything but M qdd)

Models (the SymPy builders are imported, unchanged, from the scripts that write
the M/f fixtures; coordinates and parameters are in the order and under the
names of the sinew model files):

    sphere_muscle, double_pendulum, cylinder_muscle, rigid_body_3d
        sympy_reference.py (LagrangesMethod), sinew sources examples/models/*.rs
    planar_chain_3, planar_chain_6, spatial_chain_3, spatial_chain_6,
    branched_tree, cart_pendulum
        sympy_trees.py (KanesMethod with u = q'), sources tests/reference/trees/*.rs
    driven_pendulum_2
        built here (LagrangesMethod), source tests/reference/jacobians/driven_pendulum_2.rs:
        two links hanging from a fixed pivot (q1 from straight down about N.z,
        q2 relative), gravity -g*N.y, central inertias I1, I2 about z; inputs
        command, push; states tau (motor torque between the links, +tau on
        link 2 and -tau on link 1, tau' = (command - tau)/T_m) and s (shoulder
        tendon, s' = (k_s*sin(q2) - s)/T_s - beta*s*q1', torque -s*cos(q1)*N.z
        on link 1); joint dampers -c1*q1'*N.z on link 1 and the pair
        -/+c2*q2'*N.z on link 2/link 1; the horizontal force push*N.x at the tip.

Points.  The models of the two fixture scripts reuse their seeds and their
random streams exactly (same draws, same rejection of invalid draws: wrapping
geometry, spring lengths > 1e-3, physical inertia tensors), so the points are
the 200 points of tests/reference/<model>.json and
tests/reference/trees/<model>.json; this is asserted (q, qd, params equal; M, f,
qdd agree to 1e-13) whenever those fixtures exist.  driven_pendulum_2 draws
from random.Random(SEED_DRIVEN): q in (-3, 3), qd in (-3, 3), z in (-2, 2),
u = command in (-2, 2), push in (-3, 3), then every parameter is its default
times uniform(0.8, 1.2); its M is positive definite everywhere.

Method.  M, f and zdot are turned into plain-symbol expressions and put
through sympy.cse.  Their exact derivatives with respect to every entry of x
and u are formed symbolically by the chain rule over the cse program: for each
assignment c_i = e_i, dc_i/dv = sum_a (d e_i/d a) * (da/dv) over the symbols a
of e_i, with d e_i/d a from sympy's diff (the same derivative sympy.diff gives
for the unreduced expression, without its exponential tree blow-up).  The
Jacobian of qdd uses the exact identity

    d(M^-1 f)/dv = M^-1 (df/dv - (dM/dv) qdd).

Everything is evaluated with mpmath at 30 significant digits (lambdify) and
rounded to Python floats (written with repr, i.e. full precision).

Checks (assertions, worst values printed per model):
  * direct route: for the 2-dof models (sphere_muscle, double_pendulum,
    cylinder_muscle, driven_pendulum_2) the Jacobian is also computed as
    sympy's Matrix.jacobian of [qd; M.LUsolve(f); zdot] and must agree with
    the identity route to 1e-20 (relative, floor 1) at every point;
  * central differences of xdot at 30 digits, step 1e-6 (times max(1, |v|)),
    must agree to 1e-8 (relative, floor 1) at every point;
  * the fixture points and M, f, qdd (see above).
Optionally (--sinew PATH_TO_SINEW_BINARY) the first 5 points of every model are
also fed to `sinew eval <model.rs>` and M, f, qdd, zdot compared to 1e-12.

Output (one object per file; points written one per line, compact):
    {"model", "generator", "coordinates", "states", "inputs", "parameters",
     "seed", "points": [{"q", "qd", "z", "u", "params": {name: value},
       "xdot": [NX], "dxdot_dx": [NX rows of NX], "dxdot_du": [NX rows of NU]}]}
with NX = 2*nq + nz and NU = the number of inputs (rows of length 0 when there
are no inputs); dxdot_dx[i][j] = d xdot_i / d x_j.

Rerun (from the repository root; a few minutes on 2 cores, models in parallel):

    python3 tests/reference/sympy_jacobians.py [model ...] [--jobs N] [--sinew BIN]

Requires sympy==1.14.0 (mpmath ships with it).
"""

import json
import os
import random
import re
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import mpmath  # noqa: E402
import sympy as sp  # noqa: E402
from sympy.physics.mechanics import (  # noqa: E402
    LagrangesMethod,
    Point,
    ReferenceFrame,
    RigidBody,
    dynamicsymbols,
    inertia,
)

import sympy_reference as ref  # noqa: E402
import sympy_trees as trees  # noqa: E402

DPS = 30
SEED_DRIVEN = 20270601
N_POINTS_DRIVEN = 200
OUT_DIR = os.path.join(HERE, "jacobians")
ROOT = os.path.dirname(os.path.dirname(HERE))
GENERATOR = (f"sympy {sp.__version__} {{method}}; exact Jacobian by the chain "
             f"rule over sympy.cse and d(M^-1 f) = M^-1 (df - dM qdd); "
             f"mpmath {DPS} digits")
DIRECT_CHECK = {"sphere_muscle", "double_pendulum", "cylinder_muscle",
                "driven_pendulum_2"}
TOL_DIRECT = mpmath.mpf("1e-20")
TOL_FD = 1e-8
FD_STEP = mpmath.mpf("1e-6")
TOL_FIXTURE = 1e-13
TOL_SINEW = 1e-12

t = dynamicsymbols._t


# --------------------------------------------------------------------------
# The state + input model, built here
# --------------------------------------------------------------------------

DRIVEN_PARAMS = [("T_m", 0.05), ("T_s", 0.2), ("k_s", 4.0), ("beta", 0.5),
                 ("m1", 1.2), ("m2", 0.8), ("l1", 0.5), ("l2", 0.4),
                 ("I1", 0.03), ("I2", 0.015), ("g", 9.81), ("c1", 0.05),
                 ("c2", 0.03)]


def driven_pendulum_2():
    q1, q2 = dynamicsymbols("q1 q2")
    q1d, q2d = dynamicsymbols("q1 q2", 1)
    names = [n for n, _ in DRIVEN_PARAMS]
    syms = sp.symbols(names)
    T_m, T_s, k_s, beta, m1, m2, l1, l2, I1, I2, g, c1, c2 = syms
    tau, s = sp.symbols("tau s")
    command, push = sp.symbols("command push")

    N = ReferenceFrame("N")
    A = ReferenceFrame("A")
    B = ReferenceFrame("B")
    A.orient_axis(N, N.z, q1)
    B.orient_axis(A, A.z, q2)
    O = Point("O")
    O.set_vel(N, 0)
    G1 = O.locatenew("G1", -l1 / 2 * A.y)
    P1 = O.locatenew("P1", -l1 * A.y)
    G2 = P1.locatenew("G2", -l2 / 2 * B.y)
    P2 = P1.locatenew("P2", -l2 * B.y)
    for pt in (G1, P1, G2, P2):
        pt.set_vel(N, pt.pos_from(O).dt(N))
    body1 = RigidBody("body1", G1, A, m1, (inertia(A, 0, 0, I1), G1))
    body2 = RigidBody("body2", G2, B, m2, (inertia(B, 0, 0, I2), G2))
    V = g * (m1 * G1.pos_from(O).dot(N.y) + m2 * G2.pos_from(O).dot(N.y))
    T = body1.kinetic_energy(N) + body2.kinetic_energy(N)
    forcelist = [
        (B, (tau - c2 * q2d) * N.z),
        (A, (c2 * q2d - tau) * N.z),
        (A, (-c1 * q1d - s * sp.cos(q1)) * N.z),
        (P2, push * N.x),
    ]
    t0 = time.perf_counter()
    lm = LagrangesMethod(T - V, [q1, q2], forcelist=forcelist, frame=N)
    lm.form_lagranges_equations()
    M, f = lm.mass_matrix, lm.forcing
    secs = time.perf_counter() - t0
    zdot = [(command - tau) / T_m, (k_s * sp.sin(q2) - s) / T_s - beta * s * q1d]
    return dict(M=M, f=f, zdot=zdot, coords=[q1, q2], speeds=[],
                coord_names=["q1", "q2"], param_syms=list(syms),
                param_names=names, defaults=[v for _, v in DRIVEN_PARAMS],
                state_syms=[tau, s], state_names=["tau", "s"],
                input_syms=[command, push], input_names=["command", "push"],
                method="LagrangesMethod", seconds=secs)


def check_driven_source(d):
    """The .rs file declares the same parameters, states and inputs, in order."""
    src = open(os.path.join(OUT_DIR, "driven_pendulum_2.rs")).read()
    params = re.findall(r"let\s+(\w+)\s*=\s*parameter\(\s*([-+0-9.eE]+)\s*\)", src)
    assert [(n, float(v)) for n, v in params] == DRIVEN_PARAMS, params
    coords = re.findall(r"let\s+(\w+)\s*=\s*coordinate\(", src)
    assert coords == d["coord_names"], coords
    states = re.findall(r"let\s+(\w+)\s*=\s*state\(", src)
    assert states == d["state_names"], states
    inputs = re.findall(r"let\s+(\w+)\s*=\s*input\(\"(\w+)\"", src)
    assert [nm for _, nm in inputs] == d["input_names"], inputs


def draw_driven(rng, n_points):
    pts = []
    while len(pts) < n_points:
        q = [rng.uniform(-3.0, 3.0) for _ in range(2)]
        qd = [rng.uniform(-3.0, 3.0) for _ in range(2)]
        z = [rng.uniform(-2.0, 2.0) for _ in range(2)]
        u = [rng.uniform(-2.0, 2.0), rng.uniform(-3.0, 3.0)]
        p = [v * rng.uniform(0.8, 1.2) for _, v in DRIVEN_PARAMS]
        pts.append((q, qd, z, u, p))
    return pts, 0


# --------------------------------------------------------------------------
# Model registry: builders of the two fixture scripts and their point streams
# --------------------------------------------------------------------------

REF_BUILDERS = [ref.sphere_muscle, ref.double_pendulum, ref.cylinder_muscle,
                ref.rigid_body_3d]
REF_NAMES = ["sphere_muscle", "double_pendulum", "cylinder_muscle", "rigid_body_3d"]
TREE_NAMES = [spec["model"] for spec in trees.MODELS]
ALL_MODELS = REF_NAMES + TREE_NAMES + ["driven_pendulum_2"]


def plainer(coords, speeds):
    """Replace q(t), q'(t) (and Kane speeds u(t)) by plain symbols."""
    n = len(coords)
    q_syms = list(sp.symbols(f"q_0:{n}"))
    qd_syms = list(sp.symbols(f"qd_0:{n}"))
    rep_d = {qi.diff(t): s for qi, s in zip(coords, qd_syms)}
    rep_d.update({ui: s for ui, s in zip(speeds, qd_syms)})
    rep_q = {qi: s for qi, s in zip(coords, q_syms)}

    def plain(expr):
        expr = sp.sympify(expr).xreplace(rep_d).xreplace(rep_q)
        left = expr.atoms(sp.Derivative) | {
            a for a in expr.atoms(sp.Function) if a.args == (t,)}
        assert not left, left
        return expr

    return q_syms, qd_syms, plain


def load_model(name):
    """Symbolic model + its points: dict with plain-symbol M, f, zdot."""
    if name in REF_NAMES:
        index = REF_NAMES.index(name)
        m = REF_BUILDERS[index]()
        assert m["model"] == name
        d = dict(M=m["M"], f=m["f"], zdot=[], coords=m["coords"], speeds=[],
                 coord_names=m["coord_names"], param_syms=list(m["params"]),
                 param_names=m["param_names"], defaults=m["defaults"],
                 state_syms=[], state_names=[], input_syms=[], input_names=[],
                 method="LagrangesMethod (sympy_reference.py)",
                 seconds=m["seconds"])
        seed = ref.SEED + index
        fixture = os.path.join(HERE, name + ".json")
        q_syms, qd_syms, plain = plainer(d["coords"], [])
        out_names = list(m["outputs"])
        out_fn = sp.lambdify(q_syms + qd_syms + d["param_syms"],
                             [plain(m["outputs"][k]) for k in out_names],
                             modules="mpmath")

        def draw(rng):
            # The stream of sympy_reference.generate().
            pts, redraws = [], 0
            while len(pts) < ref.N_POINTS:
                q = [rng.uniform(lo, hi) for lo, hi in m["q_ranges"]]
                qd = [rng.uniform(lo, hi) for lo, hi in m["qd_ranges"]]
                params = [dv * rng.uniform(0.8, 1.2) for dv in m["defaults"]]
                outs = out_fn(*[mpmath.mpf(v) for v in q + qd + params])
                check = {k: mpmath.mpf(v) for k, v in zip(m["param_names"], params)}
                check.update({k: mpmath.mpf(v) for k, v in zip(m["coord_names"], q)})
                check["__out__"] = dict(zip(out_names, outs))
                if not m["valid"](check):
                    redraws += 1
                    continue
                pts.append((q, qd, [], [], params))
            return pts, redraws
        rs = os.path.join(ROOT, "examples", "models", name + ".rs")
    elif name in TREE_NAMES:
        index = TREE_NAMES.index(name)
        spec = trees.MODELS[index]
        k = trees.derive_kane(spec)
        d = dict(M=k["M"], f=k["f"], zdot=[], coords=k["q"], speeds=k["u"],
                 coord_names=spec["coord_names"], param_syms=list(k["syms"]),
                 param_names=k["names"], defaults=k["defaults"],
                 state_syms=[], state_names=[], input_syms=[], input_names=[],
                 method="KanesMethod u = q' (sympy_trees.py)",
                 seconds=k["seconds"])
        seed = trees.SEED + index
        fixture = os.path.join(trees.OUT_DIR, name + ".json")
        q_syms, qd_syms, plain = plainer(d["coords"], d["speeds"])
        spring_fn = sp.lambdify(q_syms + qd_syms + d["param_syms"],
                                [plain(L) for L in k["springs"]], modules="mpmath")

        def draw(rng):
            # The stream of sympy_trees.generate().
            pts, redraws = [], 0
            while len(pts) < trees.N_POINTS:
                qv = [rng.uniform(lo, hi) for lo, hi in spec["q_ranges"]]
                qdv = [rng.uniform(lo, hi) for lo, hi in spec["qd_ranges"]]
                pv = [dv * rng.uniform(0.8, 1.2) for dv in k["defaults"]]
                p = dict(zip(k["names"], pv))
                if not all(trees.inertia_ok(p, keys) for keys in spec["rigid_inertias"]):
                    redraws += 1
                    continue
                springs = spring_fn(*[mpmath.mpf(v) for v in qv + qdv + pv])
                if any(L <= mpmath.mpf("1e-3") for L in springs):
                    redraws += 1
                    continue
                pts.append((qv, qdv, [], [], pv))
            return pts, redraws
        rs = os.path.join(trees.OUT_DIR, name + ".rs")
    else:
        assert name == "driven_pendulum_2", name
        d = driven_pendulum_2()
        check_driven_source(d)
        seed = SEED_DRIVEN
        fixture = None

        def draw(rng):
            return draw_driven(rng, N_POINTS_DRIVEN)
        rs = os.path.join(OUT_DIR, "driven_pendulum_2.rs")
        q_syms, qd_syms, plain = plainer(d["coords"], [])

    n = len(d["coords"])
    d.update(
        name=name, seed=seed, draw=draw, fixture=fixture, rs=rs, n=n,
        q_syms=q_syms, qd_syms=qd_syms,
        Mp=sp.Matrix(n, n, [plain(e) for e in d["M"]]),
        fp=sp.Matrix([plain(e) for e in d["f"]]),
        zp=[plain(e) for e in d["zdot"]],
    )
    # M depends on q (and parameters) only.
    assert not (d["Mp"].free_symbols & set(qd_syms + d["state_syms"] + d["input_syms"]))
    return d


# --------------------------------------------------------------------------
# Exact derivatives: chain rule over the cse program
# --------------------------------------------------------------------------

def derivative_program(exprs, variables):
    """cse of exprs + exact gradients of every expr w.r.t. every variable.

    Returns (assignments, values, gradients) with values[i] the reduced
    exprs[i] and gradients[i][j] its derivative w.r.t. variables[j], all in
    terms of the assignment symbols, in evaluation order.
    """
    repl, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("c_"))
    index = {v: j for j, v in enumerate(variables)}
    grad = {v: {j: sp.S.One} for v, j in index.items()}  # symbol -> {j: expr}
    prog = []
    dsyms = sp.numbered_symbols("d_")

    def gradient(e):
        terms = {}
        for a in e.free_symbols:
            ga = grad.get(a)
            if not ga:
                continue
            pa = sp.diff(e, a)
            if pa == 0:
                continue
            if not pa.is_Atom:
                ps = next(dsyms)
                prog.append((ps, pa))
                pa = ps
            for j, gj in ga.items():
                terms.setdefault(j, []).append(pa if gj == 1 else pa * gj)
        return {j: sp.Add(*v) for j, v in terms.items()}

    for s, e in repl:
        prog.append((s, e))
        g = gradient(e)
        gs = {}
        for j, ge in g.items():
            if ge.is_Atom:
                gs[j] = ge
            else:
                ds = next(dsyms)
                prog.append((ds, ge))
                gs[j] = ds
        if gs:
            grad[s] = gs
    cache = {}
    gradients = []
    for e in reduced:
        if e not in cache:
            g = gradient(e)
            cache[e] = [g.get(j, sp.S.Zero) for j in range(len(variables))]
        gradients.append(cache[e])
    return prog, list(reduced), gradients


def to_float(x):
    if isinstance(x, mpmath.mpc):
        assert abs(x.imag) < mpmath.mpf(10) ** (-25) * (1 + abs(x.real)), x
        x = x.real
    v = float(x)
    assert v == v and abs(v) != float("inf"), x
    return v


def mp_matrix(rows, cols, vals):
    A = mpmath.matrix(rows, cols)
    for i in range(rows):
        for j in range(cols):
            A[i, j] = vals[i * cols + j]
    return A


class Evaluator:
    """xdot and its exact Jacobians at 30 digits for one model."""

    def __init__(self, d):
        n, nz, nu = d["n"], len(d["state_syms"]), len(d["input_syms"])
        self.n, self.nz, self.nu = n, nz, nu
        self.nx = 2 * n + nz
        self.vars = d["q_syms"] + d["qd_syms"] + d["state_syms"] + d["input_syms"]
        self.args = self.vars + d["param_syms"]
        exprs = list(d["Mp"]) + list(d["fp"]) + list(d["zp"])
        t0 = time.perf_counter()
        prog, vals, grads = derivative_program(exprs, self.vars)
        outs = vals + [g for row in grads for g in row]
        self.n_assign = len(prog)
        self.t_diff = time.perf_counter() - t0
        t0 = time.perf_counter()
        self.full = sp.lambdify(self.args, outs, modules="mpmath",
                                cse=lambda _e: (prog, outs))
        self.base = sp.lambdify(self.args, exprs, modules="mpmath", cse=True)
        self.t_lambdify = time.perf_counter() - t0

    def _mp(self, q, qd, z, u, p):
        return [mpmath.mpf(v) for v in list(q) + list(qd) + list(z) + list(u) + list(p)]

    def xdot_at(self, args):
        """xdot from the plain (non-derivative) function, mpf arguments."""
        n, nz = self.n, self.nz
        v = self.base(*args)
        M = mp_matrix(n, n, v[:n * n])
        f = mpmath.matrix(v[n * n:n * n + n])
        qdd = mpmath.lu_solve(M, f)
        zdot = v[n * n + n:]
        return [args[n + i] for i in range(n)] + [qdd[i] for i in range(n)] + list(zdot)

    def evaluate(self, q, qd, z, u, p):
        n, nz, nu, nx = self.n, self.nz, self.nu, self.nx
        nv = nx + nu
        v = self.full(*self._mp(q, qd, z, u, p))
        ne = n * n + n + nz
        vals, g = v[:ne], v[ne:]
        M = mp_matrix(n, n, vals[:n * n])
        f = mpmath.matrix(vals[n * n:n * n + n])
        zdot = vals[n * n + n:]
        G = lambda e, j: g[e * nv + j]  # noqa: E731
        qdd = mpmath.lu_solve(M, f)
        Minv = mpmath.inverse(M)
        J = mpmath.matrix(nx, nv)  # columns: x then u
        for i in range(n):
            J[i, n + i] = mpmath.mpf(1)
        for j in range(nv):
            rhs = mpmath.matrix(n, 1)
            for r in range(n):
                acc = G(n * n + r, j)                      # df_r / dv_j
                if j < n:                                   # dM/dq_j qdd
                    for c in range(n):
                        acc -= G(r * n + c, j) * qdd[c]
                rhs[r] = acc
            col = Minv * rhs
            for r in range(n):
                J[n + r, j] = col[r]
            for r in range(nz):
                J[2 * n + r, j] = G(n * n + n + r, j)
        xdot = list(qd) + [qdd[i] for i in range(n)] + list(zdot)
        return dict(M=M, f=f, qdd=qdd, zdot=zdot, xdot=xdot, J=J)

    def central_differences(self, q, qd, z, u, p):
        args = self._mp(q, qd, z, u, p)
        nv = self.nx + self.nu
        J = mpmath.matrix(self.nx, nv)
        for j in range(nv):
            h = FD_STEP * max(1, abs(args[j]))
            a1, a2 = list(args), list(args)
            a1[j] += h
            a2[j] -= h
            x1, x2 = self.xdot_at(a1), self.xdot_at(a2)
            for i in range(self.nx):
                J[i, j] = (x1[i] - x2[i]) / (2 * h)
        return J


def direct_jacobian(d):
    """sympy's Matrix.jacobian of [qd; M.LUsolve(f); zdot] (small models)."""
    xdot = sp.Matrix(list(d["qd_syms"]) + list(d["Mp"].LUsolve(d["fp"]))
                     + list(d["zp"]))
    variables = d["q_syms"] + d["qd_syms"] + d["state_syms"] + d["input_syms"]
    Jd = xdot.jacobian(sp.Matrix(variables))
    args = variables + d["param_syms"]
    return sp.lambdify(args, list(Jd), modules="mpmath", cse=True)


def rel_err(a, b):
    return abs(a - b) / max(1, abs(b))


# --------------------------------------------------------------------------
# Per-model run
# --------------------------------------------------------------------------

def run_model(name, sinew=None):
    mpmath.mp.dps = DPS
    log = []

    def say(msg):
        log.append(msg)
        print(f"[{name}] {msg}", flush=True)

    t_start = time.perf_counter()
    d = load_model(name)
    say(f"{d['method']}: derivation {d['seconds']:.2f} s "
        f"(model ready after {time.perf_counter() - t_start:.1f} s)")
    ev = Evaluator(d)
    n, nz, nu, nx = ev.n, ev.nz, ev.nu, ev.nx
    say(f"derivative program: {ev.n_assign} assignments, {ev.t_diff:.1f} s; "
        f"lambdify {ev.t_lambdify:.1f} s")
    direct = None
    if name in DIRECT_CHECK:
        t0 = time.perf_counter()
        direct = direct_jacobian(d)
        say(f"direct jacobian of M.LUsolve(f): {time.perf_counter() - t0:.1f} s")

    rng = random.Random(d["seed"])
    t0 = time.perf_counter()
    draws, redraws = d["draw"](rng)
    say(f"{len(draws)} points ({redraws} redraws), {time.perf_counter() - t0:.1f} s")

    fixture = None
    if d["fixture"] and os.path.exists(d["fixture"]):
        fixture = json.load(open(d["fixture"]))
        assert fixture["seed"] == d["seed"], (fixture["seed"], d["seed"])
        assert fixture["coordinates"] == d["coord_names"]
        assert fixture["parameters"] == d["param_names"]
        assert len(fixture["points"]) == len(draws)

    t0 = time.perf_counter()
    points = []
    worst_direct = mpmath.mpf(0)
    worst_fd = 0.0
    worst_fix = 0.0
    evaluated = []
    for k, (q, qd, z, u, p) in enumerate(draws):
        res = ev.evaluate(q, qd, z, u, p)
        J = res["J"]
        if direct is not None:
            vals = direct(*ev._mp(q, qd, z, u, p))
            nv = nx + nu
            for i in range(nx):
                for j in range(nv):
                    e = rel_err(J[i, j], vals[i * nv + j])
                    worst_direct = max(worst_direct, e)
        Jfd = ev.central_differences(q, qd, z, u, p)
        for i in range(nx):
            for j in range(nx + nu):
                worst_fd = max(worst_fd, float(rel_err(Jfd[i, j], J[i, j])))
        if fixture is not None:
            fp = fixture["points"][k]
            assert fp["q"] == q and fp["qd"] == qd, (k, fp["q"], q)
            assert fp["params"] == dict(zip(d["param_names"], p)), k
            pairs = ([(fp["M"][i][j], res["M"][i, j]) for i in range(n) for j in range(n)]
                     + [(fp["f"][i], res["f"][i]) for i in range(n)]
                     + [(fp["qdd"][i], res["qdd"][i]) for i in range(n)])
            for a, b in pairs:
                worst_fix = max(worst_fix, abs(a - to_float(b)) / max(1.0, abs(a)))
        points.append(dict(
            q=q, qd=qd, z=z, u=u,
            params=dict(zip(d["param_names"], p)),
            xdot=[to_float(v) for v in res["xdot"]],
            dxdot_dx=[[to_float(J[i, j]) for j in range(nx)] for i in range(nx)],
            dxdot_du=[[to_float(J[i, nx + j]) for j in range(nu)] for i in range(nx)],
        ))
        evaluated.append(res)
    t_eval = time.perf_counter() - t0
    msg = (f"evaluation + checks {t_eval:.1f} s; worst central-difference "
           f"rel. diff {worst_fd:.2e}")
    if direct is not None:
        msg += f"; worst direct-vs-identity rel. diff {mpmath.nstr(worst_direct, 3)}"
    if fixture is not None:
        msg += f"; worst fixture M/f/qdd rel. diff {worst_fix:.2e}"
    say(msg)
    assert worst_fd < TOL_FD, worst_fd
    assert worst_direct < TOL_DIRECT, worst_direct
    assert worst_fix < TOL_FIXTURE, worst_fix

    worst_sinew = None
    if sinew:
        worst_sinew = compare_with_sinew(sinew, d, draws[:5], evaluated[:5])
        say(f"sinew eval ({os.path.relpath(d['rs'], ROOT)}), 5 points: worst "
            f"M/f/qdd/zdot rel. diff {worst_sinew:.2e}")
        assert worst_sinew < TOL_SINEW, worst_sinew

    header = {
        "model": name,
        "generator": GENERATOR.format(method=d["method"]),
        "coordinates": d["coord_names"],
        "states": d["state_names"],
        "inputs": d["input_names"],
        "parameters": d["param_names"],
        "seed": d["seed"],
    }
    os.makedirs(OUT_DIR, exist_ok=True)
    path = os.path.join(OUT_DIR, name + ".json")
    head = json.dumps(header, separators=(",", ":"))[:-1]
    body = ",\n".join(json.dumps(pt, separators=(",", ":")) for pt in points)
    with open(path, "w") as fh:
        fh.write(head + ',"points":[\n' + body + "\n]}\n")
    secs = time.perf_counter() - t_start
    say(f"wrote {os.path.relpath(path, ROOT)} ({len(points)} points, "
        f"{os.path.getsize(path) / 1e6:.2f} MB), total {secs:.1f} s")
    return dict(name=name, points=len(points), seconds=secs, nx=nx, nu=nu,
                worst_fd=worst_fd,
                worst_direct=float(worst_direct) if direct is not None else None,
                worst_fixture=worst_fix if fixture is not None else None,
                worst_sinew=worst_sinew)


def compare_with_sinew(binary, d, draws, results):
    lines = []
    for q, qd, z, u, p in draws:
        rec = {"q": q, "qd": qd, "params": dict(zip(d["param_names"], p))}
        if z:
            rec["z"] = z
        if u:
            rec["u"] = u
        lines.append(json.dumps(rec))
    out = subprocess.run([binary, "eval", d["rs"]], input="\n".join(lines) + "\n",
                         capture_output=True, text=True, check=True).stdout
    got = [json.loads(s) for s in out.splitlines() if s.strip()]
    assert len(got) == len(draws), out
    n = d["n"]
    worst = 0.0
    for g, res in zip(got, results):
        pairs = ([(g["M"][i][j], res["M"][i, j]) for i in range(n) for j in range(n)]
                 + [(g["f"][i], res["f"][i]) for i in range(n)]
                 + [(g["qdd"][i], res["qdd"][i]) for i in range(n)]
                 + [(a, b) for a, b in zip(g.get("zdot", []), res["zdot"])])
        assert len(g.get("zdot", [])) == len(res["zdot"])
        for a, b in pairs:
            b = to_float(b)
            worst = max(worst, abs(a - b) / max(1.0, abs(b)))
    return worst


def main():
    args = sys.argv[1:]
    jobs = min(2, os.cpu_count() or 1)
    sinew = None
    wanted = []
    while args:
        a = args.pop(0)
        if a == "--jobs":
            jobs = int(args.pop(0))
        elif a == "--sinew":
            sinew = os.path.abspath(args.pop(0))
        else:
            assert a in ALL_MODELS, f"unknown model {a}; one of {ALL_MODELS}"
            wanted.append(a)
    # Largest first so the parallel run finishes early.
    order = ["planar_chain_6", "spatial_chain_6", "branched_tree"]
    names = [m for m in ALL_MODELS if not wanted or m in wanted]
    names.sort(key=lambda m: order.index(m) if m in order else len(order))
    t0 = time.perf_counter()
    if jobs > 1 and len(names) > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            summaries = list(pool.map(run_model, names, [sinew] * len(names)))
    else:
        summaries = [run_model(m, sinew) for m in names]
    print(f"\nall done in {time.perf_counter() - t0:.1f} s ({jobs} jobs)")
    for s in sorted(summaries, key=lambda s: ALL_MODELS.index(s["name"])):
        extra = ""
        if s["worst_direct"] is not None:
            extra += f"  direct {s['worst_direct']:.1e}"
        if s["worst_fixture"] is not None:
            extra += f"  fixture {s['worst_fixture']:.1e}"
        if s["worst_sinew"] is not None:
            extra += f"  sinew {s['worst_sinew']:.1e}"
        print(f"  {s['name']:18s} nx={s['nx']:2d} nu={s['nu']} {s['points']} pts "
              f"{s['seconds']:6.1f} s  fd {s['worst_fd']:.1e}{extra}")


if __name__ == "__main__":
    main()
