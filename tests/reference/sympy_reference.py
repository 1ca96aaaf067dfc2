"""Reference data for sinew, generated independently with SymPy.

Produces seven JSON files next to this script:

    sphere_muscle.json     particle on a sphere, muscle wrapping over a spherical bone
    double_pendulum.json   two rigid links, gravity, linear spring muscle, dampers
    cylinder_muscle.json   particle on a cylinder, muscle wrapping over the cylinder
    rigid_body_3d.json     rigid body on a fixed point, body-fixed XYZ angles,
                           full inertia tensor, gravity, springs, force, damper
    kitchen_sink.json      examples/models/kitchen_sink.rs: a point on a frame
                           with body-fixed ZXZ angles; V uses piecewise,
                           atan2, exp, ln, abs, tan, asin, acos, atan, powf
                           and sqrt; a damper and a force
    spring.json            examples/models/spring.rs: explicit energies, no
                           parameters, no outputs
    geodesic_end_vectors.json
                           plain-number values of WrappingSphere /
                           WrappingCylinder geodesic_length and
                           geodesic_end_vectors (no coordinates)

Each model file holds 200 deterministic random points, drawn from
random.Random(20261212 + i) with i = 0, 1, 2, 3 for sphere_muscle,
double_pendulum, cylinder_muscle, rigid_body_3d, 4 for the geodesic file and
5, 6 for kitchen_sink, spring (added later; the older files are unchanged), with
the mass matrix M and forcing f of sympy.physics.mechanics.LagrangesMethod
(SymPy convention M*qdd = f), qdd = M^-1 f, kinetic energy T, potential
energy V, and named scalar outputs (muscle lengths, a height, a speed).  Equations are derived
without simplify(); all expressions are evaluated with mpmath at 40 digits
and then rounded to Python floats (written with repr, i.e. full precision).
"sympy_derive_seconds" is the wall time of form_lagranges_equations +
mass_matrix + forcing for that model.

Rerun (from the repository root):

    python3 tests/reference/sympy_reference.py

Requires sympy==1.14.0 (mpmath ships with it).

Notes
-----
* sphere_muscle: the wrapping length is written out as R*acos(uA.dot(uB))
  because WrappingSphere.geodesic_length only accepts points on the surface.
* cylinder_muscle: the wrapped length uses WrappingCylinder.geodesic_length,
  which yields sqrt(h**2 + (r*alpha)**2) (valid for alpha in (0, 2*pi)).
  The viscous damper on alpha is not passed as a forcelist; instead
  LagrangesMethod is run without loads and the generalized force
  [-c*alpha', 0] is added to the forcing vector afterwards.
* double_pendulum: the joint damper is the torque pair -b*q2'*N.z on B and
  +b*q2'*N.z on A; the muscle damper is the force -c*Ldot*(D-C)/L at D.
* rigid_body_3d: B.orient_body_fixed(N, (q1, q2, q3), 'XYZ'), i.e. rotate
  about N.x by q1, then about the intermediate y by q2, then about the next
  z by q3 (checked: the DCM equals that of three chained orient_axis calls).
  Loads: F*N.y at E = O + a*B.x and the torque -c*B.ang_vel_in(N) on B.
* kitchen_sink: B.orient_body_fixed(N, (q, s/10, 0), 'ZXZ'), i.e. rotate
  about N.z by q, then about the new x by s/10, then the new z by 0 (as
  sinew's orient_body_fixed: chained orient_axis about the current frame's
  axes).  P = O + s*B.x + B.y/5 (mass m), C = P + w/|w|/10 with w =
  (w_x, w_y, w_z) in N (mass m/3; the vector parameter w becomes the
  parameters w_x, w_y, w_z).  V is the sum of the four potential_energy
  terms; sinew's ln is the natural log, atan2(y, x) takes y first,
  piecewise(c > 0, a, b) is Piecewise((a, c > 0), (b, True)), powf(1.5) is
  **(3/2).  linear_damper(0.05, d), d = |P - O|, is the force
  -0.05*d'*(P - O)/d at P (generalized force -c*d'*dd/dq_i); force(P, ...)
  is 0.1*N.z at P.  Outputs: height = (P - O).N.z, speed = |v_P in N|.
  Decimal literals are written as exact Rationals (sinew reads them as the
  nearest f64; the difference is ~1e-17 relative).  The coordinates are
  real dynamicsymbols, so that d/ds Abs(s - 1/5) is sign(s - 1/5); SymPy
  leaves a factor Derivative(s(t), s(t)) in it, which is evaluated (to 1)
  after the derivation.  States: q in (-3, 3) (tan(0.3 q) is far from its
  poles at |q| = 5.24), s in (-1, 1.5) (sqrt(2 + s) real); asin(sin(q)/2)
  and acos(cos(s)/2) are always in range and atan2(s, 1 + q**2) never
  meets its branch cut.  Points with |s - 0.2| <= 0.02 are redrawn: abs
  has its kink there (f jumps by 0.02) and the piecewise switches branch.
  The fixture was checked once against a hand-written derivation (explicit
  rotation matrices, T = (4m/3)|P'|**2/2, Lagrange's equations by diff):
  identical to all digits.  Near s = 0 the mass matrix is ill-conditioned
  (cond up to ~6e4: P's velocities along q and s are nearly parallel), so
  qdd there carries more rounding than M and f.
* spring: LagrangesMethod on the explicit Lagrangian x'**2/2 - 2*x**2 (the
  model writes its energies, not a particle); "params" and "outputs" are
  empty objects.
* geodesic_end_vectors.json (random.Random(20261212 + 4)): {"sphere": [...],
  "cylinder": [...]}, 20 records each, vectors as [x, y, z] in N, every
  value computed exactly in SymPy and evaluated at 40 digits.
  - sphere: WrappingSphere.point_on_surface needs Eq(|p|**2, r**2) to
    evaluate to True, which fails for floats (rounding) and for numeric or
    symbolic trig forms (Eq does not simplify them).  The points are
    therefore exact rationals: a random unit vector (normalized Gaussian
    triple) is mapped to stereographic coordinates, these floats are
    converted exactly to Rationals and mapped back, giving an exactly unit
    rational vector; r is the exact Rational of the drawn float.  "p1",
    "p2" are the (rounded) exact points.  Pairs with u1.u2 <= -0.9 are
    redrawn.
  - cylinder: WrappingCylinder(r, O, N.z) with P_i = (r*cos(a_i),
    r*sin(a_i), z_i), where r, a_i, z_i are the exact Rationals of the
    drawn floats (recorded).  Symbols substituted afterwards do NOT work:
    the symbolic branch of sympy's _directional_atan turns
    sin(a2-a1)/cos(a2-a1) into -tan(a1 - a2) and returns the angle
    a2 - a1 + 2*pi instead of a2 - a1.  With exact numbers the atan2
    branch is used, giving the positive-direction angle in [0, 2*pi).
  - end-vector convention (both surfaces): v1 is the unit tangent at P1
    pointing along the geodesic towards P2, v2 the unit tangent at P2
    pointing along the geodesic back towards P1.
"""

import json
import os
import random
import time

import mpmath
import sympy as sp
from sympy.physics.mechanics import (
    LagrangesMethod,
    Lagrangian,
    Particle,
    Point,
    ReferenceFrame,
    RigidBody,
    WrappingCylinder,
    WrappingSphere,
    dynamicsymbols,
    inertia,
)

SEED = 20261212
N_POINTS = 200
DPS = 40
GENERATOR = f"sympy {sp.__version__} LagrangesMethod"
OUT_DIR = os.path.dirname(os.path.abspath(__file__))

t = dynamicsymbols._t
half = sp.Rational(1, 2)


def mag(vec):
    """Vector magnitude written as sqrt(dot) (no simplification)."""
    return sp.sqrt(vec.dot(vec))


def derive(lag, coords, **kwargs):
    """Run LagrangesMethod and time the derivation (no simplify)."""
    t0 = time.perf_counter()
    lm = LagrangesMethod(lag, coords, **kwargs)
    lm.form_lagranges_equations()
    M = lm.mass_matrix
    f = lm.forcing
    return M, f, time.perf_counter() - t0


# --------------------------------------------------------------------------
# Models. Each builder returns a dict describing the symbolic model.
# --------------------------------------------------------------------------

def sphere_muscle():
    theta, phi = dynamicsymbols("theta phi")
    names = ["R", "m", "k", "L0", "Ax", "Ay", "Az", "Bx", "By", "Bz"]
    defaults = [1.0, 1.0, 20.0, 3.0, 2.0, 0.5, 1.0, -1.5, 1.5, -1.0]
    R, m, k, L0, Ax, Ay, Az, Bx, By, Bz = syms = sp.symbols(names)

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
    L_wrap = R * sp.acos(uA.dot(uB))
    L_tot = mag(P.pos_from(A)) + L_wrap + mag(P.pos_from(B))
    V = k * half * (L_tot - L0) ** 2

    part = Particle("part", P, m)
    part.potential_energy = V
    lag = Lagrangian(N, part)
    M, f, secs = derive(lag, [theta, phi])

    def valid(v):
        a2 = v["Ax"] ** 2 + v["Ay"] ** 2 + v["Az"] ** 2
        b2 = v["Bx"] ** 2 + v["By"] ** 2 + v["Bz"] ** 2
        return a2 > v["R"] ** 2 and b2 > v["R"] ** 2

    return dict(
        model="sphere_muscle", coords=[theta, phi], coord_names=["theta", "phi"],
        params=syms, param_names=names, defaults=defaults,
        M=M, f=f, T=part.kinetic_energy(N), V=V,
        outputs={"L_tot": L_tot},
        q_ranges=[(0.3, 2.8), (-3.0, 3.0)], qd_ranges=[(-2.0, 2.0)] * 2,
        valid=valid, seconds=secs,
    )


def double_pendulum():
    q1, q2 = dynamicsymbols("q1 q2")
    q1d, q2d = dynamicsymbols("q1 q2", 1)
    names = ["l1", "l2", "m1", "m2", "I1", "I2", "g", "k", "L0",
             "cx", "cy", "d", "c", "b"]
    defaults = [1.0, 0.8, 1.0, 0.7, 0.1, 0.05, 9.81, 50.0, 1.2,
                0.5, 0.8, 0.6, 0.3, 0.1]
    l1, l2, m1, m2, I1, I2, g, k, L0, cx, cy, d, c, b = syms = sp.symbols(names)

    N = ReferenceFrame("N")
    A = ReferenceFrame("A")
    B = ReferenceFrame("B")
    A.orient_axis(N, N.z, q1)
    B.orient_axis(A, A.z, q2)

    O = Point("O")
    O.set_vel(N, 0)
    P1 = O.locatenew("P1", l1 * A.x)
    G1 = O.locatenew("G1", (l1 / 2) * A.x)
    G2 = P1.locatenew("G2", (l2 / 2) * B.x)
    P2 = P1.locatenew("P2", l2 * B.x)
    C = O.locatenew("C", cx * N.x + cy * N.y)
    D = P1.locatenew("D", d * B.x)
    for pt in (P1, G1, G2, P2, C, D):
        pt.set_vel(N, pt.pos_from(O).dt(N))

    body1 = RigidBody("body1", G1, A, m1, (inertia(A, 0, 0, I1), G1))
    body2 = RigidBody("body2", G2, B, m2, (inertia(B, 0, 0, I2), G2))

    V_grav = m1 * g * G1.pos_from(O).dot(N.y) + m2 * g * G2.pos_from(O).dot(N.y)
    r_CD = D.pos_from(C)
    L = mag(r_CD)
    V_spring = k * half * (L - L0) ** 2
    V = V_grav + V_spring
    T = body1.kinetic_energy(N) + body2.kinetic_energy(N)
    lag = T - V

    Ldot = L.diff(t)
    forcelist = [
        (D, -c * Ldot * r_CD / L),
        (B, -b * q2d * N.z),
        (A, b * q2d * N.z),
    ]
    M, f, secs = derive(lag, [q1, q2], forcelist=forcelist, frame=N)

    def valid(v):
        return v["__out__"]["L"] > 1e-3

    return dict(
        model="double_pendulum", coords=[q1, q2], coord_names=["q1", "q2"],
        params=syms, param_names=names, defaults=defaults,
        M=M, f=f, T=T, V=V, outputs={"L": L},
        q_ranges=[(-3.0, 3.0)] * 2, qd_ranges=[(-3.0, 3.0)] * 2,
        valid=valid, seconds=secs,
    )


def cylinder_muscle():
    alpha, h = dynamicsymbols("alpha h")
    alphad = dynamicsymbols("alpha", 1)
    names = ["r", "m", "k", "L0", "bx", "by", "bz", "c"]
    defaults = [0.5, 1.0, 30.0, 2.0, 1.0, -1.0, 1.5, 0.2]
    r, m, k, L0, bx, by, bz, c = syms = sp.symbols(names)

    N = ReferenceFrame("N")
    O = Point("O")
    O.set_vel(N, 0)
    cyl = WrappingCylinder(r, O, N.z)
    Q = O.locatenew("Q", r * N.x)
    P = O.locatenew("P", r * sp.cos(alpha) * N.x + r * sp.sin(alpha) * N.y + h * N.z)
    P.set_vel(N, P.pos_from(O).dt(N))
    Bp = O.locatenew("Bp", bx * N.x + by * N.y + bz * N.z)

    L = cyl.geodesic_length(Q, P) + mag(Bp.pos_from(P))
    V = k * half * (L - L0) ** 2

    part = Particle("part", P, m)
    part.potential_energy = V
    lag = Lagrangian(N, part)
    M, f, secs = derive(lag, [alpha, h])
    # Viscous damper on alpha, added directly as a generalized force (M*qdd = f + Q).
    f = f + sp.Matrix([-c * alphad, 0])

    def valid(v):
        px = v["r"] * mpmath.cos(v["alpha"])
        py = v["r"] * mpmath.sin(v["alpha"])
        dist2 = (v["bx"] - px) ** 2 + (v["by"] - py) ** 2 + (v["bz"] - v["h"]) ** 2
        return dist2 > 1e-6 and v["bx"] ** 2 + v["by"] ** 2 > v["r"] ** 2

    return dict(
        model="cylinder_muscle", coords=[alpha, h], coord_names=["alpha", "h"],
        params=syms, param_names=names, defaults=defaults,
        M=M, f=f, T=part.kinetic_energy(N), V=V, outputs={"L": L},
        q_ranges=[(0.2, 2.8), (-1.0, 1.0)], qd_ranges=[(-2.0, 2.0)] * 2,
        valid=valid, seconds=secs,
    )


def rigid_body_3d():
    q1, q2, q3 = coords = dynamicsymbols("q1 q2 q3")
    names = ["m", "Ixx", "Iyy", "Izz", "Ixy", "Iyz", "Izx", "a", "b", "g",
             "kt", "F", "c"]
    defaults = [2.0, 0.3, 0.4, 0.5, 0.05, -0.03, 0.02, 0.4, 0.1, 9.81,
                3.0, 1.5, 0.2]
    m, Ixx, Iyy, Izz, Ixy, Iyz, Izx, a, b, g, kt, F, c = syms = sp.symbols(names)

    N = ReferenceFrame("N")
    B = ReferenceFrame("B")
    # Rotate about N.x by q1, then the new y by q2, then the new z by q3.
    B.orient_body_fixed(N, (q1, q2, q3), "XYZ")

    O = Point("O")
    O.set_vel(N, 0)
    G = O.locatenew("G", a * B.x + b * B.z)
    E = O.locatenew("E", a * B.x)
    for pt in (G, E):
        pt.set_vel(N, pt.pos_from(O).dt(N))

    I_G = inertia(B, Ixx, Iyy, Izz, ixy=Ixy, iyz=Iyz, izx=Izx)
    body = RigidBody("body", G, B, m, (I_G, G))

    h = G.pos_from(O).dot(N.z)
    V = m * g * h + kt * half * (q1 ** 2 + q2 ** 2 + q3 ** 2)
    T = body.kinetic_energy(N)
    lag = T - V

    forcelist = [
        (E, F * N.y),
        (B, -c * B.ang_vel_in(N)),
    ]
    M, f, secs = derive(lag, list(coords), forcelist=forcelist, frame=N)

    def valid(v):
        return True

    return dict(
        model="rigid_body_3d", coords=list(coords),
        coord_names=["q1", "q2", "q3"],
        params=syms, param_names=names, defaults=defaults,
        M=M, f=f, T=T, V=V, outputs={"h": h},
        q_ranges=[(-1.2, 1.2)] * 3, qd_ranges=[(-2.0, 2.0)] * 3,
        valid=valid, seconds=secs,
    )


def kitchen_sink():
    """examples/models/kitchen_sink.rs, written out again in SymPy."""
    # real=True: Abs(s - 1/5) then differentiates to sign(s - 1/5) instead of
    # the re/im form SymPy uses for complex arguments.
    q, s = dynamicsymbols("q s", real=True)
    names = ["m", "k", "w_x", "w_y", "w_z"]
    defaults = [1.5, 4.0, 0.2, 0.1, 1.0]
    m, k, w_x, w_y, w_z = syms = sp.symbols(names)
    R = sp.Rational

    N = ReferenceFrame("N")
    B = ReferenceFrame("B")
    # Rotate about N.z by q, then about the new x by s/10, then the new z by 0.
    B.orient_body_fixed(N, (q, s / 10, 0), "ZXZ")

    O = Point("O")
    O.set_vel(N, 0)
    P = O.locatenew("P", s * B.x + R(1, 5) * B.y)
    axis = w_x * N.x + w_y * N.y + w_z * N.z
    C = P.locatenew("C", R(1, 10) * axis.normalize())
    for pt in (P, C):
        pt.set_vel(N, pt.pos_from(O).dt(N))

    part_p = Particle("part_p", P, m)
    part_c = Particle("part_c", C, m / 3)
    T = part_p.kinetic_energy(N) + part_c.kinetic_energy(N)

    r_OP = P.pos_from(O)
    d = mag(r_OP)
    V = (
        k / 2 * (d - R(2, 5)) ** 2
        + R(1, 10) * sp.exp(-s ** 2)
        + R(1, 20) * sp.atan(q)
        + R(1, 100) * sp.Abs(s - R(1, 5))
        + R(1, 50) * sp.tan(R(3, 10) * q)
        + R(1, 100) * sp.log(2 + sp.sin(q))
        + R(1, 100) * sp.atan2(s, 1 + q ** 2)
        + R(1, 100) * sp.Piecewise(((s - R(1, 5)) ** 2, s - R(1, 5) > 0), (0, True))
        + R(1, 1000) * (1 + s ** 2) ** R(3, 2)
        + R(1, 1000) * sp.asin(sp.sin(q) / 2)
        + R(1, 1000) * sp.acos(sp.cos(s) / 2)
        + R(1, 1000) * sp.sqrt(2 + s)
    )
    lag = T - V

    # linear_damper(0.05, d): the force -c*ddot along O->P, applied at P
    # (O is fixed); force(P, 0.1*N.z).
    c = R(1, 20)
    forcelist = [
        (P, -c * d.diff(t) * r_OP / d),
        (P, R(1, 10) * N.z),
    ]
    M, f, secs = derive(lag, [q, s], forcelist=forcelist, frame=N)
    # Abs._eval_derivative leaves the factor Derivative(s(t), s(t)) (= 1)
    # unevaluated in d/ds Abs(s - 1/5); evaluate those (and only those:
    # the speeds Derivative(., t) stay).
    def not_time(e):
        return isinstance(e, sp.Derivative) and any(v != t for v in e.variables)

    f = f.applyfunc(lambda e: e.replace(not_time, lambda e: e.doit()))

    def valid(v):
        # Keep away from s = 0.2, where abs(s - 0.2) has its kink (f jumps)
        # and the piecewise switches branch.
        return abs(v["s"] - mpmath.mpf(1) / 5) > 0.02

    return dict(
        model="kitchen_sink", coords=[q, s], coord_names=["q", "s"],
        params=syms, param_names=names, defaults=defaults,
        M=M, f=f, T=T, V=V,
        outputs={"height": r_OP.dot(N.z), "speed": mag(P.vel(N))},
        q_ranges=[(-3.0, 3.0), (-1.0, 1.5)], qd_ranges=[(-2.0, 2.0)] * 2,
        valid=valid, seconds=secs,
    )


def spring():
    """examples/models/spring.rs: explicit energies, no parameters/outputs."""
    x = dynamicsymbols("x")
    xd = dynamicsymbols("x", 1)
    T = xd ** 2 / 2
    V = 2 * x ** 2
    M, f, secs = derive(T - V, [x])
    return dict(
        model="spring", coords=[x], coord_names=["x"],
        params=[], param_names=[], defaults=[],
        M=M, f=f, T=T, V=V, outputs={},
        q_ranges=[(-2.0, 2.0)], qd_ranges=[(-2.0, 2.0)],
        valid=lambda v: True, seconds=secs,
    )


# --------------------------------------------------------------------------
# Numerical evaluation
# --------------------------------------------------------------------------

def make_evaluator(model):
    """Replace dynamic symbols by plain symbols and lambdify (mpmath)."""
    coords = model["coords"]
    n = len(coords)
    q_syms = sp.symbols(f"q_0:{n}")
    qd_syms = sp.symbols(f"qd_0:{n}")
    # Derivatives first, then the coordinates themselves.
    rep_d = {qi.diff(t): s for qi, s in zip(coords, qd_syms)}
    rep_q = {qi: s for qi, s in zip(coords, q_syms)}

    def plain(expr):
        expr = sp.sympify(expr).xreplace(rep_d).xreplace(rep_q)
        leftover = expr.atoms(sp.Function) & set(coords) | expr.atoms(sp.Derivative)
        assert not leftover, leftover
        return expr

    out_names = list(model["outputs"])
    exprs = (
        [plain(e) for e in model["M"]]
        + [plain(e) for e in model["f"]]
        + [plain(model["T"]), plain(model["V"])]
        + [plain(model["outputs"][nm]) for nm in out_names]
    )
    args = list(q_syms) + list(qd_syms) + list(model["params"])
    fn = sp.lambdify(args, exprs, modules="mpmath", cse=True)

    def evaluate(q, qd, params):
        vals = fn(*[mpmath.mpf(x) for x in list(q) + list(qd) + list(params)])
        M = mpmath.matrix(n, n)
        for i in range(n):
            for j in range(n):
                M[i, j] = vals[i * n + j]
        f = mpmath.matrix([vals[n * n + i] for i in range(n)])
        rest = vals[n * n + n:]
        qdd = mpmath.lu_solve(M, f)
        return dict(
            M=M, f=f, qdd=qdd, T=rest[0], V=rest[1],
            outputs=dict(zip(out_names, rest[2:])),
        )

    return evaluate, out_names


def to_float(x):
    if isinstance(x, mpmath.mpc):
        assert abs(x.imag) < mpmath.mpf(10) ** (-30) * (1 + abs(x.real)), x
        x = x.real
    v = float(x)
    assert v == v and abs(v) != float("inf"), x
    return v


def generate(model, rng):
    evaluate, out_names = make_evaluator(model)
    n = len(model["coords"])
    points = []
    redraws = 0
    while len(points) < N_POINTS:
        q = [rng.uniform(lo, hi) for lo, hi in model["q_ranges"]]
        qd = [rng.uniform(lo, hi) for lo, hi in model["qd_ranges"]]
        params = [d * rng.uniform(0.8, 1.2) for d in model["defaults"]]
        res = evaluate(q, qd, params)
        check = {nm: mpmath.mpf(v) for nm, v in zip(model["param_names"], params)}
        check.update({nm: mpmath.mpf(v) for nm, v in zip(model["coord_names"], q)})
        check["__out__"] = res["outputs"]
        if not model["valid"](check):
            redraws += 1
            continue
        points.append(dict(
            q=q,
            qd=qd,
            params=dict(zip(model["param_names"], params)),
            M=[[to_float(res["M"][i, j]) for j in range(n)] for i in range(n)],
            f=[to_float(res["f"][i]) for i in range(n)],
            qdd=[to_float(res["qdd"][i]) for i in range(n)],
            T=to_float(res["T"]),
            V=to_float(res["V"]),
            outputs={nm: to_float(res["outputs"][nm]) for nm in out_names},
        ))
    return points, out_names, redraws


# --------------------------------------------------------------------------
# Wrapping-geometry reference values (plain numbers, no coordinates)
# --------------------------------------------------------------------------

N_GEODESIC = 20


def vec_num(vec, frame):
    """Exact sympy vector -> list of floats (evaluated at DPS digits)."""
    return [float(sp.N(vec.dot(ax), DPS)) for ax in (frame.x, frame.y, frame.z)]


def num(expr):
    return float(sp.N(expr, DPS))


def exact_unit_vector(u):
    """Exact rational unit vector close to the float unit vector u.

    Stereographic projection from the pole farther away from u; the
    projected floats are converted exactly to Rationals and mapped back.
    """
    x, y, z = u
    sgn = 1 if z <= 0 else -1          # project from (0, 0, sgn)
    s = sp.Rational(x / (1 - sgn * z))
    w = sp.Rational(y / (1 - sgn * z))
    d = 1 + s ** 2 + w ** 2
    return [2 * s / d, 2 * w / d, sgn * (s ** 2 + w ** 2 - 1) / d]


def geodesic_sphere_records(rng):
    N = ReferenceFrame("N")
    O = Point("O")
    records = []
    while len(records) < N_GEODESIC:
        r = sp.Rational(rng.uniform(0.5, 2.0))
        us = []
        for _ in range(2):
            g3 = [rng.gauss(0.0, 1.0) for _ in range(3)]
            nrm = sum(c * c for c in g3) ** 0.5
            us.append(exact_unit_vector([c / nrm for c in g3]))
        u1, u2 = us
        assert sum(c * c for c in u1) == 1 and sum(c * c for c in u2) == 1
        if sum(c1 * c2 for c1, c2 in zip(u1, u2)) <= sp.Rational(-9, 10):
            continue
        sphere = WrappingSphere(r, O)
        P1 = O.locatenew("P1", r * (u1[0] * N.x + u1[1] * N.y + u1[2] * N.z))
        P2 = O.locatenew("P2", r * (u2[0] * N.x + u2[1] * N.y + u2[2] * N.z))
        assert sphere.point_on_surface(P1) and sphere.point_on_surface(P2)
        length = sphere.geodesic_length(P1, P2)
        v1, v2 = sphere.geodesic_end_vectors(P1, P2)
        records.append({
            "r": num(r),
            "p1": vec_num(P1.pos_from(O), N),
            "p2": vec_num(P2.pos_from(O), N),
            "length": num(length),
            "v1": vec_num(v1, N),
            "v2": vec_num(v2, N),
        })
    return records


def geodesic_cylinder_records(rng):
    N = ReferenceFrame("N")
    O = Point("O")
    records = []
    while len(records) < N_GEODESIC:
        r = rng.uniform(0.5, 2.0)
        a1 = rng.uniform(0.0, 1.0)
        a2 = rng.uniform(a1 + 0.2, a1 + 2.5)
        z1 = rng.uniform(-1.0, 1.0)
        z2 = rng.uniform(-1.0, 1.0)
        R, A1, A2, Z1, Z2 = (sp.Rational(x) for x in (r, a1, a2, z1, z2))
        cyl = WrappingCylinder(R, O, N.z)
        P1 = O.locatenew("P1", R * sp.cos(A1) * N.x + R * sp.sin(A1) * N.y + Z1 * N.z)
        P2 = O.locatenew("P2", R * sp.cos(A2) * N.x + R * sp.sin(A2) * N.y + Z2 * N.z)
        length = cyl.geodesic_length(P1, P2)
        v1, v2 = cyl.geodesic_end_vectors(P1, P2)
        # Independent check: positive-direction angle a2 - a1 in (0, 2*pi).
        expect = sp.sqrt((R * (A2 - A1)) ** 2 + (Z2 - Z1) ** 2)
        assert abs(sp.N(length - expect, DPS)) < 1e-30, (length, expect)
        records.append({
            "r": r,
            "a1": a1,
            "a2": a2,
            "z1": z1,
            "z2": z2,
            "p1": vec_num(P1.pos_from(O), N),
            "p2": vec_num(P2.pos_from(O), N),
            "length": num(length),
            "v1": vec_num(v1, N),
            "v2": vec_num(v2, N),
        })
    return records


def write_geodesic_file(seed):
    rng = random.Random(seed)
    data = {
        "sphere": geodesic_sphere_records(rng),
        "cylinder": geodesic_cylinder_records(rng),
    }
    path = os.path.join(OUT_DIR, "geodesic_end_vectors.json")
    with open(path, "w") as fh:
        json.dump(data, fh, indent=1)
        fh.write("\n")
    print(f"  wrote {path} ({len(data['sphere'])} sphere, "
          f"{len(data['cylinder'])} cylinder records)")


def main():
    mpmath.mp.dps = DPS
    # (builder, seed offset).  The offsets 0-3 and 4 (geodesic file) predate
    # kitchen_sink and spring, which take 5 and 6, so the older fixtures are
    # unchanged.
    builders = (
        (sphere_muscle, 0),
        (double_pendulum, 1),
        (cylinder_muscle, 2),
        (rigid_body_3d, 3),
        (kitchen_sink, 5),
        (spring, 6),
    )
    for builder, offset in builders:
        # One independent, fixed stream per model so each file is reproducible
        # on its own.
        seed = SEED + offset
        rng = random.Random(seed)
        model = builder()
        print(f"{model['model']}: LagrangesMethod derivation took "
              f"{model['seconds']:.3f} s")
        points, out_names, redraws = generate(model, rng)
        data = {
            "model": model["model"],
            "generator": GENERATOR,
            "coordinates": model["coord_names"],
            "parameters": model["param_names"],
            "outputs": out_names,
            "seed": seed,
            "sympy_derive_seconds": model["seconds"],
            "points": points,
        }
        path = os.path.join(OUT_DIR, model["model"] + ".json")
        with open(path, "w") as fh:
            json.dump(data, fh, indent=1)
            fh.write("\n")
        print(f"  wrote {path} ({len(points)} points, {redraws} redraws)")
    write_geodesic_file(SEED + 4)

if __name__ == "__main__":
    main()
