"""Peer benchmark over the model zoo: one rhs evaluation of every model in
examples/models, sinew's generated C against SymPy 1.14 and CasADi.

What it measures
----------------
For every model examples/models/<m>.rs, the run time of one evaluation of
xdot = [qd; M(q)^-1 f(q, qd, z, u); zdot(q, qd, z, u)] at x = [q; qd; z],
inputs u and parameters p, in C code from

  * sinew     `sinew emit examples/models/<m>.rs --lang c`:
                void <m>_prepare(const double *p, double *c);
                int  <m>_rhs(double t, const double *x, const double *u,
                             const double *c, double *xdot);
              timed two ways: "prepare hoisted" (prepare once per parameter
              set, rhs per evaluation) and "prepare on every call" (prepare
              + rhs per evaluation).
  * SymPy     the same model written with sympy.physics.mechanics /
              biomechanics (LagrangesMethod, or KanesMethod for the muscle
              model; no simplify), M and f in plain symbols; sympy.cse over
              the upper triangle of M, f and zdot together; C99CodePrinter;
              M qdd = f solved by an unrolled LDL^T for that n written by this
              script as C text (one reciprocal per pivot but the last,
              structurally zero entries of M skipped; no Cramer's rule, no
              loop).  void sympy_<m>_rhs(const double *x, const double *u,
              const double *p, double *xdot).
  * CasADi    the SymPy M, f and zdot translated node by node into SX (a
              small sympy -> casadi translator over the expression tree; one
              SX node per distinct SymPy subexpression, so the SX graph shares
              what the SymPy tree repeats; Piecewise -> if_else), M mirrored
              from its upper triangle, xdot = [qd; casadi.solve(M, f); zdot]
              (symbolic SX solve), Function (x, u, p) -> xdot, C from
              CodeGenerator; twice: default Function options, and the
              Function option cse=True (CasADi 3.8's CodeGenerator itself
              rejects a 'cse' option, so cse is the Function's).
The SymPy and CasADi functions take p as an argument and have no
parameter-only part they could hoist: their time per call is the same in both
columns, and "prepare on every call" only changes sinew's side.

Where the SymPy models come from: sphere_muscle, double_pendulum,
cylinder_muscle, rigid_body_3d, kitchen_sink and spring are the builders of
tests/reference/sympy_reference.py (imported, not copied); driven_pendulum,
elbow_muscles, elbow_wrap and sphere_muscle_wrapped are written below.  The
wrapped paths (true tangent points, contact switching, a prescribed side for
the cylinders) have no SymPy class (WrappingSphere / WrappingCylinder only give
geodesics between points on the surface), so they are written in closed form
with Piecewise, the way examples/models describe them: straight while the
segment misses the obstacle, else tangent + arc + tangent, the arc angle
measured from the side vector for a cylinder with a side.  The extensor of
elbow_muscles is MusculotendonDeGroote2016 on such a pathway (a PathwayBase
subclass); its generalized force force * dL/dq is applied as a torque on the
forearm.  Every model's coordinate, state, input and parameter names (and
order) and parameter defaults are checked against sinew's manifest before
anything is generated.

Method
------
Every translation unit (the harness, each sinew model, each SymPy and CasADi
function) is compiled by its own gcc call with the same flags, once with -O3
and once with -O3 -march=native (gcc's default C dialect, so FMA contraction
is allowed under -march=native for every variant alike), and linked into one
harness per flag set (no LTO: every timed function is an external symbol, the
call overhead is the same for all).  Per model a ring of 1024 inputs:
deterministic random states (splitmix64 in the harness) near the model's
initial state from sinew's manifest (q0 +- 0.5, qd0 +- 1,
z0 +- 0.1 (1 + |z0|); RING_OVERRIDES and RING_EQUILIBRATE say where and why a
model differs), parameters and inputs at their defaults; candidates where
sinew's rhs returns nonzero are dropped (the counts are printed).  Per variant a
warm-up and a calibration to about --seconds per round; then --reps rounds;
in a round each harness runs every variant of every model once, the variants
of a model back to back in an order rotated every round, and the rounds of the
two flag sets alternate.  Reported: median ns per evaluation over the rounds;
the ratio best peer / sinew is formed per round (best peer = the fastest peer
variant of that round) and its median (min..max) over the rounds reported.
The outputs are summed into a checksum so that no work can be dropped.

Correctness first: before timing, in each build, every variant's xdot on the
whole ring is compared with sinew's: max over the ring and the components of
|a - b| / max(|a|, |b|, 1e-12 max_j |b_j|) must be <= 1e-9 (the small floor
only matters for components that are zero up to rounding).  A variant that
fails is reported as FAIL with its difference and is not timed.

Operation counts are rhs_bench.py's counter on the C text (binary +/-, *, /,
sqrt, transcendental calls; pow(x, n) with integer n as n - 1 multiplications;
sinew's inlined sin/cos kernel as the libm calls it replaces; recursing into
functions of the same file; literal-only operations skipped), before gcc's own
folding.  "ops" = add/sub + mul + div + sqrt + transc; unary minus, ternary
selects (?:) and comparisons are listed apart.  sinew's "prep" is its prepare
function's count.

Goals (as the issue states them; this script reports, it tunes nothing): best
peer / sinew >= 1.5x on every model and >= 2.5x geometric mean with prepare
hoisted; >= 1.3x on every model with prepare on every call.

How to run (from the repository root)
-------------------------------------
    python3 tests/peers/zoo_bench.py [--reps 5] [--seconds 0.25]
        [--models a,b] [--sinew PATH-TO-BINARY]

--sinew defaults to $SINEW, else target/release/sinew (build it first with
`cargo build --release --bin sinew`).  Requirements: Python 3, gcc,
`pip install sympy==1.14.0 casadi` (objdump optional: the libm calls left in
the binaries are listed when it is there).  Build artefacts go to
target/peers/zoo/ (gcc runs under nice -n 5, the timing does not); the tables
are printed and written to tests/peers/zoo_bench_results.txt, or with
--models to target/peers/zoo/zoo_bench_results_subset.txt.  The exit status
is 1 if a variant failed its check.  With --reps 7 --seconds 0.25 about five
minutes on two cores.
"""

import argparse
import collections
import concurrent.futures
import datetime
import json
import math
import os
import platform
import re
import statistics
import subprocess
import sys
import time

sys.dont_write_bytecode = True
sys.setrecursionlimit(100000)

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import rhs_bench as rb  # noqa: E402  (operation counter, objdump calls, cpu name)

ROOT = rb.ROOT
MODELS_DIR = os.path.join(ROOT, "examples", "models")
REFERENCE_DIR = os.path.join(ROOT, "tests", "reference")
BUILD = os.path.join(ROOT, "target", "peers", "zoo")
RESULTS = os.path.join(HERE, "zoo_bench_results.txt")
CC = rb.CC
FLAG_SETS = [("-O3", ["-O3"]), ("-O3 -march=native", ["-O3", "-march=native"])]
RING = 1024
NCAND = 4096        # candidate states per model, of which the first RING valid ones form the ring
TOL = 1e-9
FLOOR = 1e-12
SEED = 20260501
GOAL_HOISTED, GOAL_GEOMEAN, GOAL_PER_CALL = 1.5, 2.5, 1.3
PEERS = ["sympy", "casadi", "casadi_cse"]
SINEW_VARIANTS = ["sinew", "sinew_pc"]
VARIANTS = SINEW_VARIANTS + PEERS

# Ring spreads that differ from the default (q0 +- 0.5, qd0 +- 1,
# z0 +- 0.1 (1 + |z0|)): name -> (lo, hi) absolute range.
RING_OVERRIDES = {
    "elbow_muscles": {"a_flexor": (0.05, 0.5), "a_extensor": (0.05, 0.5)},
    "driven_pendulum": {"tau": (-0.5, 0.5)},
}
# Components set to their equilibrium: name -> (bracket lo, bracket hi,
# jitter).  The flexor's elastic tendon is so stiff that a fiber length drawn
# at random is far from equilibrium (l_M_tilde' up to 1e260, the inverse
# force-velocity sinh near overflow): per candidate, l_M_tilde is found by
# bisection on sinew's own l_M_tilde' = 0 at the drawn angle, speed and
# activations, then moved by a uniform jitter in +-0.001 (|l_M_tilde'| up
# to ~10 optimal lengths per second).
RING_EQUILIBRATE = {
    "elbow_muscles": {"l_M_tilde_flexor": (0.5, 1.5, 0.001)},
}


# --------------------------------------------------------------------------
# SymPy models
# --------------------------------------------------------------------------

def _sympy():
    import sympy as sp
    return sp


# What a reader of the tables should know about a peer model.
PEER_NOTES = {
    "cylinder_muscle": "SymPy's WrappingCylinder.geodesic_length gives sqrt(h^2 + (r alpha)^2) "
                       "with the coordinate alpha itself as the angle (valid for alpha in "
                       "(0, 2 pi), as on the ring); sinew's geodesic recovers the angle as "
                       "atan2(sin alpha, cos alpha) mod 2 pi, a libm atan2 per call",
}


def reference_builder(name):
    """A builder of tests/reference/sympy_reference.py, adapted."""
    def build():
        sys.path.insert(0, REFERENCE_DIR)
        import sympy_reference as sr
        m = getattr(sr, name)()
        return dict(coords=m["coords"], coord_names=m["coord_names"],
                    params=list(m["params"]), param_names=list(m["param_names"]),
                    defaults=list(m["defaults"]), M=m["M"], f=m["f"],
                    states=[], state_names=[], zdot=[], inputs=[], input_names=[],
                    source="tests/reference/sympy_reference.py:%s()" % name)
    return build


def sphere_wrap_length(a, b, R):
    """Shortest path between the ends of a and b (vectors from the sphere's
    centre) that does not enter the sphere of radius R: straight while the
    segment misses it, else tangent + great-circle arc + tangent."""
    sp = _sympy()
    aa, bb = a.dot(a), b.dot(b)
    la, lb = sp.sqrt(aa - R ** 2), sp.sqrt(bb - R ** 2)
    gamma = sp.atan2(a.cross(b).magnitude(), a.dot(b))   # angle between a and b
    w = gamma - sp.atan2(la, R) - sp.atan2(lb, R)         # the arc's angle
    straight = (b - a).magnitude()
    return sp.Piecewise((la + lb + R * w, (aa - R ** 2 > 0) & (bb - R ** 2 > 0) & (w > 0)),
                        (straight, True))


def cylinder_wrap_length(a, b, r, axis, side):
    """The same over a cylinder of radius r about the unit vector axis through
    the centre, passing on the side the vector `side` points to: angles in
    the cross-section measured from `side`, the arc never crosses -side."""
    sp = _sympy()
    za, zb = a.dot(axis), b.dot(axis)
    aa, bb = a.dot(a) - za ** 2, b.dot(b) - zb ** 2       # squared distances from the axis
    la, lb = sp.sqrt(aa - r ** 2), sp.sqrt(bb - r ** 2)

    def psi(x, zx):
        return sp.atan2(side.cross(x).dot(axis), side.dot(x) - side.dot(axis) * zx)

    w = sp.Abs(psi(b, zb) - psi(a, za)) - sp.atan2(la, r) - sp.atan2(lb, r)
    l_perp = la + lb + r * w
    dz = sp.simplify(zb - za)
    wrapped = l_perp if dz == 0 else sp.sqrt(l_perp ** 2 + dz ** 2)
    straight = (b - a).magnitude()
    return sp.Piecewise((wrapped, (aa - r ** 2 > 0) & (bb - r ** 2 > 0) & (w > 0)),
                        (straight, True))


def build_driven_pendulum():
    sp = _sympy()
    from sympy.physics.mechanics import (LagrangesMethod, Lagrangian, Particle, Point,
                                         ReferenceFrame, dynamicsymbols)
    theta = dynamicsymbols("theta", real=True)
    names = ["T_m", "m", "l", "g", "c"]
    defaults = [0.05, 1.5, 0.4, 9.81, 0.02]
    T_m, m, l, g, c = params = sp.symbols(names, real=True)
    tau = sp.Symbol("tau", real=True)
    command = sp.Symbol("command", real=True)
    N = ReferenceFrame("N")
    A = N.orientnew("A", "Axis", (theta, N.z))
    O = Point("O")
    O.set_vel(N, 0)
    P = O.locatenew("P", -l * A.y)
    P.set_vel(N, P.pos_from(O).dt(N))
    part = Particle("part", P, m)
    part.potential_energy = m * g * P.pos_from(O).dot(N.y)
    lm = LagrangesMethod(Lagrangian(N, part), [theta],
                         forcelist=[(A, (tau - c * theta.diff()) * N.z)], frame=N)
    lm.form_lagranges_equations()
    return dict(coords=[theta], coord_names=["theta"], params=list(params),
                param_names=names, defaults=defaults, M=lm.mass_matrix, f=lm.forcing,
                states=[tau], state_names=["tau"], zdot=[(command - tau) / T_m],
                inputs=[command], input_names=["command"], source="zoo_bench.py")


def build_sphere_muscle_wrapped():
    sp = _sympy()
    from sympy.physics.mechanics import (LagrangesMethod, Lagrangian, Particle, Point,
                                         ReferenceFrame, dynamicsymbols)
    theta, phi = dynamicsymbols("theta phi", real=True)
    names = ["R", "rho", "m", "k", "L0", "Ax", "Ay", "Az", "Bx", "By", "Bz"]
    defaults = [1.0, 1.1, 1.0, 20.0, 3.0, 2.0, 0.5, 1.0, -1.5, 1.5, -1.0]
    R, rho, m, k, L0, Ax, Ay, Az, Bx, By, Bz = params = sp.symbols(names, real=True)
    N = ReferenceFrame("N")
    O = Point("O")
    O.set_vel(N, 0)
    p = (rho * sp.sin(theta) * sp.cos(phi) * N.x + rho * sp.sin(theta) * sp.sin(phi) * N.y
         + rho * sp.cos(theta) * N.z)
    P = O.locatenew("P", p)
    P.set_vel(N, p.dt(N))
    a = Ax * N.x + Ay * N.y + Az * N.z
    b = Bx * N.x + By * N.y + Bz * N.z
    L = sphere_wrap_length(a, p, R) + sphere_wrap_length(p, b, R)
    part = Particle("part", P, m)
    part.potential_energy = k / 2 * (L - L0) ** 2
    lm = LagrangesMethod(Lagrangian(N, part), [theta, phi])
    lm.form_lagranges_equations()
    return dict(coords=[theta, phi], coord_names=["theta", "phi"], params=list(params),
                param_names=names, defaults=defaults, M=lm.mass_matrix, f=lm.forcing,
                states=[], state_names=[], zdot=[], inputs=[], input_names=[],
                source="zoo_bench.py")


def build_elbow_wrap():
    sp = _sympy()
    from sympy.physics.mechanics import (LagrangesMethod, Point, ReferenceFrame, RigidBody,
                                         dynamicsymbols, inertia)
    Fl = sp.Float
    sh, el = dynamicsymbols("shoulder elbow", real=True)
    names = ["g", "l_upper", "l_fore", "m_upper", "m_fore", "r_head", "r_elbow",
             "F_flexor", "k_ext", "L0_ext", "c_joint"]
    defaults = [9.81, 0.30, 0.25, 2.0, 1.2, 0.025, 0.02, 40.0, 2000.0, 0.26, 0.5]
    (g, l_upper, l_fore, m_upper, m_fore, r_head, r_elbow, F_flexor, k_ext, L0_ext,
     c_joint) = params = sp.symbols(names, real=True)
    N = ReferenceFrame("N")
    U = N.orientnew("U", "Axis", (sh, N.z))
    F = U.orientnew("F", "Axis", (el, U.z))
    S = Point("S")
    S.set_vel(N, 0)
    E = S.locatenew("E", -l_upper * U.y)
    Gu = S.locatenew("Gu", -l_upper / 2 * U.y)
    Gf = E.locatenew("Gf", -l_fore / 2 * F.y)
    for pt in (E, Gu, Gf):
        pt.set_vel(N, pt.pos_from(S).dt(N))
    upper = RigidBody("upper", Gu, U, m_upper,
                      (inertia(U, m_upper * l_upper ** 2 / 12, Fl(0.0001),
                               m_upper * l_upper ** 2 / 12), Gu))
    fore = RigidBody("fore", Gf, F, m_fore,
                     (inertia(F, m_fore * l_fore ** 2 / 12, Fl(0.0001),
                              m_fore * l_fore ** 2 / 12), Gf))
    # Flexor: origin -> over the humeral head (sphere at S) -> via point on
    # the upper arm -> round the front (side U.x) of the elbow cylinder
    # (centre E, axis U.z) -> insertion on the forearm.  Positions relative
    # to the obstacle's centre.
    origin_f = Fl(0.01) * N.x + Fl(0.035) * N.y                        # from S
    via_f = Fl(0.025) * U.x - Fl(0.12) * U.y                           # from S
    via_f_e = via_f + l_upper * U.y                                    # from E
    insertion_f = Fl(0.015) * F.x - Fl(0.05) * F.y                     # from E
    L_flex = (sphere_wrap_length(origin_f, via_f, r_head)
              + cylinder_wrap_length(via_f_e, insertion_f, r_elbow, U.z, U.x))
    # Extensor: back of the upper arm round the back (side -U.x) of the elbow.
    origin_e = -Fl(0.02) * U.x + (l_upper - Fl(0.08)) * U.y            # from E
    olecranon = -Fl(0.02) * F.x + Fl(0.01) * F.y                       # from E
    L_ext = cylinder_wrap_length(origin_e, olecranon, r_elbow, U.z, -U.x)
    V = (m_upper * g * Gu.pos_from(S).dot(N.y) + m_fore * g * Gf.pos_from(S).dot(N.y)
         + F_flexor * L_flex                     # path_force: constant tension F_flexor
         + k_ext / 2 * (L_ext - L0_ext) ** 2)    # linear_spring
    T = upper.kinetic_energy(N) + fore.kinetic_energy(N)
    lm = LagrangesMethod(T - V, [sh, el])
    lm.form_lagranges_equations()
    f = lm.forcing + sp.Matrix([-c_joint * sh.diff(), -c_joint * el.diff()])
    return dict(coords=[sh, el], coord_names=["shoulder", "elbow"], params=list(params),
                param_names=names, defaults=defaults, M=lm.mass_matrix, f=f,
                states=[], state_names=[], zdot=[], inputs=[], input_names=[],
                source="zoo_bench.py")


def build_elbow_muscles():
    """examples/models/elbow_muscles.rs: tests/peers/muscle_bench.py's SymPy
    model with g, m_fore, l_fore, c_joint as parameters and the extensor on
    the wrapped pathway round the elbow's cylinder (radius r_elbow, side -N.x)."""
    sp = _sympy()
    from sympy.physics.biomechanics import (FirstOrderActivationDeGroote2016,
                                            MusculotendonDeGroote2016,
                                            MusculotendonFormulation)
    from sympy.physics.mechanics import (KanesMethod, LinearPathway, PathwayBase, Point,
                                         ReferenceFrame, RigidBody, dynamicsymbols, inertia)
    Fl = sp.Float
    t = dynamicsymbols._t

    class WrappedPathway(PathwayBase):
        """A pathway given by its closed-form length (the loads are applied
        by the caller as a generalized force)."""

        def __init__(self, origin, insertion, length):
            super().__init__(origin, insertion)
            self._length = length

        @property
        def length(self):
            return self._length

        @property
        def extension_velocity(self):
            return self._length.diff(t)

        def to_loads(self, force):
            raise NotImplementedError("applied as a generalized force")

    q = dynamicsymbols("elbow", real=True)
    u = dynamicsymbols("elbow_u", real=True)
    names = ["g", "m_fore", "l_fore", "c_joint", "r_elbow"]
    defaults = [9.81, 1.5, 0.30, 0.05, 0.015]
    g, m, l, c, r_elbow = params = sp.symbols(names, real=True)
    N = ReferenceFrame("N")
    E = Point("E")
    E.set_vel(N, 0)
    F = ReferenceFrame("F")
    F.orient_axis(N, N.z, q)
    F.set_ang_vel(N, u * N.z)
    G = E.locatenew("G", -l / 2 * F.y)
    G.v2pt_theory(E, N, F)
    forearm = RigidBody("forearm", G, F, m, (inertia(F, m * l ** 2 / 12, Fl(0.0005),
                                                     m * l ** 2 / 12), G))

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
    L_ext = cylinder_wrap_length(extensor_origin.pos_from(E), olecranon.pos_from(E),
                                 r_elbow, N.z, -N.x)
    flexor = MusculotendonDeGroote2016.with_defaults(
        "flexor", LinearPathway(flexor_origin, flexor_insertion),
        FirstOrderActivationDeGroote2016.with_defaults("flexor"),
        musculotendon_dynamics=MusculotendonFormulation.FIBER_LENGTH_EXPLICIT,
        tendon_slack_length=Fl(0.17), peak_isometric_force=Fl(200.0),
        optimal_fiber_length=Fl(0.12))
    extensor = MusculotendonDeGroote2016.with_defaults(
        "extensor", WrappedPathway(extensor_origin, olecranon, L_ext),
        FirstOrderActivationDeGroote2016.with_defaults("extensor"),
        musculotendon_dynamics=MusculotendonFormulation.RIGID_TENDON,
        tendon_slack_length=Fl(0.17), peak_isometric_force=Fl(400.0),
        optimal_fiber_length=Fl(0.09))
    # A pathway force P (positive pushes the ends apart) does P dL/dq of
    # generalized work: a torque about N.z on the forearm.
    Q_ext = extensor.force * L_ext.diff(q)
    loads = [(G, -m * g * N.y), (F, -c * u * N.z), (F, Q_ext * N.z)]
    loads += list(flexor.to_loads())
    kane = KanesMethod(N, q_ind=[q], u_ind=[u], kd_eqs=[q.diff() - u])
    kane.kanes_equations([forearm], loads)
    assert not flexor.constants and not extensor.constants
    sub_u = {u: q.diff()}
    M = kane.mass_matrix.xreplace(sub_u)
    f = kane.forcing.xreplace(sub_u)
    states = list(flexor.state_vars) + list(extensor.state_vars)
    inputs = list(flexor.input_vars) + list(extensor.input_vars)
    zdot = [e.xreplace(sub_u) for e in list(flexor.rhs()) + list(extensor.rhs())]
    return dict(coords=[q], coord_names=["elbow"], params=list(params), param_names=names,
                defaults=defaults, M=M, f=f, states=states,
                state_names=[str(s.func) for s in states], zdot=zdot, inputs=inputs,
                input_names=[str(s.func) for s in inputs], source="zoo_bench.py",
                doit=True)


BUILDERS = {
    "spring": reference_builder("spring"),
    "driven_pendulum": build_driven_pendulum,
    "sphere_muscle": reference_builder("sphere_muscle"),
    "double_pendulum": reference_builder("double_pendulum"),
    "cylinder_muscle": reference_builder("cylinder_muscle"),
    "kitchen_sink": reference_builder("kitchen_sink"),
    "rigid_body_3d": reference_builder("rigid_body_3d"),
    "elbow_muscles": build_elbow_muscles,
    "elbow_wrap": build_elbow_wrap,
    "sphere_muscle_wrapped": build_sphere_muscle_wrapped,
}
# Models in examples/models that have no peer, with the reason.
NO_PEER = {}


def plain_model(model):
    """M, f, zdot in plain symbols q_i, qd_i, z_i, u_i and the parameters."""
    sp = _sympy()
    from sympy.physics.mechanics import dynamicsymbols
    t = dynamicsymbols._t
    n = len(model["coords"])
    q = sp.symbols("q_0:%d" % n, real=True)
    qd = sp.symbols("qd_0:%d" % n, real=True)
    z = sp.symbols("z_0:%d" % len(model["states"]), real=True)
    u = sp.symbols("u_0:%d" % len(model["inputs"]), real=True)
    rep_d = {c.diff(t): s for c, s in zip(model["coords"], qd)}
    rep_q = {c: s for c, s in zip(model["coords"], q)}
    rep_q.update(dict(zip(model["states"], z)))
    rep_q.update(dict(zip(model["inputs"], u)))

    def not_time(e):
        return isinstance(e, sp.Derivative) and any(v != t for v in e.variables)

    def plain(e):
        e = sp.sympify(e)
        if model.get("doit"):
            e = e.doit()       # the biomechanics curve functions
        # Abs' derivative leaves Derivative(q(t), q(t)) (= 1) unevaluated.
        e = e.replace(not_time, lambda d: d.doit())
        e = e.xreplace(rep_d).xreplace(rep_q)
        left = e.atoms(sp.Derivative) | {a for a in e.atoms(sp.Function)
                                         if isinstance(a, sp.core.function.AppliedUndef)}
        assert not left, left
        return e

    M = [[plain(model["M"][i, j]) for j in range(n)] for i in range(n)]
    f = [plain(model["f"][i]) for i in range(n)]
    zdot = [plain(e) for e in model["zdot"]]
    free = set(q) | set(qd) | set(z) | set(u) | set(model["params"])
    for e in [x for row in M for x in row] + f + zdot:
        assert e.free_symbols <= free, e.free_symbols - free
    return dict(q=q, qd=qd, z=z, u=u, p=list(model["params"]), M=M, f=f, zdot=zdot)


# --------------------------------------------------------------------------
# SymPy C: cse + C99CodePrinter + unrolled LDL^T
# --------------------------------------------------------------------------

def ldl_solve_c(n, m_entry, f_entry, out):
    """C lines solving M x = f by an unrolled LDL^T (no pivoting).
    m_entry(i, j) for i <= j and f_entry(i) give C expressions, or None for
    a structural zero; out(i) is the C lvalue of x_i."""
    lines = []
    L, E, D, invD = {}, {}, {}, {}

    def m(i, j):
        return m_entry(min(i, j), max(i, j))

    def combine(base, terms):
        """base - sum(a*b for a, b in terms), skipping zeros; None if zero."""
        terms = [(a, b) for a, b in terms if a is not None and b is not None]
        if base is None and not terms:
            return None
        s = base if base is not None else ""
        for a, b in terms:
            s += " - %s*%s" % (a, b) if s else "-%s*%s" % (a, b)
        return s

    if n == 1:
        lines.append("    %s = %s/%s;" % (out(0), f_entry(0), m(0, 0)))
        return lines
    for i in range(n):
        for j in range(i):
            e = combine(m(i, j), [(E.get((i, k)), L.get((j, k))) for k in range(j)])
            if e is None:
                continue
            E[i, j] = "e%d%d" % (i, j)
            lines.append("    const double e%d%d = %s;" % (i, j, e))
            L[i, j] = "l%d%d" % (i, j)
            lines.append("    const double l%d%d = e%d%d*%s;" % (i, j, i, j, invD[j]))
        d = combine(m(i, i), [(E.get((i, k)), L.get((i, k))) for k in range(i)])
        D[i] = "d%d" % i
        lines.append("    const double d%d = %s;" % (i, d))
        if i < n - 1:
            invD[i] = "id%d" % i
            lines.append("    const double id%d = 1.0/d%d;" % (i, i))
    y = {}
    for i in range(n):
        e = combine(f_entry(i), [(L.get((i, k)), y.get(k)) for k in range(i)])
        if e is not None:
            y[i] = "y%d" % i
            lines.append("    const double y%d = %s;" % (i, e))
    xs = {}
    for i in reversed(range(n)):
        if i == n - 1:
            zi = "%s/%s" % (y[i], D[i]) if i in y else None
        else:
            zi = "%s*%s" % (y[i], invD[i]) if i in y else None
        e = combine(zi, [(L.get((k, i)), xs.get(k)) for k in range(i + 1, n)])
        xs[i] = "s%d" % i
        lines.append("    const double s%d = %s;" % (i, e if e is not None else "0.0"))
    for i in range(n):
        lines.append("    %s = s%d;" % (out(i), i))
    return lines


def gen_sympy_c(name, pm, path):
    sp = _sympy()
    from sympy.printing.c import C99CodePrinter
    n, nz = len(pm["q"]), len(pm["z"])
    t0 = time.perf_counter()
    upper = [(i, j) for i in range(n) for j in range(i, n)]
    exprs = [pm["M"][i][j] for i, j in upper] + pm["f"] + pm["zdot"]
    reps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("t"))
    t_cse = time.perf_counter() - t0
    t0 = time.perf_counter()
    names = {}
    for k, s in enumerate(list(pm["q"]) + list(pm["qd"]) + list(pm["z"])):
        names[s] = sp.Symbol("x[%d]" % k)
    for k, s in enumerate(pm["u"]):
        names[s] = sp.Symbol("u[%d]" % k)
    for k, s in enumerate(pm["p"]):
        names[s] = sp.Symbol("p[%d]" % k)
    pr = C99CodePrinter()
    body = []
    for s, e in reps:
        body.append("    const double %s = %s;" % (pr.doprint(s), pr.doprint(e.xreplace(names))))
    m_names, zero_M = {}, []
    for (i, j), e in zip(upper, reduced):
        if e == 0:
            m_names[i, j] = None
            zero_M.append("M%d%d" % (i, j))
        else:
            m_names[i, j] = "M%d%d" % (i, j)
            body.append("    const double M%d%d = %s;" % (i, j, pr.doprint(e.xreplace(names))))
    f_names = {}
    for i, e in enumerate(reduced[len(upper):len(upper) + n]):
        if e == 0:
            f_names[i] = None
        else:
            f_names[i] = "f%d" % i
            body.append("    const double f%d = %s;" % (i, pr.doprint(e.xreplace(names))))
    for i in range(n):
        body.append("    xdot[%d] = x[%d];" % (i, n + i))
    body += ldl_solve_c(n, lambda i, j: m_names[i, j], lambda i: f_names[i] or "0.0",
                        lambda i: "xdot[%d]" % (n + i))
    for k, e in enumerate(reduced[len(upper) + n:]):
        body.append("    xdot[%d] = %s;" % (2 * n + k, pr.doprint(e.xreplace(names))))
    src = ["/* Generated by tests/peers/zoo_bench.py with SymPy %s for %s:" % (sp.__version__, name),
           " * sympy.cse over upper(M), f, zdot -> C99CodePrinter; M qdd = f by an",
           " * unrolled LDL^T (n = %d). */" % n,
           "#include <math.h>",
           "",
           "void sympy_%s_rhs(const double *x, const double *u, const double *p, double *xdot)" % name,
           "{",
           "    (void)u; (void)p;"] + body + ["}", ""]
    with open(path, "w") as fh:
        fh.write("\n".join(src))
    return dict(path=path, cse_s=t_cse, print_s=time.perf_counter() - t0, n_cse=len(reps),
                zero_M=zero_M)


# --------------------------------------------------------------------------
# CasADi: SymPy expressions -> SX, solve, CodeGenerator
# --------------------------------------------------------------------------

def sympy_to_casadi(exprs, symmap):
    """Translate SymPy expressions to SX, one SX node per distinct SymPy
    subexpression."""
    import casadi as ca
    sp = _sympy()
    funcs = {sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.asin: ca.asin,
             sp.acos: ca.acos, sp.atan: ca.atan, sp.exp: ca.exp, sp.log: ca.log,
             sp.sinh: ca.sinh, sp.cosh: ca.cosh, sp.tanh: ca.tanh, sp.asinh: ca.asinh,
             sp.acosh: ca.acosh, sp.atanh: ca.atanh, sp.Abs: ca.fabs, sp.sign: ca.sign}
    rels = {sp.StrictGreaterThan: lambda a, b: a > b, sp.GreaterThan: lambda a, b: a >= b,
            sp.StrictLessThan: lambda a, b: a < b, sp.LessThan: lambda a, b: a <= b}
    memo = {}

    def tr(e):
        hit = memo.get(e)
        if hit is not None:
            return hit
        if e.is_Symbol:
            r = symmap[e]
        elif e is sp.true:
            r = ca.SX(1)
        elif e is sp.false:
            r = ca.SX(0)
        elif e.is_Number or e.is_NumberSymbol:
            r = ca.SX(float(e))
        elif e.is_Add:
            args = [tr(a) for a in e.args]
            r = args[0]
            for a in args[1:]:
                r = r + a
        elif e.is_Mul:
            args = list(e.args)
            neg = args[0] == -1
            if neg:
                args = args[1:]
            r = tr(args[0])
            for a in args[1:]:
                r = r * tr(a)
            if neg:
                r = -r
        elif e.is_Pow:
            b, x = e.args
            if x.is_Integer:
                k = int(x)
                r = tr(b) ** k if k > 0 else 1 / (tr(b) ** (-k)) if k < -1 else 1 / tr(b)
            elif x == sp.Rational(1, 2):
                r = ca.sqrt(tr(b))
            elif x == sp.Rational(-1, 2):
                r = 1 / ca.sqrt(tr(b))
            else:
                r = tr(b) ** tr(x)
        elif isinstance(e, sp.atan2):
            r = ca.atan2(tr(e.args[0]), tr(e.args[1]))
        elif e.func in funcs:
            r = funcs[e.func](tr(e.args[0]))
        elif isinstance(e, sp.Piecewise):
            *head, (last, cond) = e.args
            assert cond is sp.true, e
            r = tr(last)
            for val, c in reversed(head):
                r = ca.if_else(tr(c), tr(val), r)
        elif type(e) in rels:
            r = rels[type(e)](tr(e.lhs), tr(e.rhs))
        elif isinstance(e, sp.And):
            args = [tr(a) for a in e.args]
            r = args[0]
            for a in args[1:]:
                r = ca.logic_and(r, a)
        elif isinstance(e, sp.Or):
            args = [tr(a) for a in e.args]
            r = args[0]
            for a in args[1:]:
                r = ca.logic_or(r, a)
        elif isinstance(e, sp.Not):
            r = ca.logic_not(tr(e.args[0]))
        else:
            raise NotImplementedError("sympy -> casadi: %s (%s)" % (type(e).__name__, e))
        memo[e] = r
        return r

    return [tr(e) for e in exprs]


def gen_casadi_c(name, pm, outdir):
    import casadi as ca
    n, nz, nu, np_ = len(pm["q"]), len(pm["z"]), len(pm["u"]), len(pm["p"])
    t0 = time.perf_counter()
    x = ca.SX.sym("x", 2 * n + nz)
    u = ca.SX.sym("u", nu)
    p = ca.SX.sym("p", np_)
    symmap = {}
    for k, s in enumerate(list(pm["q"]) + list(pm["qd"]) + list(pm["z"])):
        symmap[s] = x[k]
    for k, s in enumerate(pm["u"]):
        symmap[s] = u[k]
    for k, s in enumerate(pm["p"]):
        symmap[s] = p[k]
    upper = [(i, j) for i in range(n) for j in range(i, n)]
    exprs = [pm["M"][i][j] for i, j in upper] + pm["f"] + pm["zdot"]
    sx = sympy_to_casadi(exprs, symmap)
    M = ca.SX(n, n)
    for (i, j), e in zip(upper, sx):
        M[i, j] = e
        M[j, i] = e
    f = ca.vertcat(*sx[len(upper):len(upper) + n])
    parts = [x[n:2 * n], ca.solve(M, f)] + list(sx[len(upper) + n:])
    xdot = ca.vertcat(*parts)
    t_build = time.perf_counter() - t0
    out = []
    for variant, opts in [("casadi", {}), ("casadi_cse", {"cse": True})]:
        fname = "%s_%s" % (variant, name)
        t0 = time.perf_counter()
        F = ca.Function(fname, [x, u, p], [xdot], opts)
        cg = ca.CodeGenerator(fname + ".c", {"with_header": True})
        cg.add(F)
        cg.generate(outdir + os.sep)
        out.append(dict(variant=variant, fname=fname, path=os.path.join(outdir, fname + ".c"),
                        n_instructions=F.n_instructions(), codegen_s=time.perf_counter() - t0))
    return dict(build_s=t_build, variants=out, version=ca.__version__)


# --------------------------------------------------------------------------
# sinew
# --------------------------------------------------------------------------

def run(cmd, **kw):
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw)


def emit_sinew(sinew, name, outdir):
    os.makedirs(outdir, exist_ok=True)
    t0 = time.perf_counter()
    run([sinew, "emit", os.path.join(MODELS_DIR, name + ".rs"), "--lang", "c", "--out", outdir])
    wall = time.perf_counter() - t0
    with open(os.path.join(outdir, name + ".json")) as fh:
        man = json.load(fh)
    with open(os.path.join(outdir, name + ".h")) as fh:
        hdr = fh.read()
    macros = {k: int(v) for k, v in re.findall(r"#define %s_(N[QZXUPCY]) (\d+)" % name.upper(), hdr)}
    sizes = man["sizes"]
    for k in ("NQ", "NZ", "NX", "NU", "NP", "NC"):
        assert macros[k] == sizes[k.lower()], (name, k, macros, sizes)
    assert sizes["nx"] == 2 * sizes["nq"] + sizes["nz"], sizes
    return dict(dir=outdir, c=os.path.join(outdir, name + ".c"), manifest=man, sizes=sizes,
                emit_s=wall)


def check_names(name, sw, model):
    """The SymPy model's names, order and defaults against sinew's manifest;
    the parameters are reordered to sinew's order when only the order differs."""
    man = sw["manifest"]
    want = [c["name"] for c in man["coordinates"]]
    assert model["coord_names"] == want, (name, model["coord_names"], want)
    assert model["state_names"] == [s["name"] for s in man["states"]], (name, model["state_names"])
    assert model["input_names"] == [s["name"] for s in man["inputs"]], (name, model["input_names"])
    pnames = [p["name"] for p in man["parameters"]]
    assert sorted(model["param_names"]) == sorted(pnames), (name, model["param_names"], pnames)
    order = [model["param_names"].index(n) for n in pnames]
    model["params"] = [model["params"][i] for i in order]
    model["defaults"] = [model["defaults"][i] for i in order]
    model["param_names"] = pnames
    for n, a, b in zip(pnames, model["defaults"], (p["default"] for p in man["parameters"])):
        assert abs(a - b) <= 1e-15 * max(1.0, abs(b)), (name, n, a, b)


def ring_equilibrate(name, man):
    """[(index in x, bracket lo, bracket hi, jitter)] of RING_EQUILIBRATE."""
    names = ([c["name"] for c in man["coordinates"]] + [c["name"] + "_dot" for c in man["coordinates"]]
             + [s["name"] for s in man["states"]])
    return [(names.index(k), lo, hi, jit) for k, (lo, hi, jit)
            in RING_EQUILIBRATE.get(name, {}).items()]


def ring_box(name, man):
    """Per component of x = [q; qd; z]: (lo, hi) of the candidate states."""
    over = RING_OVERRIDES.get(name, {})
    box = []
    for c in man["coordinates"]:
        box.append(over.get(c["name"], (c["initial_value"] - 0.5, c["initial_value"] + 0.5)))
    for c in man["coordinates"]:
        box.append(over.get(c["name"] + "_dot", (c["initial_speed"] - 1.0, c["initial_speed"] + 1.0)))
    for s in man["states"]:
        w = 0.1 * (1.0 + abs(s["initial"]))
        box.append(over.get(s["name"], (s["initial"] - w, s["initial"] + w)))
    return box


# --------------------------------------------------------------------------
# Harness
# --------------------------------------------------------------------------

HARNESS_HEAD = r"""
/* Generated by tests/peers/zoo_bench.py -- timing harness for the model zoo. */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
@INCLUDES@

#define RING @RING@
#define NCAND @NCAND@
#define FLOOR @FLOOR@
static volatile double sink;

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double urand(uint64_t *state) { /* splitmix64 -> [0, 1) */
    uint64_t z = (*state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}

typedef double (*run_fn)(long);
typedef int (*ev_fn)(const double *, double *);
struct variant { int model; const char *name; run_fn run; ev_fn ev; };
struct model { const char *name; int nx; const double *ring; int (*setup)(void);
               double (*wraps)(void); const char *wraps_name; const int *drawn; int nvalid; };

/* The loop is the same for every variant: a pass over the ring, xdot summed. */
#define DEFINE_RUN(NAME, NXV, RINGV, SETUP, CALL)                            \
    static double NAME(long passes) {                                        \
        double acc = 0.0, xd[NXV];                                           \
        SETUP;                                                               \
        for (long r = 0; r < passes; r++)                                    \
            for (int i = 0; i < RING; i++) {                                 \
                const double *x = RINGV[i];                                  \
                CALL;                                                        \
                for (int j = 0; j < NXV; j++) acc += xd[j];                  \
            }                                                                \
        return acc;                                                          \
    }
"""

MODEL_BLOCK = r"""
/* ---------------- @m@ ---------------- */
#define @m@_NXV @M@_NX
#define @m@_NCV (@M@_NC > 0 ? @M@_NC : 1)
static const double @m@_p[@M@_NP > 0 ? @M@_NP : 1] = {@P@};
static const double @m@_u[@M@_NU > 0 ? @M@_NU : 1] = {@U@};
static const double @m@_lo[@M@_NX] = {@LO@};
static const double @m@_hi[@M@_NX] = {@HI@};
static double @m@_c[@m@_NCV];
static double @m@_ring[RING][@M@_NX];
static int @m@_drawn;

/* equilibrated components: index, bracket, jitter */
#define @m@_NEQ @NEQ@
static const int @m@_eq_idx[@m@_NEQ + 1] = {@EQI@};
static const double @m@_eq_lo[@m@_NEQ + 1] = {@EQL@};
static const double @m@_eq_hi[@m@_NEQ + 1] = {@EQH@};
static const double @m@_eq_jit[@m@_NEQ + 1] = {@EQJ@};

static int @m@_setup(void) {
    uint64_t st = @SEED@ULL;
    double x[@M@_NX], xd[@M@_NX];
    int n = 0, k;
    @m@_prepare(@m@_p, @m@_c);
    for (k = 0; k < NCAND && n < RING; k++) {
        for (int j = 0; j < @M@_NX; j++) x[j] = @m@_lo[j] + (@m@_hi[j] - @m@_lo[j]) * urand(&st);
        for (int e = 0; e < @m@_NEQ; e++) {
            /* bisection on xdot[j](x[j]) = 0, decreasing in x[j]; a failed
               evaluation counts as +inf below the root */
            int j = @m@_eq_idx[e];
            double lo = @m@_eq_lo[e], hi = @m@_eq_hi[e];
            for (int it = 0; it < 80; it++) {
                x[j] = 0.5 * (lo + hi);
                int rc = @m@_rhs(0.0, x, @m@_u, @m@_c, xd);
                if (rc != 0 || xd[j] > 0.0) lo = x[j]; else hi = x[j];
            }
            x[j] = 0.5 * (lo + hi) + @m@_eq_jit[e] * (2.0 * urand(&st) - 1.0);
        }
        if (@m@_rhs(0.0, x, @m@_u, @m@_c, xd) == 0) memcpy(@m@_ring[n++], x, sizeof x);
    }
    int nvalid = n;
    for (; nvalid > 0 && n < RING; n++) memcpy(@m@_ring[n], @m@_ring[n % nvalid], sizeof x);
    @m@_drawn = k;
    return nvalid;
}

static double @m@_wraps(void) {
@WRAPS@
}

static int @m@_ev_sinew(const double *x, double *xd) { return @m@_rhs(0.0, x, @m@_u, @m@_c, xd); }
static int @m@_ev_sinew_pc(const double *x, double *xd) {
    double cc[@m@_NCV];
    @m@_prepare(@m@_p, cc);
    return @m@_rhs(0.0, x, @m@_u, cc, xd);
}
DEFINE_RUN(@m@_run_sinew, @m@_NXV, @m@_ring, double cc[@m@_NCV]; @m@_prepare(@m@_p, cc),
           acc += @m@_rhs(0.0, x, @m@_u, cc, xd))
DEFINE_RUN(@m@_run_sinew_pc, @m@_NXV, @m@_ring, double cc[@m@_NCV],
           (@m@_prepare(@m@_p, cc), acc += @m@_rhs(0.0, x, @m@_u, cc, xd)))
"""

PEER_BLOCK = r"""
void sympy_@m@_rhs(const double *x, const double *u, const double *p, double *xdot);
static int @m@_ev_sympy(const double *x, double *xd) { sympy_@m@_rhs(x, @m@_u, @m@_p, xd); return 0; }
DEFINE_RUN(@m@_run_sympy, @m@_NXV, @m@_ring, (void)0, sympy_@m@_rhs(x, @m@_u, @m@_p, xd))
"""

CASADI_BLOCK = r"""
static const casadi_real *@f@_arg[@f@_SZ_ARG + 1];
static casadi_real *@f@_res[@f@_SZ_RES + 1];
static casadi_int @f@_iw[@f@_SZ_IW + 1];
static casadi_real @f@_w[@f@_SZ_W + 1];
static int @m@_ev_@v@(const double *x, double *xd) {
    @f@_arg[0] = x; @f@_arg[1] = @m@_u; @f@_arg[2] = @m@_p; @f@_res[0] = xd;
    return @f@(@f@_arg, @f@_res, @f@_iw, @f@_w, 0);
}
DEFINE_RUN(@m@_run_@v@, @m@_NXV, @m@_ring, (void)0,
           (@f@_arg[0] = x, @f@_arg[1] = @m@_u, @f@_arg[2] = @m@_p, @f@_res[0] = xd,
            acc += @f@(@f@_arg, @f@_res, @f@_iw, @f@_w, 0)))
"""

HARNESS_MAIN = r"""
static struct model MODELS[] = {
@MODELS@
};
static struct variant VARS[] = {
@VARS@
};
#define NMODELS ((int)(sizeof MODELS / sizeof MODELS[0]))
#define NVARS ((int)(sizeof VARS / sizeof VARS[0]))

static double reldiff(double a, double b, double floor_) {
    double d = fabs(a - b), s = fmax(fmax(fabs(a), fabs(b)), floor_);
    if (d == 0.0) return 0.0;
    if (!(d == d) || !(s > 0.0)) return INFINITY;
    return d / s;
}

static void check(void) {
    static double a[64], b[64];
    for (int v = 0; v < NVARS; v++) {
        const struct model *m = &MODELS[VARS[v].model];
        if (strcmp(VARS[v].name, "sinew") == 0) continue;
        double mr = 0.0, ma = 0.0;
        int bad = 0, worst = -1, ref = -1;
        double big = 0.0;
        for (int w = 0; w < NVARS; w++)   /* sinew's hoisted rhs is the reference */
            if (VARS[w].model == VARS[v].model && strcmp(VARS[w].name, "sinew") == 0) ref = w;
        for (int i = 0; i < m->nvalid; i++) {
            const double *x = m->ring + (size_t)i * m->nx;
            VARS[ref].ev(x, a);
            int rb = VARS[v].ev(x, b);
            double scale = 0.0;
            for (int j = 0; j < m->nx; j++) scale = fmax(scale, fabs(a[j]));
            big = fmax(big, scale);
            int ok = rb == 0;
            for (int j = 0; j < m->nx; j++) {
                double r = reldiff(a[j], b[j], FLOOR * scale);
                double d = fabs(a[j] - b[j]);
                if (!(r <= mr)) { mr = r; worst = i; }
                if (!(d <= ma)) ma = d;
                if (!isfinite(b[j])) ok = 0;
            }
            bad += !ok;
        }
        printf("CHECK %s %s %.3e %.3e %d %d %.3e\n", m->name, VARS[v].name, mr, ma, bad, worst, big);
        if (worst >= 0) {
            const double *x = m->ring + (size_t)worst * m->nx;
            printf("WORST %s %s", m->name, VARS[v].name);
            for (int j = 0; j < m->nx; j++) printf(" %.17g", x[j]);
            printf("\n");
        }
    }
}

static long calibrate(int v, double seconds) {
    double t0 = now();
    while (now() - t0 < 0.05) sink += VARS[v].run(1);
    long n = 1;
    for (;;) {
        double t = now();
        sink += VARS[v].run(n);
        double dt = now() - t;
        if (dt > 0.02 || n > (1L << 40)) {
            double want = seconds / dt * (double)n;
            return want < 1.0 ? 1 : (long)want;
        }
        n *= 2;
    }
}

int main(int argc, char **argv) {
    if (argc < 2) { fprintf(stderr, "usage: check | calibrate SECONDS | time ROUND\n"); return 2; }
    for (int k = 0; k < NMODELS; k++) {
        MODELS[k].nvalid = MODELS[k].setup();
        if (MODELS[k].nvalid == 0) { fprintf(stderr, "%s: no valid state\n", MODELS[k].name); return 2; }
    }
    if (strcmp(argv[1], "check") == 0) {
        for (int k = 0; k < NMODELS; k++) {
            printf("RING %s %d %d\n", MODELS[k].name, MODELS[k].nvalid, *MODELS[k].drawn);
            if (MODELS[k].wraps_name)
                printf("WRAPS %s %s %.4f\n", MODELS[k].name, MODELS[k].wraps_name, MODELS[k].wraps());
        }
        check();
        return 0;
    }
    /* the plan on stdin: variant index [passes] per line */
    static int plan[4096];
    static long passes[4096];
    int np = 0;
    char line[256];
    while (np < 4096 && fgets(line, sizeof line, stdin)) {
        long ps = 0;
        int v;
        int got = sscanf(line, "%d %ld", &v, &ps);
        if (got < 1 || v < 0 || v >= NVARS) continue;
        plan[np] = v;
        passes[np++] = ps;
    }
    if (strcmp(argv[1], "calibrate") == 0 && argc == 3) {
        double seconds = atof(argv[2]);
        for (int k = 0; k < np; k++)
            printf("PASSES %d %s %s %ld\n", plan[k], MODELS[VARS[plan[k]].model].name,
                   VARS[plan[k]].name, calibrate(plan[k], seconds));
    } else if (strcmp(argv[1], "time") == 0 && argc == 3) {
        int round = atoi(argv[2]);
        for (int k = 0; k < np; k++) sink += VARS[plan[k]].run(1);   /* warm-up */
        /* the variants of a model back to back, their order rotated every round */
        int k = 0;
        while (k < np) {
            int e = k;
            while (e < np && VARS[plan[e]].model == VARS[plan[k]].model) e++;
            int cnt = e - k;
            for (int j = 0; j < cnt; j++) {
                int idx = k + (j + round) % cnt;
                double t = now();
                sink += VARS[plan[idx]].run(passes[idx]);
                double dt = now() - t;
                printf("TIME %d %s %s %.4f\n", plan[idx], MODELS[VARS[plan[idx]].model].name,
                       VARS[plan[idx]].name, dt * 1e9 / ((double)passes[idx] * RING));
            }
            k = e;
        }
    } else {
        fprintf(stderr, "usage: check | calibrate SECONDS | time ROUND\n");
        return 2;
    }
    printf("CHECKSUM %.17g\n", (double)sink);
    return 0;
}
"""


def cfloat(v):
    return repr(float(v))


def write_harness(path, entries):
    """entries: list of dicts (name, sw, box, seed, peer) in model order."""
    includes, blocks, models, vars_ = [], [], [], []
    for k, e in enumerate(entries):
        m, M = e["name"], e["name"].upper()
        man = e["sw"]["manifest"]
        includes.append('#include "%s.h"' % m)
        outs = man.get("outputs", [])
        widx = next((i for i, o in enumerate(outs) if re.search(r"wraps|touching", o)), None)
        if widx is None:
            wraps = "    return 0.0;"
        else:
            wraps = ("    double y[%s_NY > 0 ? %s_NY : 1], s = 0.0;\n"
                     "    int n = MODELS_NVALID_%s;\n"
                     "    for (int i = 0; i < n; i++) {\n"
                     "        %s_outputs(%s_ring[i], %s_u, %s_c, y);\n"
                     "        s += y[%d];\n"
                     "    }\n"
                     "    return s / (n > 0 ? n : 1);") % (M, M, k, m, m, m, m, widx)
        blk = (MODEL_BLOCK.replace("@m@", m).replace("@M@", M)
               .replace("@P@", ", ".join(cfloat(p["default"]) for p in man["parameters"]) or "0.0")
               .replace("@U@", ", ".join(cfloat(u["default"]) for u in man["inputs"]) or "0.0")
               .replace("@LO@", ", ".join(cfloat(lo) for lo, hi in e["box"]))
               .replace("@HI@", ", ".join(cfloat(hi) for lo, hi in e["box"]))
               .replace("@SEED@", "%d" % e["seed"]))
        eq = ring_equilibrate(m, man)
        blk = (blk.replace("@NEQ@", str(len(eq)))
               .replace("@EQI@", ", ".join(str(q[0]) for q in eq) or "0")
               .replace("@EQL@", ", ".join(cfloat(q[1]) for q in eq) or "0.0")
               .replace("@EQH@", ", ".join(cfloat(q[2]) for q in eq) or "0.0")
               .replace("@EQJ@", ", ".join(cfloat(q[3]) for q in eq) or "0.0"))
        blk = blk.replace("@WRAPS@", wraps.replace("MODELS_NVALID_%d" % k, "MODELS[%d].nvalid" % k))
        blocks.append(blk)
        models.append('    {"%s", %s_NX, &%s_ring[0][0], %s_setup, %s_wraps, %s, &%s_drawn, 0},'
                      % (m, M, m, m, m, '"%s"' % outs[widx] if widx is not None else "NULL", m))
        vlist = [("sinew", m + "_run_sinew", m + "_ev_sinew"),
                 ("sinew_pc", m + "_run_sinew_pc", m + "_ev_sinew_pc")]
        if e["peer"]:
            blocks.append(PEER_BLOCK.replace("@m@", m))
            vlist.append(("sympy", m + "_run_sympy", m + "_ev_sympy"))
            for cv in e["peer"]["casadi"]["variants"]:
                includes.append('#include "%s.h"' % cv["fname"])
                blocks.append(CASADI_BLOCK.replace("@m@", m).replace("@f@", cv["fname"])
                              .replace("@v@", cv["variant"]))
                vlist.append((cv["variant"], "%s_run_%s" % (m, cv["variant"]),
                              "%s_ev_%s" % (m, cv["variant"])))
        for vname, runf, evf in vlist:
            e.setdefault("vindex", {})[vname] = len(vars_)
            vars_.append('    {%d, "%s", %s, %s},' % (k, vname, runf, evf))
    # struct model MODELS is referenced by the wraps functions: declare it first.
    head = (HARNESS_HEAD.replace("@INCLUDES@", "\n".join(includes))
            .replace("@RING@", str(RING)).replace("@NCAND@", str(NCAND))
            .replace("@FLOOR@", repr(FLOOR)))
    head += "static struct model MODELS[%d];\n" % len(entries)
    main = (HARNESS_MAIN.replace("static struct model MODELS[] = {",
                                 "static struct model MODELS[%d] = {" % len(entries))
            .replace("@MODELS@", "\n".join(models)).replace("@VARS@", "\n".join(vars_)))
    with open(path, "w") as fh:
        fh.write(head + "".join(blocks) + main)


# --------------------------------------------------------------------------
# Build, run, parse
# --------------------------------------------------------------------------

def compile_all(tag, flags, sources, includes):
    outdir = os.path.join(BUILD, "build" + tag)
    os.makedirs(outdir, exist_ok=True)
    cmds, objs = [], []
    for src in sources:
        obj = os.path.join(outdir, os.path.splitext(os.path.basename(src))[0] + ".o")
        cmds.append([CC, *flags, *("-I" + d for d in includes), "-c", src, "-o", obj])
        objs.append(obj)
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as ex:
        list(ex.map(lambda c: run(["nice", "-n", "5", *c]), cmds))
    exe = os.path.join(outdir, "zoo_bench")
    link = [CC, *flags, *objs, "-o", exe, "-lm"]
    run(["nice", "-n", "5", *link])
    return exe, cmds + [link]


def run_harness(exe, mode, *args, plan=None):
    inp = "".join(line + "\n" for line in plan) if plan is not None else ""
    return run([exe, mode, *map(str, args)], input=inp).stdout


def parse_check(text):
    rings, wraps, checks, worst = {}, {}, {}, {}
    for line in text.splitlines():
        w = line.split()
        if w[0] == "RING":
            rings[w[1]] = (int(w[2]), int(w[3]))
        elif w[0] == "WRAPS":
            wraps[w[1]] = (w[2], float(w[3]))
        elif w[0] == "CHECK":
            checks[w[1], w[2]] = (float(w[3]), float(w[4]), int(w[5]), float(w[7]))
        elif w[0] == "WORST":
            worst[w[1], w[2]] = [float(v) for v in w[3:]]
    return rings, wraps, checks, worst


def cpu_name():
    return rb.cpu_name()


def march_native():
    try:
        out = run([CC, "-march=native", "-Q", "--help=target"]).stdout
    except (OSError, subprocess.CalledProcessError):
        return "?"
    for line in out.splitlines():
        if line.strip().startswith("-march="):
            return line.split()[-1]
    return "?"


def extra_counts(funcs, name, seen=None):
    """Ternary selects and comparisons in a function and the functions of the
    same file it calls."""
    c = collections.Counter()
    seen = (seen or set()) | {name}
    toks = funcs[name]
    for i, (kind, val) in enumerate(toks):
        nxt = toks[i + 1][1] if i + 1 < len(toks) else ";"
        if kind == "id" and nxt == "(" and val in funcs and val not in seen \
                and not re.search(r"_(sincos2|sincos|sin|cos)$", val):
            c += extra_counts(funcs, val, seen)
        elif val == "?":
            c["sel"] += 1
        elif val in ("<", ">") or (val in ("=", "!") and nxt == "=" and toks[i - 1][1] not in "<>=!"):
            c["cmp"] += 1
    return c


def op_counts(path, fname):
    with open(path) as fh:
        funcs = rb.c_functions(fh.read())
    if fname not in funcs:
        return collections.Counter()
    return rb.count_ops(funcs, fname) + extra_counts(funcs, fname)


def ops_total(c):
    return c["add/sub"] + c["mul"] + c["div"] + c["sqrt"] + c["transc"]


def geomean(xs):
    xs = [x for x in xs if x and x > 0 and math.isfinite(x)]
    return math.exp(sum(math.log(x) for x in xs) / len(xs)) if xs else float("nan")


def fmt_range(vals):
    return "%.2f (%.2f..%.2f)" % (statistics.median(vals), min(vals), max(vals))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reps", type=int, default=5, help="interleaved rounds per flag set")
    ap.add_argument("--seconds", type=float, default=0.25,
                    help="target seconds per round per variant")
    ap.add_argument("--models", help="comma-separated subset of examples/models")
    ap.add_argument("--sinew", metavar="BIN",
                    help="sinew binary (default $SINEW, else target/release/sinew)")
    args = ap.parse_args()
    t_start = time.perf_counter()
    import casadi
    import sympy as sp

    sinew = os.path.abspath(args.sinew or os.environ.get("SINEW")
                            or os.path.join(ROOT, "target", "release", "sinew"))
    if not os.path.isfile(sinew):
        sys.exit("sinew binary not found: %s (cargo build --release --bin sinew, or --sinew)" % sinew)
    sinew_version = run([sinew, "--version"]).stdout.strip()
    all_models = sorted(os.path.splitext(f)[0] for f in os.listdir(MODELS_DIR) if f.endswith(".rs"))
    names = all_models
    if args.models:
        names = [m.strip() for m in args.models.split(",") if m.strip()]
        unknown = [m for m in names if m not in all_models]
        if unknown:
            sys.exit("unknown models: %s (have: %s)" % (", ".join(unknown), ", ".join(all_models)))
    os.makedirs(BUILD, exist_ok=True)
    src_dir = os.path.join(BUILD, "src")
    os.makedirs(src_dir, exist_ok=True)

    entries, no_peer = [], {}
    for name in names:
        print("%s: sinew emit ..." % name, flush=True)
        sw = emit_sinew(sinew, name, os.path.join(BUILD, "emit", name))
        e = dict(name=name, sw=sw, box=ring_box(name, sw["manifest"]), peer=None,
                 seed=SEED + 7919 * (all_models.index(name) + 1))
        if name in NO_PEER or name not in BUILDERS:
            no_peer[name] = NO_PEER.get(name, "no SymPy model written for it")
        else:
            print("%s: SymPy derivation, cse, ccode; CasADi ..." % name, flush=True)
            t0 = time.perf_counter()
            model = BUILDERS[name]()
            t_derive = time.perf_counter() - t0
            check_names(name, sw, model)
            t0 = time.perf_counter()
            pm = plain_model(model)
            t_plain = time.perf_counter() - t0
            sy = gen_sympy_c(name, pm, os.path.join(src_dir, "sympy_%s.c" % name))
            ca = gen_casadi_c(name, pm, src_dir)
            e["peer"] = dict(sympy=sy, casadi=ca, derive_s=t_derive, plain_s=t_plain,
                             source=model["source"])
        entries.append(e)

    harness = os.path.join(src_dir, "harness.c")
    write_harness(harness, entries)
    sources = [harness]
    includes = [src_dir]
    for e in entries:
        sources.append(e["sw"]["c"])
        includes.append(e["sw"]["dir"])
        if e["peer"]:
            sources.append(e["peer"]["sympy"]["path"])
            sources += [v["path"] for v in e["peer"]["casadi"]["variants"]]
    gcc_version = run([CC, "-dumpfullversion"]).stdout.strip()
    exes, cmds = {}, {}
    for label, flags in FLAG_SETS:
        tag = "_" + label.lstrip("-").replace(" -march=native", "_native")
        print("compiling (%s %s, %d translation units) ..." % (CC, label, len(sources)), flush=True)
        exes[label], cmds[label] = compile_all(tag, flags, sources, includes)

    # ---- correctness first ----
    checks, rings, wraps, worst, failing = {}, {}, {}, {}, set()
    for label in exes:
        r, w, c, wo = parse_check(run_harness(exes[label], "check"))
        rings[label], wraps[label], checks[label], worst[label] = r, w, c, wo
        for key, (mr, ma, bad, big) in c.items():
            if not (mr <= TOL) or bad:
                failing.add(key)
    index = {(e["name"], v): i for e in entries for v, i in e["vindex"].items()}
    timed = [(e["name"], v) for e in entries for v in VARIANTS
             if (e["name"], v) in index and (e["name"], v) not in failing]

    # ---- calibration, then rounds alternating between the flag sets ----
    passes = {}
    for label in exes:
        print("calibrating (%s) ..." % label, flush=True)
        out = run_harness(exes[label], "calibrate", args.seconds,
                          plan=["%d" % index[k] for k in timed])
        passes[label] = {(w[2], w[3]): int(w[4]) for w in (l.split() for l in out.splitlines())
                         if w[0] == "PASSES"}
    times = {label: collections.defaultdict(list) for label in exes}
    checksums = {label: [] for label in exes}
    labels = list(exes)
    for r in range(args.reps):
        order = labels if r % 2 == 0 else labels[::-1]
        for label in order:
            print("round %d/%d (%s) ..." % (r + 1, args.reps, label), flush=True)
            plan = ["%d %d" % (index[k], passes[label][k]) for k in timed]
            out = run_harness(exes[label], "time", r, plan=plan)
            for w in (l.split() for l in out.splitlines()):
                if w[0] == "TIME":
                    times[label][w[2], w[3]].append(float(w[4]))
                elif w[0] == "CHECKSUM":
                    checksums[label].append(w[1])

    # ---- operation counts ----
    ops = {}
    for e in entries:
        m = e["name"]
        ops[m, "sinew"] = op_counts(e["sw"]["c"], m + "_rhs")
        ops[m, "prepare"] = op_counts(e["sw"]["c"], m + "_prepare")
        if e["peer"]:
            ops[m, "sympy"] = op_counts(e["peer"]["sympy"]["path"], "sympy_%s_rhs" % m)
            for v in e["peer"]["casadi"]["variants"]:
                ops[m, v["variant"]] = op_counts(v["path"], v["fname"])
    fn_entries = {}
    for e in entries:
        m = e["name"]
        fn_entries[m, "sinew"] = [m + "_rhs"]
        fn_entries[m, "prepare"] = [m + "_prepare"]
        if e["peer"]:
            fn_entries[m, "sympy"] = ["sympy_%s_rhs" % m]
            for v in e["peer"]["casadi"]["variants"]:
                fn_entries[m, v["variant"]] = [v["fname"]]
    bcalls = rb.binary_calls(exes[FLAG_SETS[0][0]],
                             sorted({f for fs in fn_entries.values() for f in fs}))

    # ---- report ----
    out = []
    now = datetime.datetime.now().astimezone()
    out.append("Model-zoo rhs benchmark: xdot = [qd; M^-1 f; zdot] for every model in examples/models,")
    out.append("sinew's C against SymPy (cse + ccode + unrolled LDL^T) and CasADi (SX, solve, CodeGenerator)")
    out.append("date: %s" % now.strftime("%Y-%m-%d %H:%M %Z"))
    out.append("machine: %s, %s (%d logical), %s; gcc -march=native = %s"
               % (platform.node(), cpu_name(), os.cpu_count() or 0, platform.platform(),
                  march_native()))
    out.append("versions: %s, gcc %s, python %s, sympy %s, casadi %s"
               % (sinew_version, gcc_version, platform.python_version(), sp.__version__,
                  casadi.__version__))
    out.append("command: python3 %s" % " ".join(
        [os.path.relpath(os.path.abspath(sys.argv[0]), ROOT)] + sys.argv[1:]))
    out.append("method: ring of %d states per model near its initial state (parameters, inputs at "
               "defaults); %d rounds x ~%.2f s per variant," % (RING, args.reps, args.seconds))
    out.append("        variants of a model back to back (order rotated per round), flag sets "
               "alternating; ns = median over rounds;")
    out.append("        ratio = best peer / sinew formed per round, median (min..max) over rounds. "
               "The peers have no parameter-only")
    out.append("        part to hoist: their ns/eval is the same in both columns; 'prep' columns "
               "time sinew's prepare + rhs per call.")
    out.append("")
    # operations (independent of the flags)
    hdr = "%-22s %2s %2s | %6s %6s | %6s %6s %6s" % (
        "operations (C text)", "n", "nz", "sinew", "+prep", "sympy", "casadi", "ca_cse")
    out.append(hdr + " | per variant add/sub mul div sqrt transc, then neg sel cmp")
    out.append("-" * (len(hdr) + 58))
    for e in entries:
        m = e["name"]
        sz = e["sw"]["sizes"]
        row = "%-22s %2d %2d | %6d %6d | " % (m, sz["nq"], sz["nz"], ops_total(ops[m, "sinew"]),
                                             ops_total(ops[m, "prepare"]))
        if e["peer"]:
            row += "%6d %6d %6d" % tuple(ops_total(ops[m, v]) for v in PEERS)
        else:
            row += "%6s %6s %6s" % ("-", "-", "-")
        detail = []
        for v in ["sinew"] + (PEERS if e["peer"] else []):
            c = ops[m, v]
            detail.append("%d %d %d %d %d, %d %d %d" % (c["add/sub"], c["mul"], c["div"], c["sqrt"],
                                                        c["transc"], c["neg"], c["sel"], c["cmp"]))
        out.append(row + " | " + " / ".join(detail))
    out.append("(ops = add/sub + mul + div + sqrt + transc of the rhs; +prep = sinew's prepare, "
               "run once per parameter set when hoisted)")
    out.append("")

    summary = {}
    for label in labels:
        T = times[label]
        out.append("gcc %s" % label)
        hdr = ("%-22s | %8s %8s %8s %8s %8s | %-10s | %-22s %-22s" % (
            "model (ns/eval)", "sinew", "+prep", "sympy", "casadi", "ca_cse", "best peer",
            "peer/sinew hoisted", "peer/sinew prep/call"))
        out.append(hdr)
        out.append("-" * len(hdr))
        hoisted, percall = {}, {}
        for e in entries:
            m = e["name"]
            med = {v: statistics.median(T[m, v]) for v in VARIANTS if T.get((m, v))}
            cells = []
            for v in VARIANTS:
                if (m, v) in failing:
                    cells.append("%8s" % "FAIL")
                elif v in med:
                    cells.append("%8.2f" % med[v])
                else:
                    cells.append("%8s" % "-")
            peers = [v for v in PEERS if v in med]
            if not peers or "sinew" not in med:
                reason = no_peer.get(m, "every peer variant failed the check")
                out.append("%-22s | %s | no peer: %s" % (m, " ".join(cells), reason))
                continue
            best = min(peers, key=lambda v: med[v])
            nr = min(len(T[m, v]) for v in peers + SINEW_VARIANTS)
            rh = [min(T[m, v][r] for v in peers) / T[m, "sinew"][r] for r in range(nr)]
            rp = [min(T[m, v][r] for v in peers) / T[m, "sinew_pc"][r] for r in range(nr)]
            hoisted[m], percall[m] = rh, rp
            out.append("%-22s | %s | %-10s | %-22s %-22s" % (
                m, " ".join(cells), best, fmt_range(rh), fmt_range(rp)))
        gh = geomean([statistics.median(v) for v in hoisted.values()])
        gp = geomean([statistics.median(v) for v in percall.values()])
        out.append("%-22s | %44s | %-10s | %-22s %-22s" % (
            "geometric mean", "", "", "%.2f" % gh, "%.2f" % gp))
        miss_h = [m for m, v in hoisted.items() if statistics.median(v) < GOAL_HOISTED]
        miss_p = [m for m, v in percall.items() if statistics.median(v) < GOAL_PER_CALL]
        out.append("goals: hoisted >= %.1fx on every model: %s" % (
            GOAL_HOISTED, "met" if not miss_h else "missed by " + ", ".join(
                "%s (%.2f)" % (m, statistics.median(hoisted[m])) for m in miss_h)))
        out.append("       hoisted geometric mean >= %.1fx: %s (%.2f)" % (
            GOAL_GEOMEAN, "met" if gh >= GOAL_GEOMEAN else "missed", gh))
        out.append("       prepare on every call >= %.1fx on every model: %s" % (
            GOAL_PER_CALL, "met" if not miss_p else "missed by " + ", ".join(
                "%s (%.2f)" % (m, statistics.median(percall[m])) for m in miss_p)))
        if no_peer:
            out.append("       (not in the goals: %s, no peer)" % ", ".join(no_peer))
        out.append("")
        summary[label] = (gh, gp, miss_h, miss_p)

    out.append("checks (before timing; every variant's xdot against sinew's on the whole ring, "
               "max |a-b|/max(|a|,|b|,%.0e max|xdot|), tolerance %.0e):" % (FLOOR, TOL))
    for e in entries:
        m = e["name"]
        nvalid, drawn = rings[labels[0]][m]
        line = "  %-22s ring: %d valid of %d drawn" % (m, nvalid, drawn)
        if nvalid < RING:
            line += " (repeated cyclically to %d)" % RING
        big = max((c[3] for k, c in checks[labels[0]].items() if k[0] == m), default=0.0)
        line += ", max |xdot| %.3g" % big
        w = wraps[labels[0]].get(m)
        if w:
            line += ", sinew output %s = %.2f on average" % w
        out.append(line)
        for label in labels:
            if rings[label][m] != rings[labels[0]][m]:
                out.append("  %-22s   %s: ring %d valid of %d drawn" % ("", label, *rings[label][m]))
            cs = ["%s %.1e%s" % (v, checks[label][m, v][0],
                                 "" if (m, v) not in failing else " FAIL (%d bad)" % checks[label][m, v][2])
                  for v in VARIANTS if (m, v) in checks[label]]
            out.append("  %-22s   %-18s %s" % ("", label + ":", "; ".join(cs)))
    if failing:
        out.append("  failing variants (not timed): %s" % ", ".join("%s/%s" % k for k in sorted(failing)))
        for label in labels:
            for k in sorted(failing):
                if k in worst[label]:
                    out.append("    %s %s/%s worst state x = %s" % (label, k[0], k[1], worst[label][k]))
    out.append("")
    out.append("models without a peer: %s" % (", ".join("%s (%s)" % kv for kv in no_peer.items())
                                              or "none"))
    out.append("")
    out.append("libm call sites left in the compiled code (-O3, objdump, static count; sinew's "
               "rhs / prepare, sympy, casadi, casadi_cse):")
    if bcalls is None:
        out.append("  (objdump not available)")
    else:
        for e in entries:
            m = e["name"]
            parts = []
            for v in ["sinew", "prepare"] + (PEERS if e["peer"] else []):
                c = collections.Counter()
                for fn in fn_entries[m, v]:
                    c += bcalls.get(fn, collections.Counter())
                parts.append(" ".join("%s:%d" % kv for kv in sorted(c.items())) or "-")
            out.append("  %-22s %s" % (m, " | ".join(parts)))
    out.append("")
    out.append("generation: sinew emit wall (process), SymPy derive / plain / cse / print, casadi "
               "build; cse temporaries; M entries SymPy printed as 0; casadi n_instructions")
    for e in entries:
        m = e["name"]
        if not e["peer"]:
            out.append("  %-22s emit %.2f s" % (m, e["sw"]["emit_s"]))
            continue
        pe = e["peer"]
        out.append("  %-22s emit %.2f s | sympy %.2f / %.2f / %.2f / %.2f s, %d temps, zero M: %s | "
                   "casadi %.3f s, n_instructions %s | model: %s"
                   % (m, e["sw"]["emit_s"], pe["derive_s"], pe["plain_s"], pe["sympy"]["cse_s"],
                      pe["sympy"]["print_s"], pe["sympy"]["n_cse"],
                      ",".join(pe["sympy"]["zero_M"]) or "none", pe["casadi"]["build_s"],
                      "/".join(str(v["n_instructions"]) for v in pe["casadi"]["variants"]),
                      pe["source"]))
    for m, note in PEER_NOTES.items():
        if m in names:
            out.append("  note %s: %s" % (m, note))
    out.append("")
    out.append("checksums: " + "; ".join("%s %s" % (label, checksums[label][-1] if checksums[label]
                                                     else "?") for label in labels))
    out.append("build: every translation unit `nice -n 5 %s FLAGS -I... -c` (gcc's default C "
               "dialect), linked with FLAGS -lm (artefacts in %s)" % (CC, os.path.relpath(BUILD, ROOT)))
    def rel(cmd):
        return " ".join(re.sub(re.escape(ROOT) + r"/?", "", a) or "." for a in cmd)
    for label in labels:
        out.append("  e.g. %s" % rel(cmds[label][1]))
        out.append("       %s" % rel(cmds[label][-1])[:160] + (" ..." if len(rel(cmds[label][-1])) > 160 else ""))
    out.append("total wall time of this run: %.0f s" % (time.perf_counter() - t_start))
    text = "\n".join(out) + "\n"
    print()
    print(text, end="")
    dest = RESULTS if not args.models else os.path.join(BUILD, "zoo_bench_results_subset.txt")
    with open(dest, "w") as fh:
        fh.write(text)
    print("(written to %s)" % os.path.relpath(dest, ROOT))
    return 1 if failing else 0


if __name__ == "__main__":
    sys.exit(main())
