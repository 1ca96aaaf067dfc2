"""Reference data for the De Groote 2016 musculotendon model, from SymPy.

Writes tests/reference/biomechanics/degroote.json from
sympy.physics.biomechanics (sympy==1.14.0 exactly).

Rerun (from the repository root; well under a minute):

    python3 tests/reference/sympy_biomechanics.py

Requires sympy==1.14.0 (mpmath ships with it).  Deterministic: every random
draw comes from random.Random(SEED + k) with a fixed k per block.

Numerics
--------
Every value is the SymPy expression evaluated with mpmath at DPS = 40
digits and rounded to a Python float (written with repr).  Before
evaluation every sympy.Float in the expression is widened to 40 digits
*keeping its binary value* (Float(f, 40); a default-precision Float('0.2')
is the IEEE double 0.2), then .doit(deep=True) expands the curve functions
(so constants SymPy folds during doit, e.g. c0*exp(-c1*c3), are folded at 40
digits), then sympy.lambdify(..., modules="mpmath", cse=True).  Constants
SymPy already folded at construction at 53 bits (e.g. 1/tau_d =
16.6666666666667, 1.5*tau_a = 0.0225, c0*c3/l_T_slack = 27.149...) keep
that double value.  Every block is cross-checked against an independent
mpmath implementation of the published equations ("independent_check_*":
worst |ref - indep| / max(1, |ref|)).

Layout of degroote.json
-----------------------
{
 "generator": "tests/reference/sympy_biomechanics.py",
 "sympy_version": "1.14.0",
 "dps": 40, "seed": SEED,
 "curves": {
   "<CurveClass>": {
     "argument": name of the first eval() argument (e.g. "l_T_tilde"),
     "constants": {"c0": float, ...}        # with_defaults values, in order
     "constants_sympy": ["0.200000000000000", ...]   # str of the Float args
     "expression": str(Curve.with_defaults(x).doit()),   # x = Symbol('x')
     "derivative_expression": str(d/dx of that),
     "domain": [lo, hi],
     "points": [[x, y], ...],               # 200 points, linspace incl. ends
     "derivative_points": [[x, dy/dx], ...],
   }, ...  (7 curves)
   "independent_check_max_rel_diff": float
 },
 "activation": {
   "defaults": {...}, "custom": {...}, "symbolic": {...}
   each: "constructor", "x", "r", "constants" (list of names or
   {"error": ...}), "activation_time_constant" / "deactivation_time_constant"
   / "smoothing_rate" ({"str", "type", "value"}), "rhs" [str per entry],
   "M", "samples": [{"e", "a", "rhs": [da/dt]}, ...]  (none for symbolic)
 },
 "zeroth_order": {"x", "r", "constants", "activation", "excitation", "rhs",
                  "M", "F"},
 "musculotendon": {
   "pathway": description, "kinematics": ..., "generalized_force": ...,
   "with_defaults_signature": {kw: default, ...},
   "parameter_sets": {"constants_set_1": {...}, "constants_set_2": {...}},
   "<FORMULATION>": {             # RIGID_TENDON, FIBER_LENGTH_EXPLICIT,
                                  # TENDON_FORCE_EXPLICIT, *_IMPLICIT
     "value": int, "error": str (only if construction/rhs failed),
     "x": [state names], "r": [input names],
     "constants_numeric_python_floats": {"error": ...} or [names],
     "constants_numeric_sympy_floats": [names],
     "constants_with_defaults_symbolic_parameters": [names],
     "constants_fully_symbolic": [names],
     "fully_symbolic_rhs": [str], "fully_symbolic_rhs_has_state_derivative": bool,
     "public_attributes": {name: {"type", "str"} | {"error"}},
     "private_intermediates": [names evaluated in samples["intermediates"]],
     "constants_set_1": {
        "parameters": {...}, "force": str, "rhs": [str], "M": str,
        "load_on_O": [str x3 in N], "load_on_P": [str x3 in N], "Q": str,
        "substitution": "Derivative(q(t), t) -> u",
        "samples": [{"q", "u", "e", "a", "state": {name: value},
                     "force", "rhs": [... in x order], "load_on_O": [3],
                     "load_on_P": [3], "Q", "intermediates": {name: value}}],
        "rejected_draws": int, "independent_check_max_rel_diff": float
     },
     "constants_set_2": {...}
   }
 }
}
"""

import inspect
import json
import math
import os
import random
import sys

import mpmath
import sympy as sp
from sympy.matrices import MatrixBase
from sympy.physics.biomechanics import (
    FiberForceLengthActiveDeGroote2016,
    FiberForceLengthPassiveDeGroote2016,
    FiberForceLengthPassiveInverseDeGroote2016,
    FiberForceVelocityDeGroote2016,
    FiberForceVelocityInverseDeGroote2016,
    FirstOrderActivationDeGroote2016,
    MusculotendonDeGroote2016,
    MusculotendonFormulation,
    TendonForceLengthDeGroote2016,
    TendonForceLengthInverseDeGroote2016,
    ZerothOrderActivation,
)
from sympy.physics.mechanics import LinearPathway, Point, ReferenceFrame, dynamicsymbols

SEED = 20270415
DPS = 40
N_CURVE = 200
N_ACT = 200
N_ACT_CUSTOM = 50
N_MT = 200
OUT_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "biomechanics")
t = dynamicsymbols._t

assert sp.__version__ == "1.14.0", sp.__version__


# ----------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------

def widen(expr):
    """Widen every Float to DPS digits (binary value kept), then doit()."""
    expr = sp.sympify(expr)
    rep = {f: sp.Float(f, DPS) for f in expr.atoms(sp.Float)}
    out = expr.xreplace(rep).doit(deep=True)
    low = [f for f in out.atoms(sp.Float) if f._prec < 100]
    assert not low, low
    return out


def to_float(x):
    """mpmath number -> finite Python float, or None if complex/non-finite."""
    if isinstance(x, mpmath.mpc):
        if abs(x.imag) > mpmath.mpf(10) ** (-30) * (1 + abs(x.real)):
            return None
        x = x.real
    if isinstance(x, (int, float)):
        x = mpmath.mpf(x)
    if not mpmath.isfinite(x):
        return None
    v = float(x)
    if not math.isfinite(v):
        return None
    return v


def rel(a, b):
    return abs(a - b) / max(1.0, abs(a))


def strs(matrix):
    return [str(e) for e in matrix]


def linspace(lo, hi, n):
    return [lo + (hi - lo) * i / (n - 1) for i in range(n)]


# ----------------------------------------------------------------------------
# independent mpmath implementation of the published equations
# ----------------------------------------------------------------------------

def ind_fl_T(l, c):
    return c[0] * mpmath.exp(c[3] * (l - c[1])) - c[2]


def ind_fl_T_inv(f, c):
    return mpmath.log((f + c[2]) / c[0]) / c[3] + c[1]


def ind_fl_M_pas(l, c):
    return (mpmath.exp(c[1] * (l - 1) / c[0]) - 1) / (mpmath.exp(c[1]) - 1)


def ind_fl_M_pas_inv(f, c):
    return 1 + c[0] * mpmath.log((mpmath.exp(c[1]) - 1) * f + 1) / c[1]


def ind_fl_M_act(l, c):
    total = mpmath.mpf(0)
    for k in range(3):
        b1, b2, b3, b4 = c[4 * k:4 * k + 4]
        total += b1 * mpmath.exp(-((l - b2) / (b3 + b4 * l)) ** 2 / 2)
    return total


def ind_fv_M(v, c):
    w = c[1] * v + c[2]
    return c[0] * mpmath.log(w + mpmath.sqrt(w ** 2 + 1)) + c[3]


def ind_fv_M_inv(f, c):
    return (mpmath.sinh((f - c[3]) / c[0]) - c[2]) / c[1]


def ind_activation(e, a, tau_a, tau_d, b):
    f = mpmath.mpf(1) / 2 + mpmath.tanh(b * (e - a)) / 2
    g = mpmath.mpf(1) / 2 + 3 * a / 2
    return (f / (tau_a * g) + (1 - f) * g / tau_d) * (e - a)


CURVES = [
    (TendonForceLengthDeGroote2016, (0.95, 1.1), ind_fl_T),
    (TendonForceLengthInverseDeGroote2016, (0.0, 1.5), ind_fl_T_inv),
    (FiberForceLengthPassiveDeGroote2016, (0.5, 1.8), ind_fl_M_pas),
    (FiberForceLengthPassiveInverseDeGroote2016, (0.0, 2.0), ind_fl_M_pas_inv),
    (FiberForceLengthActiveDeGroote2016, (0.3, 1.9), ind_fl_M_act),
    (FiberForceVelocityDeGroote2016, (-1.0, 1.0), ind_fv_M),
    (FiberForceVelocityInverseDeGroote2016, (0.1, 1.7), ind_fv_M_inv),
]


def curve_constants(cls):
    """Default constants of a curve class as mpf (exact binary values)."""
    obj = cls.with_defaults(sp.Symbol("x"))
    return [mpmath.mpf(c._mpf_) for c in obj.args[1:]]


# ----------------------------------------------------------------------------
# Part 1: curves
# ----------------------------------------------------------------------------

def part_curves():
    x = sp.Symbol("x")
    out = {}
    worst = 0.0
    for cls, (lo, hi), ind in CURVES:
        obj = cls.with_defaults(x)
        names = list(inspect.signature(cls.eval).parameters)
        arg_name, const_names = names[0], names[1:]
        consts = obj.args[1:]
        assert len(consts) == len(const_names)
        expr = obj.doit()
        dexpr = sp.diff(expr, x)
        f = sp.lambdify([x], [widen(obj), widen(sp.diff(obj, x))],
                        modules="mpmath")
        cm = curve_constants(cls)
        pts, dpts = [], []
        for xv in linspace(lo, hi, N_CURVE):
            y, dy = f(mpmath.mpf(xv))
            yf, dyf = to_float(y), to_float(dy)
            assert yf is not None and dyf is not None, (cls, xv, y, dy)
            pts.append([xv, yf])
            dpts.append([xv, dyf])
            worst = max(worst, rel(yf, float(ind(mpmath.mpf(xv), cm))))
        out[cls.__name__] = {
            "argument": arg_name,
            "constants": {n: float(c) for n, c in zip(const_names, consts)},
            "constants_sympy": [str(c) for c in consts],
            "expression": str(expr),
            "derivative_expression": str(dexpr),
            "domain": [lo, hi],
            "points": pts,
            "derivative_points": dpts,
        }
    print(f"curves: independent check worst rel diff {worst:.2e}", flush=True)
    assert worst < 1e-13, worst
    out["independent_check_max_rel_diff"] = worst
    return out


# ----------------------------------------------------------------------------
# Part 2: activation
# ----------------------------------------------------------------------------

def try_str_list(fn):
    try:
        return [str(c) for c in fn()]
    except Exception as exc:  # noqa: BLE001 - record whatever SymPy raises
        return {"error": f"{type(exc).__name__}: {exc}"}


def describe_value(v):
    d = {"str": str(v), "type": type(v).__module__ + "." + type(v).__name__}
    try:
        d["value"] = float(v)
    except TypeError:
        pass
    return d


def activation_block(act, constructor, n_samples, rng, numeric):
    e_s, a_s = sp.symbols("e a")
    rhs = act.rhs()
    block = {
        "constructor": constructor,
        "x": strs(act.x),
        "r": strs(act.r),
        "constants": try_str_list(lambda: act.constants),
        "activation_time_constant": describe_value(act.activation_time_constant),
        "deactivation_time_constant": describe_value(act.deactivation_time_constant),
        "smoothing_rate": describe_value(act.smoothing_rate),
        "rhs": strs(rhs),
        "rhs_matrix_str": str(rhs),
        "M": str(act.M),
    }
    if not numeric:
        return block
    rep = {act.e: e_s, act.a: a_s}
    fn = sp.lambdify([e_s, a_s], [widen(r.xreplace(rep)) for r in rhs],
                     modules="mpmath")
    tau_a = mpmath.mpf(act.activation_time_constant)
    tau_d = mpmath.mpf(act.deactivation_time_constant)
    b = mpmath.mpf(act.smoothing_rate)
    samples, worst = [], 0.0
    for _ in range(n_samples):
        e = rng.uniform(0.0, 1.0)
        a = rng.uniform(0.0, 1.0)
        vals = [to_float(v) for v in fn(mpmath.mpf(e), mpmath.mpf(a))]
        assert None not in vals
        worst = max(worst, rel(vals[0], float(ind_activation(
            mpmath.mpf(e), mpmath.mpf(a), tau_a, tau_d, b))))
        samples.append({"e": e, "a": a, "rhs": vals})
    assert worst < 1e-12, worst
    block["samples"] = samples
    block["independent_check_max_rel_diff"] = worst
    return block


def part_activation():
    defaults = FirstOrderActivationDeGroote2016.with_defaults("biceps")
    custom = FirstOrderActivationDeGroote2016(
        "biceps", activation_time_constant=0.02,
        deactivation_time_constant=0.05, smoothing_rate=5)
    symbolic = FirstOrderActivationDeGroote2016("biceps")
    out = {
        "defaults": activation_block(
            defaults, 'FirstOrderActivationDeGroote2016.with_defaults("biceps")',
            N_ACT, random.Random(SEED + 1), True),
        "custom": activation_block(
            custom, 'FirstOrderActivationDeGroote2016("biceps", '
            'activation_time_constant=0.02, deactivation_time_constant=0.05, '
            'smoothing_rate=5)', N_ACT_CUSTOM, random.Random(SEED + 2), True),
        "symbolic": activation_block(
            symbolic, 'FirstOrderActivationDeGroote2016("biceps")', 0, None, False),
    }
    for k in ("defaults", "custom"):
        print(f"activation {k}: independent check worst rel diff "
              f"{out[k]['independent_check_max_rel_diff']:.2e}", flush=True)
    z = ZerothOrderActivation("biceps")
    zeroth = {
        "constructor": 'ZerothOrderActivation("biceps")',
        "x": strs(z.x),
        "r": strs(z.r),
        "constants": try_str_list(lambda: z.constants),
        "activation": str(z.activation),
        "excitation": str(z.excitation),
        "activation_equals_excitation": bool(z.activation == z.excitation),
        "rhs": strs(z.rhs()),
        "rhs_shape": list(z.rhs().shape),
        "M": str(z.M),
        "M_shape": list(z.M.shape),
        "F": str(z.F),
    }
    return out, zeroth


# ----------------------------------------------------------------------------
# Part 3: musculotendon
# ----------------------------------------------------------------------------

PARAM_KEYS = ["tendon_slack_length", "peak_isometric_force",
              "optimal_fiber_length", "maximal_fiber_velocity",
              "optimal_pennation_angle", "fiber_damping_coefficient"]
PARAM_SETS = {
    "constants_set_1": dict(zip(PARAM_KEYS, [0.25, 500.0, 0.10, 10.0, 0.0, 0.1])),
    "constants_set_2": dict(zip(PARAM_KEYS, [0.25, 500.0, 0.10, 8.0, 0.2, 0.05])),
}
FORMULATIONS = ["RIGID_TENDON", "FIBER_LENGTH_EXPLICIT", "TENDON_FORCE_EXPLICIT",
                "FIBER_LENGTH_IMPLICIT", "TENDON_FORCE_IMPLICIT"]
STATE_RANGES = {"l_M_tilde_m": (0.6, 1.4), "F_T_tilde_m": (0.05, 1.2)}

q, u = dynamicsymbols("q u")
N = ReferenceFrame("N")
O = Point("O")
O.set_vel(N, 0)
P = O.locatenew("P", q * N.x)
P.set_vel(N, u * N.x)
PATHWAY = LinearPathway(O, P)


def build(formulation, params, python_floats=True):
    conv = (lambda v: v) if python_floats else sp.Float
    return MusculotendonDeGroote2016.with_defaults(
        "m", PATHWAY, FirstOrderActivationDeGroote2016.with_defaults("m"),
        musculotendon_dynamics=formulation,
        **{k: conv(v) for k, v in params.items()})


def public_attributes(m):
    out = {}
    for name in dir(m):
        if name.startswith("_"):
            continue
        try:
            v = getattr(m, name)
        except Exception as exc:  # noqa: BLE001
            out[name] = {"error": f"{type(exc).__name__}: {exc}"}
            continue
        if callable(v) and not isinstance(v, (sp.Basic, MatrixBase)):
            continue
        if isinstance(v, (sp.Basic, MatrixBase)):
            out[name] = {"type": type(v).__name__, "str": str(v)}
        elif isinstance(v, (int, float, str)):
            out[name] = {"type": type(v).__name__, "str": str(v)}
        else:
            out[name] = {"type": type(v).__name__}
    return out


def private_intermediates(m):
    names = []
    for k, v in vars(m).items():
        if k.startswith("_") and not k.startswith("__") and isinstance(v, sp.Expr):
            if k in ("_force",):
                continue
            names.append(k)
    return names


def independent_mt(fname, p, qv, uv, ev, av, sv, cc):
    """Published De Groote 2016 musculotendon equations, mpmath."""
    lTs, Fmax, lMo, vmax, alpha, beta = [mpmath.mpf(p[k]) for k in PARAM_KEYS]
    # with_defaults activation: Float('0.015'), Float('0.060'), Float('10.0'),
    # i.e. the float64 values
    tau_a, tau_d, b = mpmath.mpf(0.015), mpmath.mpf(0.060), mpmath.mpf(10)
    qv, uv, ev, av = [mpmath.mpf(v) for v in (qv, uv, ev, av)]
    lMT, vMT = abs(qv), abs(qv) * uv / qv
    h = lMo * mpmath.sin(alpha)
    da = ind_activation(ev, av, tau_a, tau_d, b)
    if fname == "RIGID_TENDON":
        lM = mpmath.sqrt((lMT - lTs) ** 2 + h ** 2)
        lMt = lM / lMo
        vMt = vMT * (lMT - lTs) / lM / vmax
        FMt = (av * ind_fl_M_act(lMt, cc["act"]) * ind_fv_M(vMt, cc["fv"])
               + ind_fl_M_pas(lMt, cc["pas"]) + beta * vMt)
        FT = FMt * Fmax * mpmath.cos(alpha)
        return -FT, [da]
    if fname == "FIBER_LENGTH_EXPLICIT":
        lMt = mpmath.mpf(sv)
        lM = lMt * lMo
        lT = lMT - mpmath.sqrt(lM ** 2 - h ** 2)
        cos_a = (lMT - lT) / lM
        FTt = ind_fl_T(lT / lTs, cc["T"])
        FMt = FTt / cos_a
        fv = (FMt - ind_fl_M_pas(lMt, cc["pas"])) / (av * ind_fl_M_act(lMt, cc["act"]))
        return -FTt * Fmax, [vmax / lMo * ind_fv_M_inv(fv, cc["fv"]), da]
    if fname == "TENDON_FORCE_EXPLICIT":
        FTt = mpmath.mpf(sv)
        lTt = ind_fl_T_inv(FTt, cc["T"])
        lT = lTt * lTs
        lM = mpmath.sqrt((lMT - lT) ** 2 + h ** 2)
        lMt = lM / lMo
        cos_a = (lMT - lT) / lM
        FMt = FTt / cos_a
        fv = (FMt - ind_fl_M_pas(lMt, cc["pas"])) / (av * ind_fl_M_act(lMt, cc["act"]))
        vM = ind_fv_M_inv(fv, cc["fv"]) * vmax
        vTt = (vMT - vM / cos_a) / lTs
        c = cc["T"]
        dFTt = c[0] * c[3] * mpmath.exp(c[3] * (lTt - c[1])) * vTt
        return -FTt * Fmax, [dFTt, da]
    raise ValueError(fname)


def mt_set(fname, formulation, set_name, params, k):
    m = build(formulation, params)
    q_s, u_s, e_s, a_s = sp.symbols("q u e a")
    states = [s for s in m.x if s != m.a]
    state_names = [str(s.func) for s in states]
    state_syms = [sp.Symbol(n) for n in state_names]
    rep_d = {q.diff(t): u_s}
    rep = {q: q_s, u: u_s, m.e: e_s, m.a: a_s}
    rep.update(dict(zip(states, state_syms)))

    def plain(expr):
        expr = sp.sympify(expr).xreplace(rep_d).xreplace(rep)
        left = expr.atoms(sp.Derivative) | {
            f for f in expr.atoms(sp.Function) if f.args == (t,)}
        assert not left, left
        return expr

    loads = m.to_loads()
    assert [ld.point for ld in loads] == [O, P]
    load_O = list(loads[0].force.to_matrix(N))
    load_P = list(loads[1].force.to_matrix(N))
    # partial velocities w.r.t. u: O is fixed, P moves with u*N.x
    Q = loads[1].force.dot(P.vel(N).diff(u, N)) + loads[0].force.dot(O.vel(N).diff(u, N))
    rhs = m.rhs()
    inter = private_intermediates(m)
    exprs = ([m.force] + list(rhs) + load_O + load_P + [Q]
             + [getattr(m, nm) for nm in inter])
    args = [q_s, u_s, e_s, a_s] + state_syms
    fn = sp.lambdify(args, [widen(plain(e)) for e in exprs],
                     modules="mpmath", cse=True)
    nr = len(rhs)

    cc = {"T": curve_constants(TendonForceLengthDeGroote2016),
          "pas": curve_constants(FiberForceLengthPassiveDeGroote2016),
          "act": curve_constants(FiberForceLengthActiveDeGroote2016),
          "fv": curve_constants(FiberForceVelocityDeGroote2016)}
    rng = random.Random(SEED + k)
    lTs, lMo = params["tendon_slack_length"], params["optimal_fiber_length"]
    samples, rejected, worst, worst_q = [], 0, 0.0, 0.0
    while len(samples) < N_MT:
        qv = rng.uniform(lTs + 0.6 * lMo, lTs + 1.4 * lMo)
        uv = rng.uniform(-0.5, 0.5)
        ev = rng.uniform(0.0, 1.0)
        av = rng.uniform(0.05, 1.0)
        sv = [rng.uniform(*STATE_RANGES[n]) for n in state_names]
        raw = fn(*[mpmath.mpf(v) for v in [qv, uv, ev, av] + sv])
        vals = [to_float(v) for v in raw]
        if None in vals:
            rejected += 1
            continue
        force, rvals = vals[0], vals[1:1 + nr]
        lo, lp = vals[1 + nr:4 + nr], vals[4 + nr:7 + nr]
        Qv = vals[7 + nr]
        iv = dict(zip(inter, vals[8 + nr:]))
        f_ind, r_ind = independent_mt(fname, params, qv, uv, ev, av,
                                      sv[0] if sv else None, cc)
        worst = max(worst, rel(force, float(f_ind)),
                    *[rel(a, float(b)) for a, b in zip(rvals, r_ind)])
        worst_q = max(worst_q, rel(Qv, force), rel(lp[0], force),
                      rel(lo[0], -force), abs(lp[1]), abs(lp[2]))
        samples.append({
            "q": qv, "u": uv, "e": ev, "a": av,
            "state": dict(zip(state_names, sv)),
            "force": force, "rhs": rvals,
            "load_on_O": lo, "load_on_P": lp, "Q": Qv,
            "intermediates": iv,
        })
    print(f"  {fname} {set_name}: rejected {rejected}, independent check "
          f"{worst:.2e}, Q-force {worst_q:.2e}", flush=True)
    assert worst < 1e-9, worst
    assert worst_q < 1e-14, worst_q
    block = {
        "parameters": dict(params),
        "force": str(m.force),
        "rhs": strs(rhs),
        "M": str(m.M),
        "load_on_O": [str(c) for c in load_O],
        "load_on_P": [str(c) for c in load_P],
        "Q": str(Q),
        "substitution": "Derivative(q(t), t) -> u (LinearPathway.extension_velocity "
                        "differentiates the length, it ignores P.set_vel)",
        "sampling": {"q": [lTs + 0.6 * lMo, lTs + 1.4 * lMo], "u": [-0.5, 0.5],
                     "e": [0.0, 1.0], "a": [0.05, 1.0],
                     **{n: list(STATE_RANGES[n]) for n in state_names},
                     "draw_order": ["q", "u", "e", "a"] + state_names,
                     "rng": f"random.Random({SEED + k}).uniform",
                     "rejection": "draw discarded when any output is complex or "
                                  "not finite as a float64"},
        "rejected_draws": rejected,
        "independent_check_max_rel_diff": worst,
        "Q_minus_force_max_rel_diff": worst_q,
        "samples": samples,
    }
    return m, block


MT_NOTES = [
    "force = -F_T (SymPy pathway forces are expansile, musculotendon force is "
    "contractile): negative when the tendon pulls.",
    "load_on_P = force*(P-O)/|P-O| = force*q/sqrt(q**2)*N.x, load_on_O = -load_on_P; "
    "Q = load_on_P . N.x = force for q > 0 (checked sample by sample).",
    "LinearPathway.extension_velocity is d/dt of the length "
    "(sqrt(q**2)*Derivative(q, t)/q); P.set_vel(N, u*N.x) is not used, so "
    "Derivative(q(t), t) is replaced by u for evaluation.",
    "fiber_damping_coefficient (beta) only enters RIGID_TENDON "
    "(F_M_tilde = a*fl_M_act*fv_M + fl_M_pas + beta*v_M_tilde); the elastic "
    "FIBER_LENGTH_EXPLICIT and TENDON_FORCE_EXPLICIT formulations ignore it.",
    "FIBER_LENGTH_EXPLICIT and TENDON_FORCE_EXPLICIT divide by a*fl_M_act "
    "(fv_M = (F_M_tilde - fl_M_pas)/(a*fl_M_act)) and then apply the inverse "
    "force-velocity curve (sinh), so rhs[0] is singular at a = 0 and grows "
    "like exp(|fv_M - 0.886|/0.318); with states drawn independently of q "
    "many samples are huge (up to ~1e289) and draws overflowing float64 are "
    "rejected (see rejected_draws; intermediates._fv_M tells which samples are "
    "inside the curve's usual range).",
    "Passing the six parameters as Python floats makes .constants / .p raise "
    "AttributeError ('float' object has no attribute 'is_number'); with "
    "sympy.Float parameters .constants is empty.",
    "Fully symbolic MusculotendonDeGroote2016 (curve constants as symbols) with "
    "TENDON_FORCE_EXPLICIT: rhs()[0] still contains Derivative(F_T_tilde_m(t), t) "
    "(the subs of d l_T_tilde/dt by v_T_tilde fails to match), i.e. it is "
    "not usable; with_defaults (numeric curve constants) is correct.",
    "FIBER_LENGTH_IMPLICIT and TENDON_FORCE_IMPLICIT raise NotImplementedError "
    "in the constructor.",
    "MusculotendonDeGroote2016.with_defaults takes the activation as the third "
    "positional argument / keyword activation_dynamics (not activation).",
]


def part_musculotendon():
    sig = inspect.signature(MusculotendonDeGroote2016.with_defaults)
    out = {
        "pathway": "N = ReferenceFrame('N'); O fixed (O.set_vel(N, 0)); "
                   "P = O.locatenew('P', q*N.x); P.set_vel(N, u*N.x); "
                   "LinearPathway(O, P)",
        "kinematics": "q, u = dynamicsymbols('q u'); u = q'. pathway.length = "
                      f"{PATHWAY.length}, pathway.extension_velocity = "
                      f"{PATHWAY.extension_velocity}",
        "generalized_force": "Q = load_on_P . dP_vel/du + load_on_O . dO_vel/du "
                             "= load_on_P . N.x (load_on_P = force*(P-O)/|P-O|)",
        "constructor": 'MusculotendonDeGroote2016.with_defaults("m", pathway, '
                       'FirstOrderActivationDeGroote2016.with_defaults("m"), '
                       'musculotendon_dynamics=F, <six parameters as Python floats>)',
        "with_defaults_signature": {
            k: (str(v.default) if v.default is not inspect.Parameter.empty else None)
            for k, v in sig.parameters.items()},
        "parameter_sets": PARAM_SETS,
        "notes": MT_NOTES,
    }
    k = 10
    for fname in FORMULATIONS:
        formulation = getattr(MusculotendonFormulation, fname)
        entry = {"value": int(formulation)}
        out[fname] = entry
        try:
            m = build(formulation, PARAM_SETS["constants_set_1"])
        except Exception as exc:  # noqa: BLE001
            entry["error"] = f"{type(exc).__name__}: {exc}".rstrip(": ")
            entry["error_stage"] = "MusculotendonDeGroote2016.with_defaults (constructor)"
            print(f"  {fname}: {entry['error']}", flush=True)
            continue
        entry["x"] = strs(m.x)
        entry["r"] = strs(m.r)
        entry["constants_numeric_python_floats"] = try_str_list(lambda: m.constants)
        entry["constants_numeric_sympy_floats"] = try_str_list(
            lambda: build(formulation, PARAM_SETS["constants_set_1"], False).constants)
        entry["constants_with_defaults_symbolic_parameters"] = try_str_list(
            lambda: MusculotendonDeGroote2016.with_defaults(
                "m", PATHWAY, FirstOrderActivationDeGroote2016.with_defaults("m"),
                musculotendon_dynamics=formulation, maximal_fiber_velocity=None,
                optimal_pennation_angle=None, fiber_damping_coefficient=None).constants)
        full = MusculotendonDeGroote2016(
            "m", PATHWAY, FirstOrderActivationDeGroote2016("m"),
            musculotendon_dynamics=formulation)
        entry["constants_fully_symbolic"] = strs(full.constants)
        full_rhs = full.rhs()
        entry["fully_symbolic_force"] = str(full.force)
        entry["fully_symbolic_rhs"] = strs(full_rhs)
        own = [s.diff(t) for s in full.x]
        entry["fully_symbolic_rhs_has_state_derivative"] = any(
            r.has(d) for r in full_rhs for d in own)
        entry["public_attributes"] = public_attributes(m)
        entry["private_intermediates"] = private_intermediates(m)
        for set_name, params in PARAM_SETS.items():
            _, block = mt_set(fname, formulation, set_name, params, k)
            k += 1
            entry[set_name] = block
    return out


def main():
    mpmath.mp.dps = DPS
    data = {
        "generator": "tests/reference/sympy_biomechanics.py",
        "sympy_version": sp.__version__,
        "python_version": sys.version.split()[0],
        "dps": DPS,
        "seed": SEED,
    }
    data["curves"] = part_curves()
    data["activation"], data["zeroth_order"] = part_activation()
    data["musculotendon"] = part_musculotendon()
    os.makedirs(OUT_DIR, exist_ok=True)
    path = os.path.join(OUT_DIR, "degroote.json")
    with open(path, "w") as fh:
        json.dump(data, fh, indent=1, allow_nan=False)
        fh.write("\n")
    print(f"wrote {path}", flush=True)


if __name__ == "__main__":
    main()
