"""Reference shortest paths around an infinite cylinder, found NUMERICALLY.

Produces tests/reference/wrapping/cylinder.json.

Problem: cylinder with centre C, unit axis u, radius R; end points A, B outside
it.  The shortest A->B path that does not enter the cylinder is either the
straight segment (if it stays at distance >= R from the axis) or
A -> T1 (straight, tangent) -> helix on the surface -> T2 -> B (straight).

Method (deliberately NOT the closed-form "unroll the cylinder" formula):

  * Local frame (e1, e2, u) built here from u alone.  Tangent points
        T_i = C + z_i u + R (cos th_i e1 + sin th_i e2)
    and total length, for a FIXED way round (sign of th2 - th1),
        L(th1, z1, th2, z2) = |T1 - A| + sqrt((R (th2-th1))^2 + (z2-z1)^2)
                              + |B - T2|
    with analytic gradient and Hessian (same code runs in float and mpmath).
  * Admissible set: T1 must be visible from A (A on the outer side of the
    tangent plane at T1: a_perp . n(th1) >= R), T2 visible from B, and the
    helix must go the asked way round.  Both ways round are solved; the
    shorter is recorded, the other one as "other_side_length".
  * Why this is delicate: at the tangent point L is flat to SECOND order in
    th (moving T1 along the circle trades straight length for arc length
    one-for-one to that order), and moving T1 past it lowers L further, as
    the straight piece then cuts through the cylinder.  So the optimum is a
    constrained minimum on the boundary of the visible arc, with zero slope
    and zero curvature there: the gradient has a double root and the
    Hessian is singular in th.  Plain unconstrained minimisers drift past
    the tangent point or blow up, hence the scheme below.
  * Stage 1, scipy: SLSQP with the visibility constraints, from a crude
    start (T1 under A, T2 under B, z1 = z2 = mean axial coordinate; NOT the
    tangent construction).  Because L is so flat it stops ~1e-5 rad short.
  * Stage 2, mpmath at 50 digits, nested Newton: inner Newton on (z1, z2)
    for fixed th (strictly convex); outer Newton on (th1, th2) for
    F(th) = min_z L with the reduced (Schur complement) Hessian, started
    1e-4 rad inside the visible arcs and kept inside them.  F is convex
    there, so the iteration is monotone; a ~2x step exploits the double
    root.  Stops when the Newton step is < 1e-20 (th, z then good to
    ~1e-20; L, cubic in the th error, to far beyond 1e-30).
  * Checks at every optimum: |gradient| ~ 0, both straight pieces tangent
    (unit(A - T1) . n(T1) ~ 0, same at T2), the way round is the one asked
    for, and random admissible perturbations (tangent points moved back into
    the visible arcs, z anywhere) all lengthen the path.  Straight segments
    are admissible iff their cross-section distance to the axis is >= R
    (computed in mpmath).
  * Only as a cross-check (not the reference) the closed form
        L_perp = sqrt(|a|^2-R^2) + sqrt(|b|^2-R^2)
                 + R (gamma - acos(R/|a|) - acos(R/|b|)),  L = hypot(L_perp, dz)
    is evaluated in float64 and the max deviation is printed.

Cases (seeded, metres): "random" (random axis, ~70 % wrapping), "axis_aligned"
(u exactly +-x/y/z), "grazing" (straight segment passes the axis at
R (1 +- eps), eps log-uniform in [1e-6, 1e-3]), "planar" (A and B at the same
axial coordinate, up to rounding of the world coordinates), "tie" (A, axis, B
nearly collinear in the cross-section: both ways round almost equal).

Each case: radius, center, axis, a, b, wraps, length, arc_length (0 if
straight), wrap_angle (|th2 - th1|, 0 if straight), t1 (nearest A), t2
(nearest B) (null if straight), other_side_length (null if straight), kind.
Floats are written with repr (full double precision).

Rerun (from the repository root):

    python3 tests/reference/cylinder_shortest_path.py

Requires numpy, scipy, mpmath.
"""

import json
import math
import os
import sys
import time

import mpmath as mp
import numpy as np
from scipy.optimize import minimize

mp.mp.dps = 50   # >= 30 digits asked; headroom for the slow th convergence
STEP_TOL = mp.mpf("1e-20")   # mp Newton stops when the step is below this
SEED = 20240611
PERTURB_RNG = np.random.default_rng(SEED + 1)   # minimality test only
OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "wrapping", "cylinder.json")


# --------------------------------------------------------------------------
# Backend-generic geometry (works with float + math, or mpf + mpmath)
# --------------------------------------------------------------------------
class FloatOps:
    sqrt, cos, sin, acos, atan2, pi = math.sqrt, math.cos, math.sin, math.acos, math.atan2, math.pi

    @staticmethod
    def num(x):
        return float(x)


class MpOps:
    sqrt, cos, sin, acos, atan2 = mp.sqrt, mp.cos, mp.sin, mp.acos, mp.atan2
    pi = mp.pi

    @staticmethod
    def num(x):
        return mp.mpf(x)  # exact for Python floats


def dot(p, q):
    return p[0] * q[0] + p[1] * q[1] + p[2] * q[2]


def sub(p, q):
    return [p[0] - q[0], p[1] - q[1], p[2] - q[2]]


def cross(p, q):
    return [p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]]


def frame(u, ops):
    """Orthonormal (e1, e2, u_hat) from u alone (Gram-Schmidt on the
    coordinate axis least aligned with u)."""
    n = ops.sqrt(dot(u, u))
    uh = [x / n for x in u]
    k = min(range(3), key=lambda i: abs(uh[i]))
    ref = [ops.num(0)] * 3
    ref[k] = ops.num(1)
    c = dot(ref, uh)
    e1 = [ref[i] - c * uh[i] for i in range(3)]
    m = ops.sqrt(dot(e1, e1))
    e1 = [x / m for x in e1]
    return e1, cross(uh, e1), uh


def to_local(p, c, fr):
    d = sub(p, c)
    return [dot(d, fr[0]), dot(d, fr[1]), dot(d, fr[2])]


def to_world(loc, c, fr):
    return [c[i] + loc[0] * fr[0][i] + loc[1] * fr[1][i] + loc[2] * fr[2][i] for i in range(3)]


def seg_part(th, z, p, R, ops):
    """|T(th, z) - p|, its gradient and Hessian in (th, z).
    T = (R cos th, R sin th, z) in the local frame."""
    c, s = ops.cos(th), ops.sin(th)
    d = [R * c - p[0], R * s - p[1], z - p[2]]
    n = ops.sqrt(dot(d, d))
    dh = [x / n for x in d]
    t_th = [-R * s, R * c, 0]          # dT/dth
    t_thth = [-R * c, -R * s, 0]       # d2T/dth2 (d2T/dz2 = d2T/dth dz = 0)
    g_th = dot(dh, t_th)
    g_z = dh[2]
    h_thth = (R * R - g_th * g_th) / n + dot(dh, t_thth)
    h_thz = (0 - g_th * g_z) / n
    h_zz = (1 - g_z * g_z) / n
    return n, [g_th, g_z], [[h_thth, h_thz], [h_thz, h_zz]]


def length_ghess(q, a, b, R, ops):
    """Total length L(th1, z1, th2, z2), gradient (4) and Hessian (4x4)."""
    th1, z1, th2, z2 = q
    n1, g1, H1 = seg_part(th1, z1, a, R, ops)
    n2, g2, H2 = seg_part(th2, z2, b, R, ops)
    D, w = th2 - th1, z2 - z1
    h = ops.sqrt(R * R * D * D + w * w)
    gh = [R * R * D / h, w / h]                     # d h / d(D, w)
    h3 = h * h * h
    Hh = [[R * R / h - R ** 4 * D * D / h3, -R * R * D * w / h3],
          [-R * R * D * w / h3, 1 / h - w * w / h3]]
    L = n1 + h + n2
    grad = [g1[0] - gh[0], g1[1] - gh[1], g2[0] + gh[0], g2[1] + gh[1]]
    H = [[0 * L for _ in range(4)] for _ in range(4)]
    for i in range(2):
        for j in range(2):
            H[i][j] += H1[i][j]
            H[2 + i][2 + j] += H2[i][j]
    sgn = [-1, -1, 1, 1]         # D = th2 - th1, w = z2 - z1
    which = [0, 1, 0, 1]         # variable -> (D, w) index
    for i in range(4):
        for j in range(4):
            H[i][j] += sgn[i] * sgn[j] * Hh[which[i]][which[j]]
    return L, grad, H, h


def straight_clearance(a, b, ops):
    """Minimum distance from the axis of the segment a-b (cross-section)."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    dd = dx * dx + dy * dy
    t = 0 if dd == 0 else -(a[0] * dx + a[1] * dy) / dd
    t = min(max(t, 0), 1)
    px, py = a[0] + t * dx, a[1] + t * dy
    return ops.sqrt(px * px + py * py)


def crude_start(a, b, way):
    """Start for the optimiser, deliberately NOT the tangent construction:
    T1 straight "below" A, T2 straight "below" B (polar angles of a, b in the
    cross-section), th2 on the branch that goes round the asked way
    (way = +1: th increases along the path, i.e. counter-clockwise about u),
    z1 = z2 = mean axial coordinate (no axial split assumed)."""
    pa, pb = math.atan2(a[1], a[0]), math.atan2(b[1], b[0])
    gam = ((pb - pa) * way) % (2 * math.pi)      # angle a -> b the asked way
    zm = (a[2] + b[2]) / 2
    return [pa, zm, pa + way * gam, zm]


# --------------------------------------------------------------------------
# Solver for one way round
# --------------------------------------------------------------------------
def solve_way(a_f, b_f, R_f, a_m, b_m, R_m, way, stats):
    """Shortest wrapping path going round the given way (+1 / -1)."""
    x0 = np.array(crude_start(a_f, b_f, way))

    def f(x):
        return length_ghess(list(x), a_f, b_f, R_f, FloatOps)[0]

    def g(x):
        return np.array(length_ghess(list(x), a_f, b_f, R_f, FloatOps)[1])

    # Admissibility as constraints: T1 visible from A, i.e. A on the outer
    # side of the tangent plane at T1 (a . n(th1) >= R), same for B/T2; and
    # the helix goes the asked way round.
    def visible(p, i):
        return {"type": "ineq",
                "fun": lambda x: (p[0] * math.cos(x[i]) + p[1] * math.sin(x[i]) - R_f) / R_f,
                "jac": lambda x: np.array([(-p[0] * math.sin(x[i]) + p[1] * math.cos(x[i])) / R_f
                                           if j == i else 0.0 for j in range(4)])}
    cons = [visible(a_f, 0), visible(b_f, 2),
            {"type": "ineq", "fun": lambda x: way * (x[2] - x[0]),
             "jac": lambda x: np.array([-way, 0.0, way, 0.0])}]
    res = minimize(f, x0, jac=g, constraints=cons, method="SLSQP",
                   options={"ftol": 1e-16, "maxiter": 1000})
    if not res.success:
        raise RuntimeError("SLSQP failed: %s" % res.message)
    x = res.x
    stats["scipy_grad"] = max(stats["scipy_grad"], float(np.max(np.abs(g(x)))))
    stats["scipy_iters"] = max(stats["scipy_iters"], res.nit)

    # Newton polish in mpmath, nested (see NOTE in the module docstring):
    #   inner: for fixed (th1, th2), Newton on (z1, z2) -- strictly convex,
    #          smooth, quadratically convergent;
    #   outer: Newton on (th1, th2) for F(th) = min_z L with the reduced
    #          (Schur complement) Hessian, kept inside the visible arcs.
    # F is convex on the visible arcs and its minimum is on their boundary
    # with zero slope and zero curvature, so the plain outer Newton step is
    # half the th error; iterate until the Newton step is < 1e-20.  The
    # start is moved 1e-4 rad back inside the arcs (SLSQP may stop on the
    # boundary, where the Hessian is numerically singular).
    def feasible(th1, th2):
        return all(p[0] * mp.cos(t) + p[1] * mp.sin(t) > R_m for p, t in ((a_m, th1), (b_m, th2)))

    def inner(th1, th2, z):
        z1, z2 = z
        for _ in range(200):
            L, grad, Hm, h = length_ghess([th1, z1, th2, z2], a_m, b_m, R_m, MpOps)
            Hz = mp.matrix([[Hm[1][1], Hm[1][3]], [Hm[3][1], Hm[3][3]]])
            dz = mp.lu_solve(Hz, -mp.matrix([grad[1], grad[3]]))
            if mp.norm(dz) < mp.mpf("1e-35"):
                return [z1 + dz[0], z2 + dz[1]]
            t = mp.mpf(1)
            while length_ghess([th1, z1 + t * dz[0], th2, z2 + t * dz[1]],
                               a_m, b_m, R_m, MpOps)[0] > L and t > mp.mpf("1e-12"):
                t /= 2
            z1, z2 = z1 + t * dz[0], z2 + t * dz[1]
        raise RuntimeError("inner z solve did not converge")

    th1, th2 = mp.mpf(float(x[0])) - way * mp.mpf("1e-4"), mp.mpf(float(x[2])) + way * mp.mpf("1e-4")
    if not feasible(th1, th2):
        raise RuntimeError("polish start not admissible")
    z = inner(th1, th2, [mp.mpf(float(x[1])), mp.mpf(float(x[3]))])
    for it in range(300):
        L, grad, Hm, h = length_ghess([th1, z[0], th2, z[1]], a_m, b_m, R_m, MpOps)
        Hm = mp.matrix(Hm)
        Htt = mp.matrix([[Hm[0, 0], Hm[0, 2]], [Hm[2, 0], Hm[2, 2]]])
        Htz = mp.matrix([[Hm[0, 1], Hm[0, 3]], [Hm[2, 1], Hm[2, 3]]])
        Hzz = mp.matrix([[Hm[1, 1], Hm[1, 3]], [Hm[3, 1], Hm[3, 3]]])
        S = Htt - Htz * mp.inverse(Hzz) * Htz.T        # reduced Hessian of F
        dth = mp.lu_solve(S, -mp.matrix([grad[0], grad[2]]))
        if mp.norm(dth) < STEP_TOL:
            th1, th2 = th1 + dth[0], th2 + dth[1]
            z = inner(th1, th2, z)
            break
        # Step lengths tried in turn: first ~2x the Newton step (for a double
        # root the Newton step is half the error, so this removes all but
        # ~1e-3 of it -- a pure speed-up), then 1, 1/2, 1/4, ...
        for t in [2 * (1 - mp.mpf("1e-3"))] + [mp.mpf(2) ** -k for k in range(60)]:
            n1, n2 = th1 + t * dth[0], th2 + t * dth[1]
            if feasible(n1, n2):
                zn = inner(n1, n2, z)
                if length_ghess([n1, zn[0], n2, zn[1]], a_m, b_m, R_m, MpOps)[0] <= L + mp.mpf("1e-45"):
                    break
        else:
            raise RuntimeError("no admissible descent step (iter %d)" % it)
        th1, th2, z = n1, n2, zn
    else:
        raise RuntimeError("mp Newton did not converge")
    q = [th1, z[0], th2, z[1]]
    L, grad, Hm, h = length_ghess(q, a_m, b_m, R_m, MpOps)
    gmax = max(abs(v) for v in grad)
    if gmax > mp.mpf("1e-36"):
        raise RuntimeError("gradient not zero: %s" % gmax)
    stats["mp_grad"] = max(stats["mp_grad"], float(gmax))
    stats["newton_iters"] = max(stats["newton_iters"], it + 1)
    D = q[2] - q[0]
    if way * D <= 0:
        raise RuntimeError("optimum went the wrong way round")

    # tangency: straight pieces perpendicular to the surface normal
    for th, z, p in ((q[0], q[1], a_m), (q[2], q[3], b_m)):
        nrm = [mp.cos(th), mp.sin(th), 0]
        d = [R_m * nrm[0] - p[0], R_m * nrm[1] - p[1], z - p[2]]
        tang = abs(dot(d, nrm)) / mp.sqrt(dot(d, d))
        stats["tangency"] = max(stats["tangency"], float(tang))
        if tang > mp.mpf("1e-16"):
            raise RuntimeError("segment not tangent")

    # Constrained minimality (the Hessian is singular, so test directly):
    # random ADMISSIBLE perturbations -- tangent points moved back into the
    # arcs visible from A resp. B, axial coordinates anywhere -- must all
    # lengthen the path.
    for k in range(8):
        for eps in (mp.mpf("1e-3"), mp.mpf("1e-6")):
            r = PERTURB_RNG.uniform(0.1, 1.0, 4)
            sg = PERTURB_RNG.choice([-1.0, 1.0], 2)
            p = [q[0] - way * eps * r[0], q[1] + sg[0] * eps * R_m * r[1],
                 q[2] + way * eps * r[2], q[3] + sg[1] * eps * R_m * r[3]]
            dL = length_ghess(p, a_m, b_m, R_m, MpOps)[0] - L
            if dL <= 0:
                raise RuntimeError("admissible perturbation shortens the path")
            stats["min_rise"] = min(stats["min_rise"], float(dL))
    return {"L": L, "q": q, "arc": h, "angle": abs(D)}


def solve_case(radius, center, axis, a, b, stats):
    # float64 copies (scipy stage) and exact mp copies (polish)
    fr_f = frame(axis, FloatOps)
    a_f, b_f = to_local(a, center, fr_f), to_local(b, center, fr_f)
    cm, am, bm = [[mp.mpf(v) for v in p] for p in (center, a, b)]
    fr_m = frame([mp.mpf(v) for v in axis], MpOps)
    a_m, b_m = to_local(am, cm, fr_m), to_local(bm, cm, fr_m)
    R_m = mp.mpf(radius)

    clear = straight_clearance(a_m, b_m, MpOps)
    if clear >= R_m:
        L = mp.sqrt(dot(sub(bm, am), sub(bm, am)))
        return {"wraps": False, "length": float(L), "arc_length": 0.0, "wrap_angle": 0.0,
                "t1": None, "t2": None, "other_side_length": None}, clear / R_m

    sols = [solve_way(a_f, b_f, radius, a_m, b_m, R_m, w, stats) for w in (+1, -1)]
    sols.sort(key=lambda s: s["L"])
    best, other = sols
    q = best["q"]
    t1 = to_world([R_m * mp.cos(q[0]), R_m * mp.sin(q[0]), q[1]], cm, fr_m)
    t2 = to_world([R_m * mp.cos(q[2]), R_m * mp.sin(q[2]), q[3]], cm, fr_m)
    return {"wraps": True, "length": float(best["L"]), "arc_length": float(best["arc"]),
            "wrap_angle": float(best["angle"]), "t1": [float(v) for v in t1],
            "t2": [float(v) for v in t2], "other_side_length": float(other["L"])}, clear / R_m


def closed_form(radius, center, axis, a, b):
    """Float64 unrolling formula, for the cross-check only.  Returns
    (shorter, longer) wrap lengths and the arc length of the shorter."""
    u = np.asarray(axis) / np.linalg.norm(axis)
    da, db = np.asarray(a) - center, np.asarray(b) - center
    ap, bp = da - np.dot(da, u) * u, db - np.dot(db, u) * u
    ra, rb = np.linalg.norm(ap), np.linalg.norm(bp)
    gam = math.atan2(np.linalg.norm(np.cross(ap, bp)), np.dot(ap, bp))
    dz = np.dot(db - da, u)
    base = math.sqrt(ra * ra - radius ** 2) + math.sqrt(rb * rb - radius ** 2)
    al, be = math.acos(radius / ra), math.acos(radius / rb)
    lp = base + radius * (gam - al - be)
    short = math.hypot(lp, dz)
    long_ = math.hypot(base + radius * (2 * math.pi - gam - al - be), dz)
    arc = radius * (gam - al - be) * short / lp     # arc share of the unrolled line
    return short, long_, arc


# --------------------------------------------------------------------------
# Case generation
# --------------------------------------------------------------------------
rng = np.random.default_rng(SEED)


def rand_unit():
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def gen_basis(u):
    # generation frame independent of the solver's frame (random orientation)
    v = rand_unit()
    e1 = v - np.dot(v, u) * u
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(u, e1)


def place(center, u, e1, e2, r, phi, z):
    return center + z * u + r * (math.cos(phi) * e1 + math.sin(phi) * e2)


def clearance_f(center, u, a, b):
    fr = frame(list(u), FloatOps)
    return straight_clearance(to_local(list(a), list(center), fr),
                              to_local(list(b), list(center), fr), FloatOps)


def gen_random(u=None, want_wrap=None):
    """Random case; rejection-sample until wrap/straight matches want_wrap."""
    radius = rng.uniform(0.01, 0.06)
    center = rng.uniform(-0.05, 0.05, 3)
    u = rand_unit() if u is None else np.asarray(u, dtype=float)
    e1, e2 = gen_basis(u)
    while True:
        a = place(center, u, e1, e2, rng.uniform(1.05 * radius, 0.3), rng.uniform(-math.pi, math.pi),
                  rng.uniform(-0.1, 0.1))
        b = place(center, u, e1, e2, rng.uniform(1.05 * radius, 0.3), rng.uniform(-math.pi, math.pi),
                  rng.uniform(-0.1, 0.1))
        wraps = clearance_f(center, u, a, b) < radius
        # keep away from accidental grazing in the plain random cases
        if abs(clearance_f(center, u, a, b) / radius - 1) < 1e-6:
            continue
        if want_wrap is None or wraps == want_wrap:
            return radius, center, u, a, b


def gen_grazing(wrap):
    """Straight segment passes the axis at d = R (1 -+ eps)."""
    radius = rng.uniform(0.01, 0.06)
    center = rng.uniform(-0.05, 0.05, 3)
    u = rand_unit()
    e1, e2 = gen_basis(u)
    eps = 10 ** rng.uniform(-6, -3)
    d = radius * (1 - eps if wrap else 1 + eps)
    psi = rng.uniform(-math.pi, math.pi)
    foot, tdir = d * np.array([math.cos(psi), math.sin(psi)]), np.array([-math.sin(psi), math.cos(psi)])
    pts = []
    for sgn in (-1, 1):
        r = rng.uniform(1.05 * radius, 0.3)
        p2 = foot + sgn * math.sqrt(r * r - d * d) * tdir
        pts.append(center + rng.uniform(-0.1, 0.1) * u + p2[0] * e1 + p2[1] * e2)
    return radius, center, u, pts[0], pts[1]


def gen_planar(want_wrap):
    radius = rng.uniform(0.01, 0.06)
    center = rng.uniform(-0.05, 0.05, 3)
    u = rand_unit()
    e1, e2 = gen_basis(u)
    z = rng.uniform(-0.1, 0.1)
    while True:
        a = place(center, u, e1, e2, rng.uniform(1.05 * radius, 0.3), rng.uniform(-math.pi, math.pi), z)
        b = place(center, u, e1, e2, rng.uniform(1.05 * radius, 0.3), rng.uniform(-math.pi, math.pi), z)
        if (clearance_f(center, u, a, b) < radius) == want_wrap:
            return radius, center, u, a, b


def gen_tie():
    """B almost opposite A in the cross-section: phi_b = phi_a + pi + delta."""
    radius = rng.uniform(0.01, 0.06)
    center = rng.uniform(-0.05, 0.05, 3)
    u = rand_unit()
    e1, e2 = gen_basis(u)
    delta = rng.choice([-1, 1]) * 10 ** rng.uniform(-7, -2)
    phi = rng.uniform(-math.pi, math.pi)
    a = place(center, u, e1, e2, rng.uniform(1.05 * radius, 0.3), phi, rng.uniform(-0.1, 0.1))
    b = place(center, u, e1, e2, rng.uniform(1.05 * radius, 0.3), phi + math.pi + delta, rng.uniform(-0.1, 0.1))
    return radius, center, u, a, b


def build_cases():
    cases = []
    for _ in range(250):
        cases.append(("random",) + gen_random(want_wrap=bool(rng.random() < 0.7)))
    for i in range(21):
        u = np.zeros(3)
        u[i % 3] = 1.0 if (i // 3) % 2 == 0 else -1.0
        cases.append(("axis_aligned",) + gen_random(u=u, want_wrap=bool(rng.random() < 0.7)))
    for i in range(20):
        cases.append(("grazing",) + gen_grazing(wrap=(i % 2 == 0)))
    for i in range(10):
        cases.append(("planar",) + gen_planar(want_wrap=(i % 4 != 3)))
    for _ in range(10):
        cases.append(("tie",) + gen_tie())
    return cases


def main():
    t0 = time.time()
    stats = {"scipy_grad": 0.0, "mp_grad": 0.0, "tangency": 0.0, "newton_iters": 0, "scipy_iters": 0,
             "min_rise": float("inf")}
    out, cf_err, cf_err_other, cf_err_arc, tie_gap = [], 0.0, 0.0, 0.0, []
    surf_err, sum_err = 0.0, 0.0
    graze = []
    for kind, radius, center, u, a, b in build_cases():
        radius, center, u, a, b = float(radius), [float(v) for v in center], \
            [float(v) for v in u], [float(v) for v in a], [float(v) for v in b]
        rec, clear_ratio = solve_case(radius, center, u, a, b, stats)
        if kind == "grazing":
            graze.append(float(clear_ratio) - 1)
        if rec["wraps"]:
            short, long_, arc = closed_form(radius, np.array(center), u, a, b)
            cf_err = max(cf_err, abs(rec["length"] - short))
            cf_err_arc = max(cf_err_arc, abs(rec["arc_length"] - arc))
            # consistency of the written (rounded) record, in float64
            uu = np.asarray(u) / np.linalg.norm(u)
            for t in (rec["t1"], rec["t2"]):
                d = np.asarray(t) - center
                surf_err = max(surf_err, abs(np.linalg.norm(d - np.dot(d, uu) * uu) - radius))
            pieces = (np.linalg.norm(np.subtract(rec["t1"], a)) + rec["arc_length"]
                      + np.linalg.norm(np.subtract(b, rec["t2"])))
            sum_err = max(sum_err, abs(pieces - rec["length"]))
            cf_err_other = max(cf_err_other, abs(rec["other_side_length"] - long_))
            if kind == "tie":
                tie_gap.append(rec["other_side_length"] - rec["length"])
        out.append(dict(radius=radius, center=center, axis=u, a=a, b=b, **rec, kind=kind))

    os.makedirs(os.path.dirname(OUT), exist_ok=True)
    doc = {"generator": "tests/reference/cylinder_shortest_path.py",
           "method": "numerical minimisation of |T1-A| + helix(T1,T2) + |B-T2| over tangent-point "
                     "cylinder coordinates (th1,z1,th2,z2) with T visible from A/B, both ways round: "
                     "scipy SLSQP, then 50-digit mpmath Newton polish (gradient ~ 0, tangency, "
                     "admissible perturbations checked); straight segment if its axis clearance >= R",
           "cases": out}
    with open(OUT, "w") as fh:
        # json.dump writes floats with repr (shortest round-trip = full precision)
        json.dump(doc, fh, indent=1)
        fh.write("\n")

    n_wrap = sum(c["wraps"] for c in out)
    kinds = {}
    for c in out:
        kinds.setdefault(c["kind"], [0, 0])[c["wraps"]] += 1
    print("wrote %s: %d cases, %d wrap, %d straight" % (OUT, len(out), n_wrap, len(out) - n_wrap))
    for k, (ns, nw) in kinds.items():
        print("  %-13s %3d wrap %3d straight" % (k, nw, ns))
    print("max |grad| after SLSQP      : %.3e  (max %d iterations)" % (
        stats["scipy_grad"], stats["scipy_iters"]))
    print("max |grad| after mp polish  : %.3e" % stats["mp_grad"])
    print("max tangency |unit(A-T).n|  : %.3e" % stats["tangency"])
    print("max mp Newton iterations    : %d" % stats["newton_iters"])
    print("min L rise, admissible perturbation: %.3e (must be > 0)" % stats["min_rise"])
    print("grazing clearance/R - 1     : [%.3e, %.3e] (wrap) / [%.3e, %.3e] (straight)" % (
        min(g for g in graze if g < 0), max(g for g in graze if g < 0),
        min(g for g in graze if g > 0), max(g for g in graze if g > 0)))
    print("tie: other_side - length    : min %.3e  max %.3e" % (min(tie_gap), max(tie_gap)))
    print("written record: max |dist(T, axis) - R| = %.3e, max |pieces - length| = %.3e" % (
        surf_err, sum_err))
    print("closed-form check (not the reference): max |num - cf| = %.3e (shorter way), "
          "%.3e (other way), %.3e (arc length)" % (cf_err, cf_err_other, cf_err_arc))
    print("elapsed %.1f s" % (time.time() - t0))
    return 0


if __name__ == "__main__":
    sys.exit(main())
