//! The muscle part of the language, with SymPy's biomechanics names:
//! the De Groote 2016 curves as functions, activation models,
//! `MusculotendonDeGroote2016` with its setters, and `actuator(m)`, which
//! creates the muscle's states (its own first, then its activation's, as
//! SymPy's `musculotendon.x`), their rates, and its force along its path.

use proc_macro2::Span;

use super::builtins::Arg;
use super::interp::{Interp, R};
use super::value::Value;
use crate::expr::{ExprId, Inputs};
use crate::mechanics::biomechanics::{
    self as bio, ACTIVATION_DEFAULTS, Curve, Formulation, MusculotendonParameters,
};
use crate::model::{Constraint, InitialRoot, bisect};

/// An activation model: its excitation input and how activation follows it.
#[derive(Clone, Debug)]
pub struct Activation {
    pub name: String,
    pub excitation: ExprId,
    /// τ_a, τ_d, b for first-order dynamics; `None` for zeroth order
    /// (activation = excitation).
    pub first_order: Option<[ExprId; 3]>,
    pub initial: f64,
    pub span: Span,
}

/// A musculotendon being configured (its setters return a new one).
#[derive(Clone, Debug)]
pub struct Muscle {
    pub name: String,
    pub length: ExprId,
    pub activation: Activation,
    pub parameters: MusculotendonParameters,
    pub formulation: Formulation,
    pub initial_fiber_length: Option<f64>,
    pub span: Span,
}

/// What `actuator(m)` made of a musculotendon, for its scalar methods.
#[derive(Clone, Copy, Debug)]
pub struct MuscleInstance {
    pub tendon_force: ExprId,
    pub fiber_length: ExprId,
    pub activation: ExprId,
}

const SETTERS: &[&str] = &[
    "tendon_slack_length",
    "peak_isometric_force",
    "optimal_fiber_length",
    "maximal_fiber_velocity",
    "optimal_pennation_angle",
    "fiber_damping_coefficient",
    "musculotendon_dynamics",
    "initial_fiber_length",
    "tendon_force",
    "fiber_length",
    "activation",
];

impl Interp<'_> {
    pub(super) fn is_muscle_function(&self, name: &str) -> bool {
        let stem = name
            .strip_suffix("::with_defaults")
            .or_else(|| name.strip_suffix("::new"))
            .unwrap_or(name);
        Curve::from_name(stem).is_some()
            || matches!(
                name,
                "FirstOrderActivationDeGroote2016::with_defaults"
                    | "FirstOrderActivationDeGroote2016::new"
                    | "ZerothOrderActivation::new"
                    | "ZerothOrderActivation::with_defaults"
                    | "MusculotendonDeGroote2016::with_defaults"
                    | "actuator"
            )
    }

    /// The muscle functions, or `None` when `name` is not one.
    pub(super) fn muscle_call(&mut self, name: &str, span: Span, args: &[Arg]) -> Option<R<Value>> {
        let stem = name
            .strip_suffix("::with_defaults")
            .or_else(|| name.strip_suffix("::new"))
            .unwrap_or(name);
        if let Some(curve) = Curve::from_name(stem) {
            return Some(self.curve_call(curve, name, span, args));
        }
        Some(match name {
            "FirstOrderActivationDeGroote2016::with_defaults" => self.activation(span, args, true),
            "FirstOrderActivationDeGroote2016::new" => self.activation(span, args, false),
            "ZerothOrderActivation::new" | "ZerothOrderActivation::with_defaults" => {
                self.zeroth_activation(span, args)
            }
            "MusculotendonDeGroote2016::with_defaults" => self.musculotendon(span, args),
            "actuator" => self.actuator(span, args),
            _ => return None,
        })
    }

    fn curve_call(&mut self, curve: Curve, name: &str, span: Span, args: &[Arg]) -> R<Value> {
        self.arity(
            name,
            args,
            &[1],
            "one scalar (SymPy's default constants)",
            span,
        )?;
        let x = self.scalar(&args[0])?;
        Ok(Value::Scalar(curve.apply(&mut self.mech.arena, x)))
    }

    fn name_arg(&self, a: &Arg) -> R<String> {
        match &a.value {
            Value::Str(s)
                if s.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
                    && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') =>
            {
                Ok(s.clone())
            }
            Value::Str(s) => {
                Err(self.err(a.span, format!("muscle name `{s}` must be an identifier")))
            }
            _ => Err(self.kind_err(a, "a name string such as \"biceps\"")),
        }
    }

    fn activation(&mut self, span: Span, args: &[Arg], defaults: bool) -> R<Value> {
        let (fname, sig, n) = if defaults {
            (
                "FirstOrderActivationDeGroote2016::with_defaults",
                "(\"name\")",
                1,
            )
        } else {
            (
                "FirstOrderActivationDeGroote2016::new",
                "(\"name\", activation time constant, deactivation time constant, smoothing rate)",
                4,
            )
        };
        self.arity(fname, args, &[n], sig, span)?;
        let name = self.name_arg(&args[0])?;
        let consts = if defaults {
            ACTIVATION_DEFAULTS.map(|v| self.mech.arena.float(v))
        } else {
            [
                self.scalar(&args[1])?,
                self.scalar(&args[2])?,
                self.scalar(&args[3])?,
            ]
        };
        for (c, a) in consts.iter().zip(args.iter().skip(1)) {
            if !self.mech.arena.is_parameter_only(*c) {
                return Err(self.err(
                    a.span,
                    "activation constants must be parameters or numbers".into(),
                ));
            }
        }
        let e = self.new_input(&format!("e_{name}"), 0.0, args[0].span)?;
        Ok(Value::Activation(Box::new(Activation {
            name,
            excitation: e,
            first_order: Some(consts),
            initial: 0.0,
            span,
        })))
    }

    fn zeroth_activation(&mut self, span: Span, args: &[Arg]) -> R<Value> {
        self.arity("ZerothOrderActivation::new", args, &[1], "(\"name\")", span)?;
        let name = self.name_arg(&args[0])?;
        let e = self.new_input(&format!("e_{name}"), 0.0, args[0].span)?;
        Ok(Value::Activation(Box::new(Activation {
            name,
            excitation: e,
            first_order: None,
            initial: 0.0,
            span,
        })))
    }

    fn musculotendon(&mut self, span: Span, args: &[Arg]) -> R<Value> {
        self.arity(
            "MusculotendonDeGroote2016::with_defaults",
            args,
            &[3],
            "(\"name\", path, activation)",
            span,
        )?;
        let name = self.name_arg(&args[0])?;
        let Value::Path(path) = &args[1].value else {
            return Err(self.kind_err(
                &args[1],
                "a path (`LinearPathway::new(A, B)`, a wrap or a `Pathway`)",
            ));
        };
        let Value::Activation(act) = &args[2].value else {
            return Err(self.kind_err(
                &args[2],
                "an activation (`FirstOrderActivationDeGroote2016::with_defaults(\"name\")`)",
            ));
        };
        let a = &mut self.mech.arena;
        let nan = a.undefined();
        let parameters = MusculotendonParameters {
            tendon_slack_length: nan,
            peak_isometric_force: nan,
            optimal_fiber_length: nan,
            maximal_fiber_velocity: a.int(10),
            optimal_pennation_angle: a.zero(),
            fiber_damping_coefficient: a.float(0.1),
        };
        Ok(Value::Muscle(Box::new(Muscle {
            name,
            length: path.length,
            activation: (**act).clone(),
            parameters,
            formulation: Formulation::RigidTendon,
            initial_fiber_length: None,
            span,
        })))
    }

    /// Setters and scalar methods of a musculotendon.
    pub(super) fn muscle_method(
        &mut self,
        mut m: Muscle,
        name: &str,
        span: Span,
        args: &[Arg],
        raw: &[syn::Expr],
    ) -> R<Value> {
        let p = &mut m.parameters;
        let slot = match name {
            "tendon_slack_length" => Some(&mut p.tendon_slack_length),
            "peak_isometric_force" => Some(&mut p.peak_isometric_force),
            "optimal_fiber_length" => Some(&mut p.optimal_fiber_length),
            "maximal_fiber_velocity" => Some(&mut p.maximal_fiber_velocity),
            "optimal_pennation_angle" => Some(&mut p.optimal_pennation_angle),
            "fiber_damping_coefficient" => Some(&mut p.fiber_damping_coefficient),
            _ => None,
        };
        if let Some(slot) = slot {
            if args.len() != 1 {
                return Err(self.err(span, format!("`{name}` takes one scalar")));
            }
            let Value::Scalar(v) = args[0].value else {
                return Err(self.kind_err(&args[0], "a scalar"));
            };
            if !self.mech.arena.is_parameter_only(v) {
                return Err(self.err(
                    args[0].span,
                    format!("`{name}` must be a parameter or a number"),
                ));
            }
            *slot = v;
            return Ok(Value::Muscle(Box::new(m)));
        }
        match name {
            "musculotendon_dynamics" => {
                let Some(e) = raw.first().filter(|_| raw.len() == 1) else {
                    return Err(self.err(span, "`musculotendon_dynamics` takes one of RIGID_TENDON, FIBER_LENGTH_EXPLICIT, TENDON_FORCE_EXPLICIT".into()));
                };
                let text = match e {
                    syn::Expr::Path(p) => p.path.segments.last().map(|s| s.ident.to_string()),
                    syn::Expr::Lit(syn::ExprLit {
                        lit: syn::Lit::Str(s),
                        ..
                    }) => Some(s.value()),
                    _ => None,
                }
                .unwrap_or_default();
                m.formulation = Formulation::from_name(&text).ok_or_else(|| {
                    self.err(
                        syn::spanned::Spanned::span(e),
                        format!("unknown musculotendon dynamics `{text}`; use RIGID_TENDON, FIBER_LENGTH_EXPLICIT or TENDON_FORCE_EXPLICIT (the implicit formulations are not in SymPy 1.14 either)"),
                    )
                })?;
                Ok(Value::Muscle(Box::new(m)))
            }
            "initial_fiber_length" => {
                let Some(a) = args.first().filter(|_| args.len() == 1) else {
                    return Err(self.err(
                        span,
                        "`initial_fiber_length` takes one number (metres)".into(),
                    ));
                };
                let v = self.number_of(a)?;
                if v.is_nan() || v <= 0.0 {
                    return Err(self.err(a.span, "an initial fiber length must be positive".into()));
                }
                m.initial_fiber_length = Some(v);
                Ok(Value::Muscle(Box::new(m)))
            }
            "tendon_force" | "fiber_length" | "activation" => {
                if !args.is_empty() {
                    return Err(self.err(span, format!("`{name}` takes no arguments")));
                }
                let Some(inst) = self.muscles.get(&m.name).copied() else {
                    return Err(self.err(span, format!("`{}` is not acting yet: `actuator({})` creates its states and force first", m.name, m.name)));
                };
                Ok(Value::Scalar(match name {
                    "tendon_force" => inst.tendon_force,
                    "fiber_length" => inst.fiber_length,
                    _ => inst.activation,
                }))
            }
            _ => Err(self.no_method_pub("a musculotendon", name, span, SETTERS)),
        }
    }

    /// Methods of an activation model.
    pub(super) fn activation_method(
        &mut self,
        mut a: Activation,
        name: &str,
        span: Span,
        args: &[Arg],
    ) -> R<Value> {
        match name {
            "initial_activation" => {
                let Some(arg) = args.first().filter(|_| args.len() == 1) else {
                    return Err(self.err(
                        span,
                        "`initial_activation` takes one number in [0, 1]".into(),
                    ));
                };
                let v = self.number_of(arg)?;
                if !(0.0..=1.0).contains(&v) {
                    return Err(self.err(
                        arg.span,
                        format!("an initial activation must be in [0, 1], got {v}"),
                    ));
                }
                a.initial = v;
                Ok(Value::Activation(Box::new(a)))
            }
            "default_excitation" => {
                let Some(arg) = args.first().filter(|_| args.len() == 1) else {
                    return Err(self.err(
                        span,
                        "`default_excitation` takes one number in [0, 1]".into(),
                    ));
                };
                let v = self.number_of(arg)?;
                if !(0.0..=1.0).contains(&v) {
                    return Err(self.err(
                        arg.span,
                        format!("an excitation must be in [0, 1], got {v}"),
                    ));
                }
                let name = format!("e_{}", a.name);
                if let Some(u) = self.sys.inputs.iter_mut().find(|u| u.name == name) {
                    u.default = v;
                }
                Ok(Value::Activation(Box::new(a)))
            }
            "excitation" => Ok(Value::Scalar(a.excitation)),
            _ => Err(self.no_method_pub(
                "an activation",
                name,
                span,
                &["initial_activation", "default_excitation", "excitation"],
            )),
        }
    }

    fn number_of(&mut self, a: &Arg) -> R<f64> {
        let Value::Scalar(x) = a.value else {
            return Err(self.kind_err(a, "a number"));
        };
        self.mech
            .arena
            .as_num(x)
            .map(|n| n.to_f64())
            .ok_or_else(|| self.err(a.span, "expected a number".into()))
    }

    fn actuator(&mut self, span: Span, args: &[Arg]) -> R<Value> {
        self.arity("actuator", args, &[1], "one musculotendon", span)?;
        let Value::Muscle(m) = &args[0].value else {
            return Err(self.kind_err(
                &args[0],
                "a musculotendon (`MusculotendonDeGroote2016::with_defaults(…)`)",
            ));
        };
        let m = (**m).clone();
        if self.muscles.contains_key(&m.name) {
            return Err(self.err(args[0].span, format!("`{}` already acts", m.name)));
        }
        let p = m.parameters;
        for (v, what) in [
            (p.tendon_slack_length, "tendon_slack_length"),
            (p.peak_isometric_force, "peak_isometric_force"),
            (p.optimal_fiber_length, "optimal_fiber_length"),
        ] {
            if self.mech.arena.is_undefined(v) {
                return Err(self.err(
                    args[0].span,
                    format!("`{}` has no {what}: set it with `.{what}(…)`", m.name),
                ));
            }
        }
        // Bad values are constraints: checked whenever the model is evaluated.
        for (v, what) in [
            (p.tendon_slack_length, "tendon_slack_length"),
            (p.peak_isometric_force, "peak_isometric_force"),
            (p.optimal_fiber_length, "optimal_fiber_length"),
            (p.maximal_fiber_velocity, "maximal_fiber_velocity"),
        ] {
            if let Some(n) = self.mech.arena.as_num(v)
                && n.to_f64() <= 0.0
            {
                return Err(self.err(
                    args[0].span,
                    format!("`{}`'s {what} must be positive", m.name),
                ));
            }
            self.sys.constraints.push(Constraint {
                description: format!("{} of {} > 0", what, m.name),
                expr: v,
                kind: super::value::CondKind::Positive,
                scale: None,
            });
        }
        let act = &m.activation;
        // States in SymPy's order: the musculotendon's own, then activation.
        let own = m.formulation.state_stem().map(|stem| {
            let name = format!("{stem}_{}", m.name);
            (self.push_state(&name, 1.0, span), name)
        });
        let a = match act.first_order {
            Some(consts) => {
                let (a, i) = self.push_state(&format!("a_{}", act.name), act.initial, act.span);
                let rate = bio::first_order_activation_rate(
                    &mut self.mech.arena,
                    a,
                    act.excitation,
                    consts,
                );
                self.sys.states[i].rate = Some(rate);
                a
            }
            None => act.excitation,
        };
        let v_mt = self.mech.arena.time_derivative(m.length);
        let eqs = bio::musculotendon(
            &mut self.mech.arena,
            m.formulation,
            &p,
            m.length,
            v_mt,
            a,
            own.as_ref().map(|((z, _), _)| *z),
        );
        if let (Some(((z, i), _)), Some(rate)) = (&own, eqs.state_rate) {
            self.sys.states[*i].rate = Some(rate);
            let (z0, root) = self.equilibrium(&m, *z, *i, rate, &eqs, a)?;
            self.sys.states[*i].state.initial_value = z0;
            self.sys.states[*i].state.defined_by = Some(root);
        }
        self.sys.path_forces.push((m.length, eqs.tendon_force));
        self.muscles.insert(
            m.name.clone(),
            MuscleInstance {
                tendon_force: eqs.tendon_force,
                fiber_length: eqs.fiber_length,
                activation: a,
            },
        );
        Ok(Value::Unit)
    }

    /// The initial value of a muscle's own state: from
    /// `.initial_fiber_length(…)`, else the equilibrium at the initial state
    /// (zero fiber velocity, as OpenSim's equilibrateMuscles): the root of
    /// the state's rate with the speeds at zero, at the defaults.
    /// The equation is returned with the value, so that a caller changing
    /// the parameters or the initial state solves it again.
    fn equilibrium(
        &mut self,
        m: &Muscle,
        z_sym: ExprId,
        i: usize,
        rate: ExprId,
        eqs: &bio::MusculotendonEquations,
        activation: ExprId,
    ) -> R<(f64, InitialRoot)> {
        let params: Vec<f64> = self.sys.parameters.iter().map(|p| p.default).collect();
        let q: Vec<f64> = self
            .sys
            .coordinates
            .iter()
            .map(|c| c.0.initial_value)
            .collect();
        let qd = vec![0.0; q.len()];
        let u: Vec<f64> = self.sys.inputs.iter().map(|u| u.default).collect();
        let mut z: Vec<f64> = self
            .sys
            .states
            .iter()
            .map(|s| s.state.initial_value)
            .collect();
        let ev =
            crate::expr::Evaluator::new(&self.mech.arena, &[rate, eqs.fiber_length, activation]);
        let l_m_opt =
            crate::expr::Evaluator::new(&self.mech.arena, &[m.parameters.optimal_fiber_length])
                .eval(&Inputs {
                    params: &params,
                    ..Default::default()
                })[0];
        let mut at = |zi: f64| -> [f64; 3] {
            z[i] = zi;
            let v = ev.eval(&Inputs {
                params: &params,
                q: &q,
                qd: &qd,
                qdd: &[],
                z: &z,
                u: &u,
            });
            [v[0], v[1], v[2]]
        };
        if let Some(l) = m.initial_fiber_length {
            let what = format!("the state of `{}` with the fiber length {l}", m.name);
            return Ok(match m.formulation {
                Formulation::FiberLengthExplicit => {
                    // z·l_M_opt − l = 0.
                    let a = &mut self.mech.arena;
                    let lf = a.float(l);
                    let zl = a.mul2(z_sym, m.parameters.optimal_fiber_length);
                    let residual = a.sub(zl, lf);
                    let root = InitialRoot {
                        residual,
                        bracket: (1e-9, 100.0),
                        what,
                    };
                    (l / l_m_opt, root)
                }
                _ => {
                    // F̃_T whose fiber length is l: bisection on the fiber length.
                    let z0 = bisect(|f| at(f)[1] - l, 1e-9, 5.0).ok_or_else(|| {
                        self.err(
                            m.span,
                            format!("no tendon force of `{}` gives the fiber length {l}", m.name),
                        )
                    })?;
                    let lf = self.mech.arena.float(l);
                    let residual = self.mech.arena.sub(eqs.fiber_length, lf);
                    let root = InitialRoot {
                        residual,
                        bracket: (1e-9, 5.0),
                        what,
                    };
                    (z0, root)
                }
            });
        }
        let (lo, hi) = match m.formulation {
            Formulation::FiberLengthExplicit => (0.2, 2.0),
            _ => (1e-9, 5.0),
        };
        let root = InitialRoot {
            residual: rate,
            bracket: (lo, hi),
            what: format!(
                "the equilibrium of `{}` (a zero of its state's rate)",
                m.name
            ),
        };
        let a0 = at(1.0)[2];
        let z0 = bisect(|x| at(x)[0], lo, hi);
        if z0.is_none() && (a0.is_nan() || a0 <= 0.0) {
            // Both elastic formulations divide by the activation.
            return Err(self.err(
                m.span,
                format!(
                    "`{}` has no equilibrium {} at the initial state (no zero of its rate in [{lo}, {hi}]) at activation {a0}, where the elastic tendon's rate divides by the activation: give its activation `.initial_activation(…)` above 0 (and a `.default_excitation(…)` to hold it), or `.initial_fiber_length(…)`",
                    m.name,
                    if m.formulation == Formulation::FiberLengthExplicit { "fiber length" } else { "tendon force" }
                ),
            ));
        }
        let z0 = z0.ok_or_else(|| {
            self.err(
                m.span,
                format!(
                    "`{}` has no equilibrium {} at the initial state (no zero of its rate in [{lo}, {hi}]); give `.initial_fiber_length(…)`",
                    m.name,
                    if m.formulation == Formulation::FiberLengthExplicit { "fiber length" } else { "tendon force" }
                ),
            )
        })?;
        Ok((z0, root))
    }
}
