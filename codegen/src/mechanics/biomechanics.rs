//! SymPy's `sympy.physics.biomechanics` in the DAG: the De Groote 2016
//! characteristic curves, first-order activation dynamics and the
//! MusculotendonDeGroote2016 force and state equations, with SymPy's
//! constants, names and formulas (including what they ignore: the elastic
//! formulations have no fiber damping, and divide by the activation).

use crate::expr::{Arena, ExprId, Func};

/// The default constants of the curves, as SymPy 1.14 has them.
pub const TENDON_FORCE_LENGTH: [f64; 4] = [0.2, 0.995, 0.25, 33.93669377311689];
pub const FIBER_FORCE_LENGTH_PASSIVE: [f64; 2] = [0.6, 4.0];
pub const FIBER_FORCE_LENGTH_ACTIVE: [f64; 12] = [
    0.814, 1.06, 0.162, 0.0633, 0.433, 0.717, -0.0299, 0.2, 0.1, 1.0, 0.354, 0.0,
];
/// (−0.318 is SymPy's constant, not 1/π.)
#[allow(clippy::approx_constant)]
pub const FIBER_FORCE_VELOCITY: [f64; 4] = [-0.318, -8.149, -0.374, 0.886];

/// SymPy's activation defaults: τ_a, τ_d, b.
pub const ACTIVATION_DEFAULTS: [f64; 3] = [0.015, 0.060, 10.0];

/// A characteristic curve by its SymPy class name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Curve {
    TendonForceLength,
    TendonForceLengthInverse,
    FiberForceLengthPassive,
    FiberForceLengthPassiveInverse,
    FiberForceLengthActive,
    FiberForceVelocity,
    FiberForceVelocityInverse,
}

impl Curve {
    pub const ALL: [Curve; 7] = [
        Curve::TendonForceLength,
        Curve::TendonForceLengthInverse,
        Curve::FiberForceLengthPassive,
        Curve::FiberForceLengthPassiveInverse,
        Curve::FiberForceLengthActive,
        Curve::FiberForceVelocity,
        Curve::FiberForceVelocityInverse,
    ];

    /// SymPy's class name.
    pub fn name(self) -> &'static str {
        match self {
            Curve::TendonForceLength => "TendonForceLengthDeGroote2016",
            Curve::TendonForceLengthInverse => "TendonForceLengthInverseDeGroote2016",
            Curve::FiberForceLengthPassive => "FiberForceLengthPassiveDeGroote2016",
            Curve::FiberForceLengthPassiveInverse => "FiberForceLengthPassiveInverseDeGroote2016",
            Curve::FiberForceLengthActive => "FiberForceLengthActiveDeGroote2016",
            Curve::FiberForceVelocity => "FiberForceVelocityDeGroote2016",
            Curve::FiberForceVelocityInverse => "FiberForceVelocityInverseDeGroote2016",
        }
    }

    pub fn from_name(name: &str) -> Option<Curve> {
        Curve::ALL.into_iter().find(|c| c.name() == name)
    }

    /// The curve at `x` with SymPy's default constants.
    pub fn apply(self, a: &mut Arena, x: ExprId) -> ExprId {
        let k = |a: &mut Arena, v: f64| a.float(v);
        match self {
            Curve::TendonForceLength => {
                // c0 exp(c3 (x − c1)) − c2
                let [c0, c1, c2, c3] = TENDON_FORCE_LENGTH.map(|v| k(a, v));
                let d = a.sub(x, c1);
                let arg = a.mul2(c3, d);
                let e = a.func(Func::Exp, arg);
                let t = a.mul2(c0, e);
                a.sub(t, c2)
            }
            Curve::TendonForceLengthInverse => {
                // ln((x + c2)/c0)/c3 + c1
                let [c0, c1, c2, c3] = TENDON_FORCE_LENGTH.map(|v| k(a, v));
                let s = a.add2(x, c2);
                let q = a.div(s, c0);
                let l = a.func(Func::Ln, q);
                let t = a.div(l, c3);
                a.add2(t, c1)
            }
            Curve::FiberForceLengthPassive => {
                // (exp(c1 (x − 1)/c0) − 1)/(exp(c1) − 1)
                let [c0, c1] = FIBER_FORCE_LENGTH_PASSIVE.map(|v| k(a, v));
                let one = a.one();
                let d = a.sub(x, one);
                let num = a.mul2(c1, d);
                let arg = a.div(num, c0);
                let e = a.func(Func::Exp, arg);
                let top = a.sub(e, one);
                let ec1 = a.func(Func::Exp, c1);
                let bottom = a.sub(ec1, one);
                a.div(top, bottom)
            }
            Curve::FiberForceLengthPassiveInverse => {
                // c0 ln((exp(c1) − 1) x + 1)/c1 + 1
                let [c0, c1] = FIBER_FORCE_LENGTH_PASSIVE.map(|v| k(a, v));
                let one = a.one();
                let ec1 = a.func(Func::Exp, c1);
                let m = a.sub(ec1, one);
                let mx = a.mul2(m, x);
                let s = a.add2(mx, one);
                let l = a.func(Func::Ln, s);
                let t = a.mul2(c0, l);
                let t = a.div(t, c1);
                a.add2(t, one)
            }
            Curve::FiberForceLengthActive => {
                // Σ c_{4k} exp(−(x − c_{4k+1})² / (2 (c_{4k+2} + c_{4k+3} x)²))
                let c = FIBER_FORCE_LENGTH_ACTIVE.map(|v| k(a, v));
                let mut terms = Vec::new();
                for g in 0..3 {
                    let (h, m, w0, w1) = (c[4 * g], c[4 * g + 1], c[4 * g + 2], c[4 * g + 3]);
                    let d = a.sub(x, m);
                    let d2 = a.powi(d, 2);
                    let wx = a.mul2(w1, x);
                    let w = a.add2(w0, wx);
                    let w2 = a.powi(w, 2);
                    let two = a.int(2);
                    let den = a.mul2(two, w2);
                    let q = a.div(d2, den);
                    let arg = a.neg(q);
                    let e = a.func(Func::Exp, arg);
                    terms.push(a.mul2(h, e));
                }
                a.add(&terms)
            }
            Curve::FiberForceVelocity => {
                // c0 ln(c1 x + c2 + sqrt((c1 x + c2)² + 1)) + c3
                let [c0, c1, c2, c3] = FIBER_FORCE_VELOCITY.map(|v| k(a, v));
                let cx = a.mul2(c1, x);
                let s = a.add2(cx, c2);
                let s2 = a.powi(s, 2);
                let one = a.one();
                let r = a.add2(s2, one);
                let r = a.sqrt(r);
                let arg = a.add2(s, r);
                let l = a.func(Func::Ln, arg);
                let t = a.mul2(c0, l);
                a.add2(t, c3)
            }
            Curve::FiberForceVelocityInverse => {
                // (sinh((x − c3)/c0) − c2)/c1
                let [c0, c1, c2, c3] = FIBER_FORCE_VELOCITY.map(|v| k(a, v));
                let d = a.sub(x, c3);
                let q = a.div(d, c0);
                let sh = a.func(Func::Sinh, q);
                let t = a.sub(sh, c2);
                a.div(t, c1)
            }
        }
    }
}

/// ȧ of SymPy's FirstOrderActivationDeGroote2016 at activation `a` and
/// excitation `e`, with time constants τ_a, τ_d and smoothing rate b.
pub fn first_order_activation_rate(
    ar: &mut Arena,
    a: ExprId,
    e: ExprId,
    [tau_a, tau_d, b]: [ExprId; 3],
) -> ExprId {
    let half = ar.rational(crate::expr::Rational::HALF);
    let ea = ar.sub(e, a);
    let bea = ar.mul2(b, ea);
    let th = ar.func(Func::Tanh, bea);
    let th_half = ar.mul2(half, th);
    let up = ar.add2(half, th_half); // ½ + tanh/2
    let down = ar.sub(half, th_half); // ½ − tanh/2
    let three = ar.int(3);
    let a3 = ar.mul2(three, a);
    let a32 = ar.mul2(half, a3);
    let s = ar.add2(half, a32); // ½ + 3a/2
    let ta_s = ar.mul2(tau_a, s);
    let act = ar.div(up, ta_s);
    let ds = ar.mul2(down, s);
    let deact = ar.div(ds, tau_d);
    let sum = ar.add2(act, deact);
    ar.mul2(sum, ea)
}

/// How a musculotendon's tendon is modelled (SymPy's MusculotendonFormulation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Formulation {
    RigidTendon,
    FiberLengthExplicit,
    TendonForceExplicit,
}

impl Formulation {
    pub fn from_name(s: &str) -> Option<Formulation> {
        Some(match s {
            "RIGID_TENDON" => Formulation::RigidTendon,
            "FIBER_LENGTH_EXPLICIT" => Formulation::FiberLengthExplicit,
            "TENDON_FORCE_EXPLICIT" => Formulation::TendonForceExplicit,
            _ => return None,
        })
    }

    /// SymPy's name of the formulation's own state, before `_<name>`.
    pub fn state_stem(self) -> Option<&'static str> {
        match self {
            Formulation::RigidTendon => None,
            Formulation::FiberLengthExplicit => Some("l_M_tilde"),
            Formulation::TendonForceExplicit => Some("F_T_tilde"),
        }
    }
}

/// The six musculotendon parameters (expressions).
#[derive(Clone, Copy, Debug)]
pub struct MusculotendonParameters {
    pub tendon_slack_length: ExprId,
    pub peak_isometric_force: ExprId,
    pub optimal_fiber_length: ExprId,
    pub maximal_fiber_velocity: ExprId,
    pub optimal_pennation_angle: ExprId,
    pub fiber_damping_coefficient: ExprId,
}

/// What a musculotendon computes: its tension F_T (> 0 pulling; SymPy's
/// `force` is −F_T), its fiber length, and the rate of its own state.
#[derive(Clone, Copy, Debug)]
pub struct MusculotendonEquations {
    pub tendon_force: ExprId,
    pub fiber_length: ExprId,
    /// ż of the formulation's own state (none for a rigid tendon).
    pub state_rate: Option<ExprId>,
}

/// SymPy's MusculotendonDeGroote2016 equations, for a path of length
/// `l_mt` lengthening at `v_mt`, activation `a` and the formulation's own
/// state `z` (l̃_M or F̃_T; ignored for a rigid tendon).
pub fn musculotendon(
    ar: &mut Arena,
    f: Formulation,
    p: &MusculotendonParameters,
    l_mt: ExprId,
    v_mt: ExprId,
    a: ExprId,
    z: Option<ExprId>,
) -> MusculotendonEquations {
    let l_t_slack = p.tendon_slack_length;
    let f_max = p.peak_isometric_force;
    let l_m_opt = p.optimal_fiber_length;
    let v_max = p.maximal_fiber_velocity;
    let alpha = p.optimal_pennation_angle;
    let sin_a = ar.func(Func::Sin, alpha);
    let h = ar.mul2(l_m_opt, sin_a); // the fiber's height, l_M_opt sin α
    let h2 = ar.powi(h, 2);
    match f {
        Formulation::RigidTendon => {
            let beta = p.fiber_damping_coefficient;
            let d = ar.sub(l_mt, l_t_slack);
            let d2 = ar.powi(d, 2);
            let s = ar.add2(d2, h2);
            let l_m = ar.sqrt(s);
            let l_m_tilde = ar.div(l_m, l_m_opt);
            let dv = ar.mul2(v_mt, d);
            let v_m = ar.div(dv, l_m);
            let v_m_tilde = ar.div(v_m, v_max);
            let fl_pas = Curve::FiberForceLengthPassive.apply(ar, l_m_tilde);
            let fl_act = Curve::FiberForceLengthActive.apply(ar, l_m_tilde);
            let fv = Curve::FiberForceVelocity.apply(ar, v_m_tilde);
            let active = ar.mul(&[a, fl_act, fv]);
            let damping = ar.mul2(beta, v_m_tilde);
            let f_m_tilde = ar.add(&[active, fl_pas, damping]);
            // SymPy takes the pennation at its optimal angle here.
            let cos_a = ar.func(Func::Cos, alpha);
            let tension = ar.mul(&[f_max, f_m_tilde, cos_a]);
            MusculotendonEquations {
                tendon_force: tension,
                fiber_length: l_m,
                state_rate: None,
            }
        }
        Formulation::FiberLengthExplicit => {
            let l_m_tilde = z.expect("the fiber length state");
            let l_m = ar.mul2(l_m_opt, l_m_tilde);
            let l_m2 = ar.powi(l_m, 2);
            let w2 = ar.sub(l_m2, h2);
            let w = ar.sqrt(w2); // the fiber's length along the tendon
            let l_t = ar.sub(l_mt, w);
            let l_t_tilde = ar.div(l_t, l_t_slack);
            let f_t_tilde = Curve::TendonForceLength.apply(ar, l_t_tilde);
            let tension = ar.mul2(f_max, f_t_tilde);
            let cos_a = ar.div(w, l_m);
            let f_m_tilde = ar.div(f_t_tilde, cos_a);
            let v_m_tilde = fiber_velocity(ar, f_m_tilde, l_m_tilde, a);
            let vv = ar.mul2(v_max, v_m_tilde);
            let rate = ar.div(vv, l_m_opt);
            MusculotendonEquations {
                tendon_force: tension,
                fiber_length: l_m,
                state_rate: Some(rate),
            }
        }
        Formulation::TendonForceExplicit => {
            let f_t_tilde = z.expect("the tendon force state");
            let tension = ar.mul2(f_max, f_t_tilde);
            let l_t_tilde = Curve::TendonForceLengthInverse.apply(ar, f_t_tilde);
            let l_t = ar.mul2(l_t_slack, l_t_tilde);
            let d = ar.sub(l_mt, l_t);
            let d2 = ar.powi(d, 2);
            let s = ar.add2(d2, h2);
            let l_m = ar.sqrt(s);
            let l_m_tilde = ar.div(l_m, l_m_opt);
            let cos_a = ar.div(d, l_m);
            let f_m_tilde = ar.div(f_t_tilde, cos_a);
            let v_m_tilde = fiber_velocity(ar, f_m_tilde, l_m_tilde, a);
            let v_m = ar.mul2(v_m_tilde, v_max);
            let v_along = ar.div(v_m, cos_a);
            let v_t = ar.sub(v_mt, v_along);
            let v_t_tilde = ar.div(v_t, l_t_slack);
            // dF̃_T/dt = fl_T'(l̃_T) · ṽ_T = c0 c3 exp(c3 (l̃_T − c1)) ṽ_T
            let [c0, c1, _, c3] = TENDON_FORCE_LENGTH.map(|v| ar.float(v));
            let dl = ar.sub(l_t_tilde, c1);
            let arg = ar.mul2(c3, dl);
            let e = ar.func(Func::Exp, arg);
            let rate = ar.mul(&[c0, c3, e, v_t_tilde]);
            MusculotendonEquations {
                tendon_force: tension,
                fiber_length: l_m,
                state_rate: Some(rate),
            }
        }
    }
}

/// ṽ_M from the fiber force balance of the elastic formulations:
/// fv⁻¹((F̃_M − f_pas(l̃_M)) / (a f_act(l̃_M))), which divides by the
/// activation as SymPy's does.
fn fiber_velocity(ar: &mut Arena, f_m_tilde: ExprId, l_m_tilde: ExprId, a: ExprId) -> ExprId {
    let fl_pas = Curve::FiberForceLengthPassive.apply(ar, l_m_tilde);
    let fl_act = Curve::FiberForceLengthActive.apply(ar, l_m_tilde);
    let num = ar.sub(f_m_tilde, fl_pas);
    let den = ar.mul2(a, fl_act);
    let fv = ar.div(num, den);
    Curve::FiberForceVelocityInverse.apply(ar, fv)
}
