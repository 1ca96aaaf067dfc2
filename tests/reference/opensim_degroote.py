"""OpenSim 4.6 DeGrooteFregly2016Muscle versus SymPy 1.14's De Groote 2016 curves.

Writes tests/reference/biomechanics/opensim_degroote.json.

Rerun (from the repository root; a few seconds):

    python3 tests/reference/opensim_degroote.py

Requires opensim==4.6 (PyPI wheel), sympy==1.14.0 (mpmath ships with it).
Deterministic: fixed linspaces, and random.Random(SEED + k) with a fixed k
per block for the musculotendon and activation samples.

What is compared
----------------
1. Curves.  Each SymPy curve class (sympy.physics.biomechanics)
   `.with_defaults(x)` is evaluated with mpmath at DPS = 40 digits (every
   sympy.Float widened keeping its binary value, then doit(deep=True), then
   lambdify(modules="mpmath"); the same recipe as sympy_biomechanics.py, on
   the same 200-point linspaces over the same domains as degroote.json) and
   rounded to a float.  OpenSim's value is the DeGrooteFregly2016Muscle
   method named in "opensim_method", called on a default-constructed muscle
   after finalizeFromProperties() (double precision, in C++).  Derivatives
   are compared the same way (SymPy d/dx of the curve versus OpenSim's
   *Derivative methods).  OpenSim has no inverse of the passive
   force-length curve: its "OpenSim" column there is the root (bisection to
   adjacent doubles, in Python floats) of calcPassiveForceMultiplier(l) = y.
   Where the SymPy curve's functional form can carry OpenSim's constants
   (all but the passive curve and its inverse/derivative), the SymPy class is
   also evaluated with OpenSim's constants ("sympy_with_opensim_constants")
   to show that the forms are identical and only the constants differ.
2. Defaults: OpenSim's property defaults and hard-coded curve constants,
   beside the SymPy constants they correspond to.
3. Rigid-tendon musculotendon force.  A tiny OpenSim model (a 1 kg block on
   a SliderJoint along ground x, muscle path from the ground origin to the
   block origin, so path length = q, lengthening speed = u) with
   ignore_tendon_compliance = true; activation is set as the state variable;
   after realizeDynamics the tendon force is muscle.getTendonForce(s).  SymPy's
   value is -MusculotendonDeGroote2016.with_defaults(...,
   RIGID_TENDON).force on the pathway used in sympy_biomechanics.py
   (LinearPathway(O, P), P = O + q N.x), with Derivative(q, t) -> u, at the
   same (q, u, a), with SymPy's maximal_fiber_velocity =
   OpenSim's max_contraction_velocity * optimal_fiber_length (SymPy's is in
   m/s, OpenSim's in optimal fiber lengths per second).  The samples are drawn
   in (a, normalized fiber length, normalized fiber velocity) and mapped to
   (q, u) exactly (l_M = l~ l_opt, q = l_T_slack + sqrt(l_M^2 - w^2),
   w = l_opt sin(alpha_opt), u = v~ v_max / cos(alpha)).  A third column
   "formula_opensim_curves" is F_max (a fl_act fv + fl_pas + beta v~) cos(alpha)
   with OpenSim's own curve methods and OpenSim's (true) pennation angle:
   it checks that OpenSim combines the curves by exactly that formula.
   "formula_sympy_curves_current_cos_alpha" is the same formula with SymPy's
   default curves and the current cos(alpha): equal to SymPy's RIGID_TENDON
   force without pennation, and different with pennation because SymPy's
   RIGID_TENDON multiplies by cos(alpha_opt).
4. Activation dynamics (small extra): OpenSim's d(activation)/dt (model
   with one control, realizeAcceleration) versus SymPy's
   FirstOrderActivationDeGroote2016.with_defaults rhs and versus the SymPy
   class with OpenSim's constants (smoothing b = activation_dynamics_smoothing).

Layout of opensim_degroote.json
-------------------------------
{
 "generator", "opensim_version", "opensim_version_string", "sympy_version",
 "python_version", "dps", "seed",
 "curves": {
   "<name>": {
     "sympy_class": str, "sympy_expression": str (with_defaults(x).doit()),
     "opensim_method": str, "opensim_formula": str,
     "domain": [lo, hi], "points": [[x, sympy, opensim], ...]  (200),
     "max_abs_diff": float, "argmax_x": float,
     "coincide": bool (max_abs_diff <= 1e-12), "why": str,
     "sympy_with_opensim_constants": {"constants": {...}, "values": [...],
        "max_abs_diff_vs_opensim": float} (where the form allows),
     "key_points": {...}
   }, ...
 },
 "active_force_width_scale_check": {...},
 "defaults": {"opensim_properties": {...}, "opensim_curve_constants": {...},
              "sympy_constants": {...}, "correspondence": [...]},
 "rigid_tendon_force": {"description", "parameter_sets": {name: {
     "opensim_properties", "sympy_parameters", "points": [{"a", "l_M_tilde",
     "v_M_tilde", "q", "u", "sympy_F_T", "opensim_F_T",
     "formula_opensim_curves", "formula_sympy_curves_current_cos_alpha",
     "opensim_l_M_tilde", "opensim_v_M_tilde", "opensim_pennation_angle",
     "opensim_actuation"}], "max_abs_diff_sympy_vs_opensim",
     "max_abs_diff_formula_vs_opensim", ...}}},
 "activation_dynamics": {...},
 "summary": str
}
"""

import json
import math
import os
import random
import sys

import mpmath
import opensim as osim
import sympy as sp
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
)
from sympy.physics.mechanics import LinearPathway, Point, ReferenceFrame, dynamicsymbols

SEED = 20270521
DPS = 40
N_CURVE = 200
COINCIDE_TOL = 1e-12
OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "biomechanics",
                   "opensim_degroote.json")

assert sp.__version__ == "1.14.0", sp.__version__
assert osim.__version__.startswith("4.6"), osim.__version__
mpmath.mp.dps = DPS
t = dynamicsymbols._t
X = sp.Symbol("x")


# ----------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------

def widen(expr):
    """Widen every Float to DPS digits (binary value kept), then doit()."""
    expr = sp.sympify(expr)
    rep = {f: sp.Float(f, DPS) for f in expr.atoms(sp.Float)}
    return expr.xreplace(rep).doit(deep=True)


def linspace(lo, hi, n):
    return [lo + (hi - lo) * i / (n - 1) for i in range(n)]


def to_float(v):
    if isinstance(v, mpmath.mpc):
        assert abs(v.imag) < 1e-30 * (1 + abs(v.real)), v
        v = v.real
    f = float(v)
    assert math.isfinite(f), v
    return f


def sympy_fn(expr, args):
    fn = sp.lambdify(args, widen(expr), modules="mpmath")
    return lambda *vals: to_float(fn(*[mpmath.mpf(v) for v in vals]))


def default_muscle():
    m = osim.DeGrooteFregly2016Muscle()
    m.finalizeFromProperties()
    return m


MUSCLE = default_muscle()
FV = osim.DeGrooteFregly2016Muscle  # force-velocity methods are static

# OpenSim 4.6 hard-coded constants (DeGrooteFregly2016Muscle.h); checked
# against the methods below (check_opensim_constants).
OS_B = [0.8150671134243542, 1.055033428970575, 0.162384573599574, 0.063303448465465,
        0.433004984392647, 0.716775413397760, -0.029947116970696, 0.200356847296188,
        0.1, 1.0, 0.353553390593274, 0.0]
OS_KPE = 4.0
OS_C = {"c1": 0.2, "c2": 1.0, "c3": 0.2}
OS_D = {"d1": -0.3211346127989808, "d2": -8.149, "d3": -0.374, "d4": 0.8825327733249912}
OS_MIN_NORM_FIBER_LENGTH = MUSCLE.getMinNormalizedFiberLength()
OS_E_T = MUSCLE.get_tendon_strain_at_one_norm_force()
OS_E0 = MUSCLE.get_passive_fiber_strain_at_one_norm_force()
OS_KT = math.log((1.0 + OS_C["c3"]) / OS_C["c1"]) / (1.0 + OS_E_T - OS_C["c2"])

# SymPy-form constants equal to OpenSim's (same functional form)
OSC_TENDON = [OS_C["c1"], OS_C["c2"], OS_C["c3"], OS_KT]
OSC_ACTIVE = OS_B
OSC_FV = [OS_D["d1"], OS_D["d2"], OS_D["d3"], OS_D["d4"]]


def os_passive_inverse(y):
    """Root of OpenSim's calcPassiveForceMultiplier(l) = y (bisection)."""
    lo, hi = OS_MIN_NORM_FIBER_LENGTH, 3.0
    assert MUSCLE.calcPassiveForceMultiplier(lo) <= y <= MUSCLE.calcPassiveForceMultiplier(hi)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if MUSCLE.calcPassiveForceMultiplier(mid) < y:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def check_opensim_constants():
    """The hard-coded constants above reproduce OpenSim's methods."""
    worst = 0.0
    for l in linspace(0.3, 1.9, 57):
        xs = l
        act = sum(OS_B[4 * k] * math.exp(-0.5 * (xs - OS_B[4 * k + 1]) ** 2
                                          / (OS_B[4 * k + 2] + OS_B[4 * k + 3] * xs) ** 2)
                  for k in range(3))
        worst = max(worst, abs(act - MUSCLE.calcActiveForceLengthMultiplier(l)))
        off = math.exp(OS_KPE * (OS_MIN_NORM_FIBER_LENGTH - 1.0) / OS_E0)
        pas = (math.exp(OS_KPE * (l - 1.0) / OS_E0) - off) / (math.exp(OS_KPE) - off)
        worst = max(worst, abs(pas - MUSCLE.calcPassiveForceMultiplier(l)))
    for lt in linspace(0.95, 1.1, 31):
        ten = OS_C["c1"] * math.exp(OS_KT * (lt - OS_C["c2"])) - OS_C["c3"]
        worst = max(worst, abs(ten - MUSCLE.calcTendonForceMultiplier(lt)))
    for v in linspace(-1.0, 1.0, 41):
        w = OS_D["d2"] * v + OS_D["d3"]
        fv = OS_D["d1"] * math.log(w + math.sqrt(w * w + 1.0)) + OS_D["d4"]
        worst = max(worst, abs(fv - FV.calcForceVelocityMultiplier(v)))
    assert worst < 1e-14, worst
    return worst


# ----------------------------------------------------------------------------
# Part 1: curves
# ----------------------------------------------------------------------------

CURVES = [
    # name, sympy class, domain, opensim method name, opensim callable,
    # derivative?, opensim constants in SymPy form (or None), formula, why
    dict(name="TendonForceLengthDeGroote2016", cls=TendonForceLengthDeGroote2016,
         domain=(0.95, 1.1), method="calcTendonForceMultiplier",
         f=MUSCLE.calcTendonForceMultiplier, osc=OSC_TENDON,
         formula="c1*exp(kT*(l_T_tilde - c2)) - c3, c1 = 0.2, c2 = 1.0, c3 = 0.2, "
                 "kT = ln((1 + c3)/c1)/(1 + tendon_strain_at_one_norm_force - c2)",
         why="Same form c0*exp(c3*(l - c1)) - c2, different constants: SymPy uses the "
             "paper's c0 = 0.2, c1 = 0.995, c2 = 0.25 with c3 = kT = "
             "ln((1 + c2)/c0)/(1 + 0.049 - c1) = 33.9367; OpenSim replaces c1 = 0.995 by "
             "1.0 and c2 = 0.25 by 0.2 (so the curve is 0 at l_T~ = 1 and tends to -0.2), "
             "and derives kT = ln(1.2/0.2)/0.049 = 36.5665 from "
             "tendon_strain_at_one_norm_force = 0.049.  Both pass through (1.049, 1).  "
             "SymPy's class with OpenSim's constants reproduces OpenSim to rounding."),
    dict(name="TendonForceLengthInverseDeGroote2016", cls=TendonForceLengthInverseDeGroote2016,
         domain=(0.0, 1.5), method="calcTendonForceLengthInverseCurve",
         f=MUSCLE.calcTendonForceLengthInverseCurve, osc=OSC_TENDON,
         formula="ln((fl_T + c3)/c1)/kT + c2",
         why="Inverse of the tendon curve; differs for the same reason (c1 0.995 vs "
             "1.0, c2 0.25 vs 0.2, kT 33.937 vs 36.566).  Identical with OpenSim's "
             "constants."),
    dict(name="FiberForceLengthPassiveDeGroote2016", cls=FiberForceLengthPassiveDeGroote2016,
         domain=(0.5, 1.8), method="calcPassiveForceMultiplier",
         f=MUSCLE.calcPassiveForceMultiplier, osc=None,
         formula="(exp(kPE*(l - 1)/e0) - exp(kPE*(l_min - 1)/e0)) / "
                 "(exp(kPE) - exp(kPE*(l_min - 1)/e0)), kPE = 4, "
                 "e0 = passive_fiber_strain_at_one_norm_force = 0.6, "
                 "l_min = getMinNormalizedFiberLength() = 0.2",
         why="Same kPE = 4 (SymPy c1) and e0 = 0.6 (SymPy c0), but OpenSim shifts the "
             "curve so it is 0 at the minimum normalized fiber length 0.2 (SymPy's is "
             "0 at l_M~ = 1 and negative below it, down to -1/(e^4 - 1) = -0.01866); "
             "both pass through (1 + e0, 1) = (1.6, 1).  SymPy - OpenSim = "
             "(1 - o)(E - e^4)/((e^4 - o)(e^4 - 1)), E = exp(kPE (l - 1)/e0), "
             "o = exp(kPE (0.2 - 1)/e0) = 0.00483: linear in E, about -0.0186 at "
             "l = 0.5, 0 at l = 1.6 and +0.0519 at l = 1.8 (the end of the domain, "
             "where the max |diff| is).  Not expressible with SymPy's two "
             "constants."),
    dict(name="FiberForceLengthPassiveInverseDeGroote2016",
         cls=FiberForceLengthPassiveInverseDeGroote2016,
         domain=(0.0, 2.0), method="none (bisection root of calcPassiveForceMultiplier)",
         f=os_passive_inverse, osc=None,
         formula="root l of calcPassiveForceMultiplier(l) = fl_M_pas",
         why="OpenSim has no passive inverse method; the root of OpenSim's (shifted) "
             "passive curve differs from SymPy's inverse because of the shift (at "
             "fl_M_pas = 0 OpenSim gives 0.2, SymPy 1.0)."),
    dict(name="FiberForceLengthActiveDeGroote2016", cls=FiberForceLengthActiveDeGroote2016,
         domain=(0.3, 1.9), method="calcActiveForceLengthMultiplier",
         f=MUSCLE.calcActiveForceLengthMultiplier, osc=OSC_ACTIVE,
         formula="sum_k b1k*exp(-0.5*(x - b2k)^2/(b3k + b4k*x)^2), "
                 "x = (l - 1)/active_force_width_scale + 1",
         why="Same three-Gaussian form; SymPy uses the paper's rounded constants "
             "(0.814, 1.06, 0.162, 0.0633, 0.433, 0.717, -0.0299, 0.2, 0.1, 1.0, "
             "0.354, 0.0), OpenSim the full-precision ones from the simtk.org "
             "optcntrlmuscle code with b11 re-solved so that f(1) = 1 (b11 = "
             "0.81507, b21 = 1.05503, ..., b33 = 0.5*sqrt(0.5) = 0.353553).  SymPy's "
             "f(1) = 0.99414...  With active_force_width_scale = 1 (default) the "
             "scaling is the identity.  SymPy's class with OpenSim's constants "
             "reproduces OpenSim to rounding."),
    dict(name="FiberForceVelocityDeGroote2016", cls=FiberForceVelocityDeGroote2016,
         domain=(-1.0, 1.0), method="calcForceVelocityMultiplier (static)",
         f=FV.calcForceVelocityMultiplier, osc=OSC_FV,
         formula="d1*ln(d2*v + d3 + sqrt((d2*v + d3)^2 + 1)) + d4",
         why="Same asinh form; d2 = -8.149 and d3 = -0.374 are SymPy's c1, c2, but "
             "OpenSim re-solved d1 = -0.32113461 (SymPy c0 = -0.318) and d4 = "
             "0.88253277 (SymPy c3 = 0.886) so the curve passes exactly through "
             "(-1, 0) and (0, 1); SymPy's gives fv(0) = 1.00232 and fv(-1) = "
             "0.01208 (fv(1) = 1.78891 vs 1.79434).  Identical with OpenSim's constants."),
    dict(name="FiberForceVelocityInverseDeGroote2016", cls=FiberForceVelocityInverseDeGroote2016,
         domain=(0.1, 1.7), method="calcForceVelocityInverseCurve (static)",
         f=FV.calcForceVelocityInverseCurve, osc=OSC_FV,
         formula="(sinh((fv - d4)/d1) - d3)/d2",
         why="Inverse of the force-velocity curve, differing through d1, d4 as "
             "above.  Identical with OpenSim's constants."),
]

DERIVATIVES = [
    dict(name="TendonForceLengthDeGroote2016_derivative", cls=TendonForceLengthDeGroote2016,
         domain=(0.95, 1.1), method="calcTendonForceMultiplierDerivative",
         f=MUSCLE.calcTendonForceMultiplierDerivative, osc=OSC_TENDON,
         formula="c1*kT*exp(kT*(l_T_tilde - c2))",
         why="d/dl of the tendon curve; differs through c1 (0.995 vs 1.0) and kT "
             "(33.937 vs 36.566)."),
    dict(name="FiberForceLengthPassiveDeGroote2016_derivative",
         cls=FiberForceLengthPassiveDeGroote2016,
         domain=(0.5, 1.8), method="calcPassiveForceMultiplierDerivative",
         f=MUSCLE.calcPassiveForceMultiplierDerivative, osc=None,
         formula="kPE*exp(kPE*(l - 1)/e0)/(e0*(exp(kPE) - exp(kPE*(l_min - 1)/e0)))",
         why="The shift only changes the denominator (e^4 - 1 vs e^4 - o), so the "
             "derivatives differ by the factor (e^4 - 1)/(e^4 - o) = 0.981771..."),
    dict(name="FiberForceLengthActiveDeGroote2016_derivative",
         cls=FiberForceLengthActiveDeGroote2016,
         domain=(0.3, 1.9), method="calcActiveForceLengthMultiplierDerivative",
         f=MUSCLE.calcActiveForceLengthMultiplierDerivative, osc=OSC_ACTIVE,
         formula="d/dl of the active curve",
         why="Constants differ as for the active curve."),
]


def curve_entry(spec, derivative=False):
    cls = spec["cls"]
    obj = cls.with_defaults(X)
    expr = sp.diff(obj, X) if derivative else obj
    f_sp = sympy_fn(expr, [X])
    f_os = spec["f"]
    f_spo = None
    if spec["osc"] is not None:
        obj_o = cls(X, *[sp.Float(c) for c in spec["osc"]])
        f_spo = sympy_fn(sp.diff(obj_o, X) if derivative else obj_o, [X])
    lo, hi = spec["domain"]
    pts, spo = [], []
    worst_o = 0.0
    for xv in linspace(lo, hi, N_CURVE):
        ys, yo = f_sp(xv), float(f_os(xv))
        pts.append([xv, ys, yo])
        if f_spo is not None:
            v = f_spo(xv)
            spo.append(v)
            worst_o = max(worst_o, abs(v - yo))
    worst = max(abs(p[1] - p[2]) for p in pts)
    argmax = max(pts, key=lambda p: abs(p[1] - p[2]))[0]
    entry = {
        "sympy_class": cls.__name__ + (" (d/dx)" if derivative else ""),
        "sympy_expression": str(sp.diff(obj.doit(), X) if derivative else obj.doit()),
        "opensim_method": spec["method"],
        "opensim_formula": spec["formula"],
        "domain": [lo, hi],
        "points": pts,
        "max_abs_diff": worst,
        "argmax_x": argmax,
        "coincide": worst <= COINCIDE_TOL,
        "why": spec["why"],
    }
    if f_spo is not None:
        names = ["c%d" % i for i in range(len(spec["osc"]))]
        entry["sympy_with_opensim_constants"] = {
            "constants": dict(zip(names, spec["osc"])),
            "values": spo,
            "max_abs_diff_vs_opensim": worst_o,
            "coincide": worst_o <= COINCIDE_TOL,
        }
    return entry


def key_points():
    sp_fl_T = sympy_fn(TendonForceLengthDeGroote2016.with_defaults(X), [X])
    sp_pas = sympy_fn(FiberForceLengthPassiveDeGroote2016.with_defaults(X), [X])
    sp_act = sympy_fn(FiberForceLengthActiveDeGroote2016.with_defaults(X), [X])
    sp_fv = sympy_fn(FiberForceVelocityDeGroote2016.with_defaults(X), [X])
    M = MUSCLE
    return {
        "TendonForceLengthDeGroote2016": {
            "at_l_T_tilde_1": {"sympy": sp_fl_T(1.0), "opensim": M.calcTendonForceMultiplier(1.0)},
            "at_l_T_tilde_1.049": {"sympy": sp_fl_T(1.049),
                                   "opensim": M.calcTendonForceMultiplier(1.049)},
            "limit_minus_inf": {"sympy": -0.25, "opensim": -OS_C["c3"]},
        },
        "FiberForceLengthPassiveDeGroote2016": {
            "at_0.2": {"sympy": sp_pas(0.2), "opensim": M.calcPassiveForceMultiplier(0.2)},
            "at_1.0": {"sympy": sp_pas(1.0), "opensim": M.calcPassiveForceMultiplier(1.0)},
            "at_1.6": {"sympy": sp_pas(1.6), "opensim": M.calcPassiveForceMultiplier(1.6)},
        },
        "FiberForceLengthActiveDeGroote2016": {
            "at_1.0": {"sympy": sp_act(1.0), "opensim": M.calcActiveForceLengthMultiplier(1.0)},
        },
        "FiberForceVelocityDeGroote2016": {
            "at_-1": {"sympy": sp_fv(-1.0), "opensim": FV.calcForceVelocityMultiplier(-1.0)},
            "at_0": {"sympy": sp_fv(0.0), "opensim": FV.calcForceVelocityMultiplier(0.0)},
            "at_1": {"sympy": sp_fv(1.0), "opensim": FV.calcForceVelocityMultiplier(1.0)},
        },
    }


def width_scale_check():
    """OpenSim active curve with active_force_width_scale s equals the curve
    at x = (l - 1)/s + 1 (checked with SymPy's class and OpenSim's constants)."""
    scale = 1.5
    m = osim.DeGrooteFregly2016Muscle()
    m.set_active_force_width_scale(scale)
    m.finalizeFromProperties()
    f_spo = sympy_fn(FiberForceLengthActiveDeGroote2016(X, *[sp.Float(c) for c in OSC_ACTIVE]), [X])
    pts = []
    for l in linspace(0.3, 1.9, 41):
        pts.append([l, f_spo((l - 1.0) / scale + 1.0), m.calcActiveForceLengthMultiplier(l)])
    return {
        "active_force_width_scale": scale,
        "description": "points [l, SymPy FiberForceLengthActiveDeGroote2016 with OpenSim's "
                       "constants at (l - 1)/scale + 1, OpenSim calcActiveForceLengthMultiplier(l) "
                       "with the scale set]; SymPy has no width-scale parameter",
        "points": pts,
        "max_abs_diff": max(abs(p[1] - p[2]) for p in pts),
    }


def part_curves():
    out = {}
    for spec in CURVES:
        out[spec["name"]] = curve_entry(spec)
    for spec in DERIVATIVES:
        out[spec["name"]] = curve_entry(spec, derivative=True)
    for name, e in out.items():
        extra = e.get("sympy_with_opensim_constants", {}).get("max_abs_diff_vs_opensim")
        print(f"{name:48s} max|sympy-opensim| = {e['max_abs_diff']:.3e}"
              + (f"   with OpenSim constants {extra:.3e}" if extra is not None else ""),
              flush=True)
    return out


# ----------------------------------------------------------------------------
# Part 2: defaults
# ----------------------------------------------------------------------------

def part_defaults():
    m = osim.DeGrooteFregly2016Muscle()
    props = {}
    for name in ["activation_time_constant", "deactivation_time_constant",
                 "activation_dynamics_smoothing", "default_activation",
                 "default_normalized_tendon_force", "active_force_width_scale",
                 "fiber_damping", "passive_fiber_strain_at_one_norm_force",
                 "tendon_strain_at_one_norm_force", "ignore_passive_fiber_force",
                 "ignore_tendon_compliance", "ignore_activation_dynamics",
                 "tendon_compliance_dynamics_mode", "max_contraction_velocity",
                 "max_isometric_force", "optimal_fiber_length", "tendon_slack_length",
                 "pennation_angle_at_optimal", "min_control", "max_control"]:
        props[name] = getattr(m, "get_" + name)()
    sympy_consts = {}
    for cls in [TendonForceLengthDeGroote2016, FiberForceLengthPassiveDeGroote2016,
                FiberForceLengthActiveDeGroote2016, FiberForceVelocityDeGroote2016]:
        obj = cls.with_defaults(X)
        sympy_consts[cls.__name__] = {"c%d" % i: float(c) for i, c in enumerate(obj.args[1:])}
    act = FirstOrderActivationDeGroote2016.with_defaults("m")
    sympy_consts["FirstOrderActivationDeGroote2016"] = {
        "activation_time_constant": float(act.activation_time_constant),
        "deactivation_time_constant": float(act.deactivation_time_constant),
        "smoothing_rate": float(act.smoothing_rate),
    }
    sympy_consts["MusculotendonDeGroote2016.with_defaults"] = {
        "maximal_fiber_velocity": 10.0, "optimal_pennation_angle": 0.0,
        "fiber_damping_coefficient": 0.1,
        "note": "maximal_fiber_velocity is in m/s (v_M~ = v_M/v_M_max)",
    }
    os_consts = {
        "active_b": dict(zip(["b11", "b21", "b31", "b41", "b12", "b22", "b32", "b42",
                              "b13", "b23", "b33", "b43"], OS_B)),
        "passive_kPE": OS_KPE,
        "tendon": dict(OS_C, kT_from_strain=OS_KT,
                       kT_formula="ln((1 + c3)/c1)/(1 + tendon_strain_at_one_norm_force - c2)"),
        "force_velocity": OS_D,
        "min_normalized_fiber_length": MUSCLE.getMinNormalizedFiberLength(),
        "max_normalized_fiber_length": MUSCLE.getMaxNormalizedFiberLength(),
        "min_normalized_tendon_force": MUSCLE.getMinNormalizedTendonForce(),
        "max_normalized_tendon_force": MUSCLE.getMaxNormalizedTendonForce(),
        "source": "static constexpr members of OpenSim/Actuators/DeGrooteFregly2016Muscle.h; "
                  "reproduce the OpenSim 4.6 methods to max |diff| = %r"
                  % check_opensim_constants(),
    }
    corr = [
        {"opensim": "tendon_strain_at_one_norm_force = 0.049 (via kT = ln(6)/0.049 = %r)" % OS_KT,
         "sympy": "TendonForceLengthDeGroote2016 c3 = 33.93669377311689 = "
                  "ln(1.25/0.2)/(1.049 - 0.995): same 0.049 strain at unit force, other c1, c2"},
        {"opensim": "tendon c1 = 0.2, c2 = 1.0, c3 = 0.2 (hard-coded)",
         "sympy": "TendonForceLengthDeGroote2016 c0 = 0.2, c1 = 0.995, c2 = 0.25"},
        {"opensim": "passive_fiber_strain_at_one_norm_force = 0.6",
         "sympy": "FiberForceLengthPassiveDeGroote2016 c0 = 0.6"},
        {"opensim": "kPE = 4.0 (hard-coded)",
         "sympy": "FiberForceLengthPassiveDeGroote2016 c1 = 4.0"},
        {"opensim": "getMinNormalizedFiberLength() = 0.2 (passive curve zero)",
         "sympy": "none (SymPy's passive curve is zero at 1.0)"},
        {"opensim": "b11..b43 (hard-coded, full precision, b11 re-solved for f(1) = 1)",
         "sympy": "FiberForceLengthActiveDeGroote2016 c0..c11 (paper, 3 significant digits)"},
        {"opensim": "active_force_width_scale = 1.0 (x -> (x - 1)/scale + 1)",
         "sympy": "none (equivalent to scale 1)"},
        {"opensim": "d1 = -0.3211346127989808, d2 = -8.149, d3 = -0.374, d4 = 0.8825327733249912",
         "sympy": "FiberForceVelocityDeGroote2016 c0 = -0.318, c1 = -8.149, c2 = -0.374, c3 = 0.886"},
        {"opensim": "fiber_damping = 0.0 (damping force F_max*fiber_damping*v_M~)",
         "sympy": "fiber_damping_coefficient beta = 0.1 (F_M~ += beta*v_M~): same definition, "
                  "other default"},
        {"opensim": "max_contraction_velocity = 10 optimal fiber lengths per second "
                    "(v_M~ = v_M/(10*l_opt))",
         "sympy": "maximal_fiber_velocity = 10 (m/s; v_M~ = v_M/10): equal only when "
                  "optimal_fiber_length = 1 m"},
        {"opensim": "activation_time_constant = 0.015, deactivation_time_constant = 0.06",
         "sympy": "FirstOrderActivationDeGroote2016 tau_a = 0.015, tau_d = 0.060"},
        {"opensim": "activation_dynamics_smoothing = 0.1 (tanh steepness: "
                    "f = 0.5 tanh(0.1 (e - a)))",
         "sympy": "smoothing_rate b = 10 (tanh(10 (e - a))): a 100x different steepness "
                  "(see activation_dynamics)"},
        {"opensim": "pennation_angle_at_optimal = 0; rigid tendon uses the true "
                    "cos(alpha) = l_M,along/l_M",
         "sympy": "optimal_pennation_angle = 0; RIGID_TENDON uses cos(alpha_opt) in "
                  "F_T = F_M cos(alpha) (see rigid_tendon_force)"},
    ]
    return {"opensim_properties": props, "opensim_curve_constants": os_consts,
            "sympy_constants": sympy_consts, "correspondence": corr}


# ----------------------------------------------------------------------------
# Part 3: rigid-tendon musculotendon force
# ----------------------------------------------------------------------------

q, u = dynamicsymbols("q u")
N = ReferenceFrame("N")
O = Point("O")
O.set_vel(N, 0)
P = O.locatenew("P", q * N.x)
P.set_vel(N, u * N.x)
PATHWAY = LinearPathway(O, P)


def make_model(p):
    model = osim.Model()
    model.setName("degroote_slider")
    model.setGravity(osim.Vec3(0))
    body = osim.Body("block", 1.0, osim.Vec3(0), osim.Inertia(1))
    model.addBody(body)
    joint = osim.SliderJoint("slider", model.getGround(), osim.Vec3(0), osim.Vec3(0),
                             body, osim.Vec3(0), osim.Vec3(0))
    model.addJoint(joint)
    m = osim.DeGrooteFregly2016Muscle()
    m.setName("muscle")
    m.set_max_isometric_force(p["F_max"])
    m.set_optimal_fiber_length(p["l_M_opt"])
    m.set_tendon_slack_length(p["l_T_slack"])
    m.set_pennation_angle_at_optimal(p["alpha_opt"])
    m.set_fiber_damping(p["beta"])
    m.set_max_contraction_velocity(p["max_contraction_velocity"])
    m.set_ignore_tendon_compliance(True)
    m.addNewPathPoint("origin", model.getGround(), osim.Vec3(0))
    m.addNewPathPoint("insertion", body, osim.Vec3(0))
    model.addForce(m)
    state = model.initSystem()
    return model, m, state, joint.getCoordinate()


def sympy_rigid_force(p):
    mt = MusculotendonDeGroote2016.with_defaults(
        "m", PATHWAY, FirstOrderActivationDeGroote2016.with_defaults("m"),
        musculotendon_dynamics=MusculotendonFormulation.RIGID_TENDON,
        tendon_slack_length=sp.Float(p["l_T_slack"]),
        peak_isometric_force=sp.Float(p["F_max"]),
        optimal_fiber_length=sp.Float(p["l_M_opt"]),
        maximal_fiber_velocity=sp.Float(p["max_contraction_velocity"] * p["l_M_opt"]),
        optimal_pennation_angle=sp.Float(p["alpha_opt"]),
        fiber_damping_coefficient=sp.Float(p["beta"]))
    qs, us, as_ = sp.symbols("q_s u_s a_s")
    F_T = -mt.force
    F_T = F_T.subs(sp.Derivative(q, t), us).subs({q: qs, mt.a: as_})
    assert F_T.free_symbols <= {qs, us, as_}, F_T.free_symbols
    return sympy_fn(F_T, [qs, us, as_]), str(-mt.force)


RIGID_SETS = [
    ("no_pennation_beta_0.1", dict(F_max=1000.0, l_M_opt=0.1, l_T_slack=0.2, alpha_opt=0.0,
                                   beta=0.1, max_contraction_velocity=10.0), 20),
    ("no_pennation_beta_0", dict(F_max=1000.0, l_M_opt=0.1, l_T_slack=0.2, alpha_opt=0.0,
                                 beta=0.0, max_contraction_velocity=10.0), 15),
    ("pennation_0.2_beta_0.1", dict(F_max=500.0, l_M_opt=0.12, l_T_slack=0.25, alpha_opt=0.2,
                                    beta=0.1, max_contraction_velocity=8.0), 15),
]


def rigid_set(name, p, n, k):
    rng = random.Random(SEED + k)
    model, m, s, coord = make_model(p)
    f_sp, sp_str = sympy_rigid_force(p)
    w = p["l_M_opt"] * math.sin(p["alpha_opt"])
    vmax = p["max_contraction_velocity"] * p["l_M_opt"]
    sp_act = sympy_fn(FiberForceLengthActiveDeGroote2016.with_defaults(X), [X])
    sp_pas = sympy_fn(FiberForceLengthPassiveDeGroote2016.with_defaults(X), [X])
    sp_fv = sympy_fn(FiberForceVelocityDeGroote2016.with_defaults(X), [X])
    pts = []
    for i in range(n):
        a = rng.uniform(0.05, 1.0)
        lt = rng.uniform(0.5, 1.6)
        vt = rng.uniform(-0.95, 0.95)
        l_M = lt * p["l_M_opt"]
        along = math.sqrt(l_M * l_M - w * w)
        cos_a = along / l_M
        qv = p["l_T_slack"] + along
        uv = vt * vmax / cos_a
        coord.setValue(s, qv)
        coord.setSpeedValue(s, uv)
        m.setActivation(s, a)
        model.realizeDynamics(s)
        F_os = m.getTendonForce(s)
        l_os, v_os = m.getNormalizedFiberLength(s), m.getNormalizedFiberVelocity(s)
        alpha_os = m.getPennationAngle(s)
        formula = p["F_max"] * (a * m.calcActiveForceLengthMultiplier(l_os)
                                * FV.calcForceVelocityMultiplier(v_os)
                                + m.calcPassiveForceMultiplier(l_os)
                                + p["beta"] * v_os) * math.cos(alpha_os)
        pts.append({"a": a, "l_M_tilde": lt, "v_M_tilde": vt, "q": qv, "u": uv,
                    "sympy_F_T": f_sp(qv, uv, a), "opensim_F_T": F_os,
                    "formula_opensim_curves": formula,
                    "formula_sympy_curves_current_cos_alpha":
                        p["F_max"] * (a * sp_act(lt) * sp_fv(vt) + sp_pas(lt)
                                      + p["beta"] * vt) * cos_a,
                    "opensim_l_M_tilde": l_os, "opensim_v_M_tilde": v_os,
                    "opensim_pennation_angle": alpha_os,
                    "opensim_actuation": m.getActuation(s)})
    d_sp = [abs(x["sympy_F_T"] - x["opensim_F_T"]) for x in pts]
    d_fo = [abs(x["formula_opensim_curves"] - x["opensim_F_T"]) for x in pts]
    d_in = [max(abs(x["opensim_l_M_tilde"] - x["l_M_tilde"]),
                abs(x["opensim_v_M_tilde"] - x["v_M_tilde"])) for x in pts]
    out = {
        "opensim_properties": dict(max_isometric_force=p["F_max"],
                                   optimal_fiber_length=p["l_M_opt"],
                                   tendon_slack_length=p["l_T_slack"],
                                   pennation_angle_at_optimal=p["alpha_opt"],
                                   fiber_damping=p["beta"],
                                   max_contraction_velocity=p["max_contraction_velocity"],
                                   ignore_tendon_compliance=True),
        "sympy_parameters": dict(tendon_slack_length=p["l_T_slack"],
                                 peak_isometric_force=p["F_max"],
                                 optimal_fiber_length=p["l_M_opt"],
                                 maximal_fiber_velocity=vmax,
                                 optimal_pennation_angle=p["alpha_opt"],
                                 fiber_damping_coefficient=p["beta"]),
        "sympy_F_T_expression": sp_str,
        "points": pts,
        "max_abs_diff_sympy_vs_opensim": max(d_sp),
        "max_rel_diff_sympy_vs_opensim": max(d / max(1.0, abs(x["opensim_F_T"]))
                                             for d, x in zip(d_sp, pts)),
        "max_abs_diff_formula_vs_opensim": max(d_fo),
        "max_abs_diff_opensim_normalized_inputs": max(d_in),
        "max_abs_diff_sympy_vs_formula_sympy_curves_current_cos_alpha":
            max(abs(x["sympy_F_T"] - x["formula_sympy_curves_current_cos_alpha"])
                for x in pts),
        "max_abs_diff_formula_sympy_curves_current_cos_alpha_vs_opensim":
            max(abs(x["formula_sympy_curves_current_cos_alpha"] - x["opensim_F_T"])
                for x in pts),
    }
    print(f"rigid {name:28s} max|sympy-opensim| = {max(d_sp):.3e} N, "
          f"max|formula(OpenSim curves)-opensim| = {max(d_fo):.3e} N, "
          f"max|sympy-formula(SymPy curves, cos alpha)| = "
          f"{out['max_abs_diff_sympy_vs_formula_sympy_curves_current_cos_alpha']:.3e} N",
          flush=True)
    return out


def part_rigid():
    sets = {}
    for k, (name, p, n) in enumerate(RIGID_SETS):
        sets[name] = rigid_set(name, p, n, 10 + k)
    return {
        "description": "OpenSim: slider model (path length q, lengthening speed u), "
                       "DeGrooteFregly2016Muscle with ignore_tendon_compliance = true, "
                       "activation set as state, realizeDynamics, getTendonForce.  SymPy: "
                       "-MusculotendonDeGroote2016.with_defaults(RIGID_TENDON).force on "
                       "LinearPathway(O, P = O + q N.x), Derivative(q, t) -> u, mpmath 40 "
                       "digits; maximal_fiber_velocity = max_contraction_velocity * "
                       "optimal_fiber_length.  formula_opensim_curves = F_max (a fl_act fv + "
                       "fl_pas + beta v~) cos(alpha) from OpenSim's curve methods at "
                       "OpenSim's own normalized length/velocity and pennation angle.",
        "parameter_sets": sets,
        "why_differ": "sympy_F_T and opensim_F_T differ because the curves differ "
                      "(passive shift, active/force-velocity constants).  With pennation "
                      "SymPy's RIGID_TENDON also multiplies by cos(alpha_opt) instead of "
                      "the current cos(alpha) = sqrt(1 - (l_opt sin(alpha_opt)/l_M)^2); "
                      "OpenSim uses the current angle.  The formula column reproduces "
                      "OpenSim to rounding: both compose the curves identically, with "
                      "the damping term F_max*beta*v~ in both.",
    }


# ----------------------------------------------------------------------------
# Part 4: activation dynamics
# ----------------------------------------------------------------------------

def part_activation():
    p = dict(F_max=1000.0, l_M_opt=0.1, l_T_slack=0.2, alpha_opt=0.0, beta=0.0,
             max_contraction_velocity=10.0)
    model, m, s, coord = make_model(p)
    coord.setValue(s, 0.3)
    coord.setSpeedValue(s, 0.0)
    es, as_ = sp.symbols("e_s a_s")
    act_d = FirstOrderActivationDeGroote2016.with_defaults("m")
    rhs_d = act_d.rhs()[0].subs({act_d.e: es, act_d.a: as_})
    f_d = sympy_fn(rhs_d, [es, as_])
    act_o = FirstOrderActivationDeGroote2016(
        "m", activation_time_constant=sp.Float(m.get_activation_time_constant()),
        deactivation_time_constant=sp.Float(m.get_deactivation_time_constant()),
        smoothing_rate=sp.Float(m.get_activation_dynamics_smoothing()))
    rhs_o = act_o.rhs()[0].subs({act_o.e: es, act_o.a: as_})
    f_o = sympy_fn(rhs_o, [es, as_])
    rng = random.Random(SEED + 20)
    pts = []
    for _ in range(20):
        e = rng.uniform(0.0, 1.0)
        a = rng.uniform(0.02, 1.0)
        m.setActivation(s, a)
        model.realizeVelocity(s)
        ctrl = model.updControls(s)
        m.setControls(osim.Vector(1, e), ctrl)
        model.setControls(s, ctrl)
        model.realizeAcceleration(s)
        assert m.getControl(s) == e
        pts.append([e, a, f_d(e, a), f_o(e, a),
                    m.getStateVariableDerivativeValue(s, "activation")])
    dd = max(abs(x[2] - x[4]) for x in pts)
    do = max(abs(x[3] - x[4]) for x in pts)
    print(f"activation: max|sympy defaults - opensim| = {dd:.3e}, "
          f"with smoothing_rate = {m.get_activation_dynamics_smoothing()} : {do:.3e}", flush=True)
    return {
        "description": "points [e, a, SymPy with_defaults rhs (b = 10), SymPy with "
                       "OpenSim's tau_a, tau_d and smoothing_rate = "
                       "activation_dynamics_smoothing, OpenSim d(activation)/dt]",
        "opensim": {"activation_time_constant": m.get_activation_time_constant(),
                    "deactivation_time_constant": m.get_deactivation_time_constant(),
                    "activation_dynamics_smoothing": m.get_activation_dynamics_smoothing()},
        "points": pts,
        "max_abs_diff_sympy_defaults": dd,
        "max_abs_diff_sympy_opensim_constants": do,
        "why": "Same equation da/dt = [f/(tau_a (0.5 + 1.5a)) + (1 - f)(0.5 + 1.5a)/tau_d](e - a), "
               "f = 0.5 + 0.5 tanh(b (e - a)), same time constants; OpenSim's "
               "activation_dynamics_smoothing = 0.1 plays the role of SymPy's b = 10, so "
               "the switch between activation and deactivation is nearly linear in OpenSim.",
    }


# ----------------------------------------------------------------------------

def main():
    curves = part_curves()
    curves_main = [s["name"] for s in CURVES]
    for name in curves_main:
        if name in ("TendonForceLengthDeGroote2016", "FiberForceLengthPassiveDeGroote2016",
                    "FiberForceLengthActiveDeGroote2016", "FiberForceVelocityDeGroote2016"):
            curves[name]["key_points"] = key_points()[name]
    defaults = part_defaults()
    rigid = part_rigid()
    activation = part_activation()
    width = width_scale_check()
    print(f"width scale check max|diff| = {width['max_abs_diff']:.3e}", flush=True)

    coincide = [n for n in curves if curves[n]["coincide"]]
    differ = {n: curves[n]["max_abs_diff"] for n in curves if not curves[n]["coincide"]}
    with_os = {n: curves[n]["sympy_with_opensim_constants"]["max_abs_diff_vs_opensim"]
               for n in curves if "sympy_with_opensim_constants" in curves[n]}
    summary = (
        "With default properties none of the De Groote curves coincide between OpenSim 4.6 "
        "DeGrooteFregly2016Muscle and SymPy 1.14 with_defaults (coinciding at 1e-12: %s).  "
        "Max |SymPy - OpenSim| over the 200-point domains: %s.  Causes: tendon curve: OpenSim "
        "c1 = 1.0, c3 = 0.2 instead of the paper's 0.995, 0.25, kT = ln 6/0.049 = 36.566 instead "
        "of 33.937 (both reach 1 at strain 0.049); passive curve: same kPE = 4 and e0 = 0.6 but "
        "OpenSim shifts it to be 0 at l_M~ = 0.2 (SymPy: 0 at 1.0); active curve: OpenSim uses "
        "full-precision constants with b11 re-solved for f(1) = 1 (SymPy: paper's rounded ones, "
        "f(1) = 0.99414); force-velocity: OpenSim re-solved d1, d4 for fv(-1) = 0, fv(0) = 1.  "
        "The functional forms are identical: SymPy's classes with OpenSim's constants reproduce "
        "the tendon, tendon-inverse, active, force-velocity and force-velocity-inverse curves "
        "(and derivatives) to max |diff| %s.  Rigid tendon: OpenSim's tendon force equals "
        "F_max (a fl_act fv + fl_pas + beta v~) cos(alpha) of its own curves to %.1e N; it "
        "differs from SymPy's RIGID_TENDON force by up to %s N (curves; plus cos(alpha_opt) vs "
        "the current cos(alpha) when pennated: SymPy's own curves with the current cos(alpha) "
        "differ from its RIGID_TENDON force by up to %.3g N at alpha_opt = 0.2).  Defaults: OpenSim fiber_damping = 0 (SymPy "
        "beta = 0.1, same definition), max_contraction_velocity = 10 l_opt/s (SymPy "
        "maximal_fiber_velocity = 10 m/s), activation_dynamics_smoothing = 0.1 where SymPy "
        "uses b = 10 (activation rhs max |diff| %.3g 1/s, %.1e with OpenSim's constants)."
        % (coincide or "none",
           ", ".join("%s %.3g" % (n, v) for n, v in differ.items()),
           ", ".join("%s %.1e" % (n, v) for n, v in with_os.items()),
           max(s_["max_abs_diff_formula_vs_opensim"] for s_ in rigid["parameter_sets"].values()),
           ", ".join("%s %.4g" % (n, s_["max_abs_diff_sympy_vs_opensim"])
                     for n, s_ in rigid["parameter_sets"].items()),
           rigid["parameter_sets"]["pennation_0.2_beta_0.1"][
               "max_abs_diff_sympy_vs_formula_sympy_curves_current_cos_alpha"],
           activation["max_abs_diff_sympy_defaults"],
           activation["max_abs_diff_sympy_opensim_constants"]))

    out = {
        "generator": "tests/reference/opensim_degroote.py",
        "opensim_version": osim.__version__,
        "opensim_version_string": osim.GetVersion(),
        "sympy_version": sp.__version__,
        "python_version": sys.version.split()[0],
        "dps": DPS,
        "seed": SEED,
        "coincide_tolerance": COINCIDE_TOL,
        "curves": curves,
        "active_force_width_scale_check": width,
        "defaults": defaults,
        "rigid_tendon_force": rigid,
        "activation_dynamics": activation,
        "summary": summary,
    }
    with open(OUT, "w") as fh:
        json.dump(out, fh, indent=1)
        fh.write("\n")
    print("wrote", OUT)
    print(summary)


if __name__ == "__main__":
    main()
