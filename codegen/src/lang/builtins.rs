//! The functions and methods of the model language.
//!
//! Names follow SymPy mechanics where it has one (`orient_axis`, `pos_from`,
//! `WrappingSphere`, `geodesic_length`), and Rust's f64 methods for math
//! (`x.powi(2)`, `x.sqrt()`), so both kinds of reader recognise them.

use proc_macro2::Span;
use syn::spanned::Spanned;

use super::interp::{Interp, R, path_str, snippet, suggest};
use super::value::{CondKind, PathBuilder, Value};
use crate::expr::{ExprId, Func, Symbol};
use crate::mechanics::pathway::{Obstacle, Path};
use crate::mechanics::{FrameId, PointId, RigidBody, Vector, wrapping::Geometry};
use crate::model::{Formulation, Output};

const FUNCTIONS: &[&str] = &[
    "coordinate",
    "parameter",
    "state",
    "rate",
    "input",
    "sin",
    "cos",
    "tan",
    "asin",
    "acos",
    "atan",
    "atan2",
    "exp",
    "ln",
    "log",
    "sqrt",
    "abs",
    "sinh",
    "cosh",
    "tanh",
    "piecewise",
    "dot",
    "cross",
    "inertia",
    "particle",
    "rigid_body",
    "kinetic_energy",
    "potential_energy",
    "gravity",
    "force",
    "torque",
    "linear_damper",
    "linear_spring",
    "generalized_force",
    "formulation",
    "constraint",
    "output",
    "ReferenceFrame::inertial",
    "Point::fixed",
    "Point::new",
    "WrappingSphere::new",
    "WrappingCylinder::new",
    "LinearPathway::new",
    "Pathway::new",
    "path_force",
    "actuator",
    "FirstOrderActivationDeGroote2016::with_defaults",
    "FirstOrderActivationDeGroote2016::new",
    "ZerothOrderActivation::new",
    "MusculotendonDeGroote2016::with_defaults",
    "TendonForceLengthDeGroote2016",
    "TendonForceLengthInverseDeGroote2016",
    "FiberForceLengthPassiveDeGroote2016",
    "FiberForceLengthPassiveInverseDeGroote2016",
    "FiberForceLengthActiveDeGroote2016",
    "FiberForceVelocityDeGroote2016",
    "FiberForceVelocityInverseDeGroote2016",
];

/// An evaluated argument with its span.
pub(super) struct Arg {
    pub value: Value,
    pub span: Span,
    pub expr: syn::Expr,
}

fn unary_func(name: &str) -> Option<Func> {
    Some(match name {
        "sin" => Func::Sin,
        "cos" => Func::Cos,
        "tan" => Func::Tan,
        "asin" => Func::Asin,
        "acos" => Func::Acos,
        "atan" => Func::Atan,
        "exp" => Func::Exp,
        "ln" | "log" => Func::Ln,
        "abs" => Func::Abs,
        "sinh" => Func::Sinh,
        "cosh" => Func::Cosh,
        "tanh" => Func::Tanh,
        _ => return None,
    })
}

impl Interp<'_> {
    fn args<'b>(&mut self, args: impl Iterator<Item = &'b syn::Expr>) -> R<Vec<Arg>> {
        let mut out = Vec::new();
        for a in args {
            let value = self.expr(a)?;
            out.push(Arg {
                value,
                span: a.span(),
                expr: a.clone(),
            });
        }
        Ok(out)
    }

    pub(super) fn arity(
        &self,
        name: &str,
        args: &[Arg],
        expected: &[usize],
        sig: &str,
        span: Span,
    ) -> R<()> {
        if expected.contains(&args.len()) {
            return Ok(());
        }
        Err(self.err(
            span,
            format!(
                "`{name}` takes {sig}, got {} argument{}",
                args.len(),
                if args.len() == 1 { "" } else { "s" }
            ),
        ))
    }

    pub(super) fn kind_err(&self, a: &Arg, expected: &str) -> crate::error::Diagnostic {
        let mut msg = format!(
            "expected {expected}, found {} `{}`",
            a.value.kind(),
            snippet(&a.expr)
        );
        if expected.contains("vector") && matches!(a.value, Value::Triple(_)) {
            msg.push_str("; give the components a frame with `N.vector([x, y, z])`");
        }
        if expected.contains("scalar") && matches!(a.value, Value::Vector(_)) {
            msg.push_str("; a vector cannot stand where a scalar belongs");
        }
        self.err(a.span, msg)
    }

    pub(super) fn scalar(&self, a: &Arg) -> R<ExprId> {
        match a.value {
            Value::Scalar(x) => Ok(x),
            _ => Err(self.kind_err(a, "a scalar")),
        }
    }

    fn vector(&self, a: &Arg) -> R<Vector> {
        match &a.value {
            Value::Vector(v) => Ok(v.clone()),
            _ => Err(self.kind_err(a, "a vector")),
        }
    }

    fn frame(&self, a: &Arg) -> R<FrameId> {
        match a.value {
            Value::Frame(f) => Ok(f),
            _ => Err(self.kind_err(a, "a reference frame")),
        }
    }

    fn point(&self, a: &Arg) -> R<PointId> {
        match a.value {
            Value::Point(p) => Ok(p),
            _ => Err(self.kind_err(a, "a point")),
        }
    }

    fn coord_index(&self, a: &Arg) -> R<u32> {
        if let Value::Scalar(x) = a.value
            && let crate::expr::Node::Sym(Symbol::Coord(i)) = self.mech.arena.node(x)
        {
            return Ok(*i);
        }
        Err(self.kind_err(a, "a generalized coordinate"))
    }

    fn done(&self, v: Value, span: Span) -> R<Value> {
        self.check_defined(&v, span)?;
        Ok(v)
    }

    pub(super) fn call(&mut self, c: &syn::ExprCall) -> R<Value> {
        let syn::Expr::Path(p) = &*c.func else {
            return Err(self.err(c.func.span(), "expected a function name before `(`".into()));
        };
        let name = path_str(&p.path);
        let span = p.span();
        match self.binding(&name) {
            Some(Value::Poisoned) => return Err(self.err(span, super::interp::POISONED.into())),
            Some(v) => {
                return Err(self.err(span, format!("`{name}` is {}, not a function", v.kind())));
            }
            None => {}
        }
        let args = self.args(c.args.iter())?;
        let v = self.call_named(&name, span, &args)?;
        self.done(v, c.span())
    }

    fn call_named(&mut self, name: &str, span: Span, args: &[Arg]) -> R<Value> {
        if let Some(f) = unary_func(name) {
            self.arity(name, args, &[1], "one scalar", span)?;
            let x = self.scalar(&args[0])?;
            return Ok(Value::Scalar(self.func_scalar(f, x)));
        }
        fn a<'x>(s: &'x mut Interp<'_>) -> &'x mut crate::expr::Arena {
            &mut s.mech.arena
        }
        Ok(match name {
            "coordinate" | "parameter" | "state" | "input" => {
                return Err(self.err(span, format!("`{name}(…)` must be the whole value of a `let`, which names it: `let x = {name}(…);`")));
            }
            "rate" => {
                self.arity(name, args, &[2], "(state, its rate)", span)?;
                let i = match self.mech.arena.node(self.scalar(&args[0])?) {
                    crate::expr::Node::Sym(Symbol::State(i)) => *i as usize,
                    _ => {
                        return Err(
                            self.kind_err(&args[0], "a first-order state (`let z = state(z0);`)")
                        );
                    }
                };
                let r = self.scalar(&args[1])?;
                self.set_rate(i, r, args[1].span)?;
                Value::Unit
            }
            "sqrt" => {
                self.arity(name, args, &[1], "one scalar", span)?;
                let x = self.scalar(&args[0])?;
                Value::Scalar(a(self).sqrt(x))
            }
            "atan2" => {
                self.arity(name, args, &[2], "two scalars (y, x)", span)?;
                let (y, x) = (self.scalar(&args[0])?, self.scalar(&args[1])?);
                Value::Scalar(a(self).atan2(y, x))
            }
            "piecewise" => {
                self.arity(
                    name,
                    args,
                    &[3],
                    "(condition, value if true, value if false)",
                    span,
                )?;
                let Value::Condition(c, kind) = args[0].value else {
                    return Err(self.kind_err(&args[0], "a condition such as `x > 0`"));
                };
                if kind == CondKind::Zero {
                    return Err(self.err(
                        args[0].span,
                        "`piecewise` needs a `<`, `>`, `<=` or `>=` condition".into(),
                    ));
                }
                let (mut t, mut f) = (self.scalar(&args[1])?, self.scalar(&args[2])?);
                // The IR selects on `c > 0`; `c ≥ 0` is `!(−c > 0)`, so the
                // branches swap (at c = 0 the "true" value is taken).
                // Regression: `>=` and `<=` selected as `>` and `<`.
                let mut c = c;
                if kind == CondKind::NonNegative {
                    c = a(self).neg(c);
                    std::mem::swap(&mut t, &mut f);
                }
                // Each branch guarded where it is not taken: the generated
                // code computes both, and must not raise FP exceptions.
                let t = a(self).guard_branch(c, t, true);
                let f = a(self).guard_branch(c, f, false);
                Value::Scalar(a(self).select(c, t, f))
            }
            "dot" => {
                self.arity(name, args, &[2], "two vectors", span)?;
                let (x, y) = (self.vector(&args[0])?, self.vector(&args[1])?);
                Value::Scalar(self.mech.dot(&x, &y))
            }
            "cross" => {
                self.arity(name, args, &[2], "two vectors", span)?;
                let (x, y) = (self.vector(&args[0])?, self.vector(&args[1])?);
                Value::Vector(self.mech.cross(&x, &y))
            }
            "inertia" => {
                self.arity(
                    name,
                    args,
                    &[4, 7],
                    "(frame, ixx, iyy, izz) or (frame, ixx, iyy, izz, ixy, iyz, izx)",
                    span,
                )?;
                let f = self.frame(&args[0])?;
                let mut s = Vec::new();
                for x in &args[1..] {
                    s.push(self.scalar(x)?);
                }
                let z = a(self).zero();
                let (ixy, iyz, izx) = if s.len() == 6 {
                    (s[3], s[4], s[5])
                } else {
                    (z, z, z)
                };
                Value::Inertia(f, [[s[0], ixy, izx], [ixy, s[1], iyz], [izx, iyz, s[2]]])
            }
            "particle" => {
                self.arity(name, args, &[2], "(point, mass)", span)?;
                let p = self.point(&args[0])?;
                let m = self.scalar(&args[1])?;
                self.sys.particles.push((p, m, span));
                Value::Unit
            }
            "rigid_body" => {
                self.arity(
                    name,
                    args,
                    &[4],
                    "(mass centre, frame, mass, inertia(frame, …))",
                    span,
                )?;
                let center = self.point(&args[0])?;
                let frame = self.frame(&args[1])?;
                let mass = self.scalar(&args[2])?;
                let Value::Inertia(iframe, m) = args[3].value else {
                    return Err(
                        self.kind_err(&args[3], "an inertia such as `inertia(B, Ixx, Iyy, Izz)`")
                    );
                };
                // The inertia is about the centre; re-express it in the body frame.
                let inertia = if iframe == frame {
                    m
                } else {
                    self.mech.inertia_in(&m, iframe, frame)
                };
                self.sys.bodies.push((
                    RigidBody {
                        mass,
                        center,
                        frame,
                        inertia,
                    },
                    span,
                ));
                Value::Unit
            }
            "kinetic_energy" | "potential_energy" => {
                self.arity(name, args, &[1], "one scalar", span)?;
                let e = self.scalar(&args[0])?;
                if name == "kinetic_energy" {
                    self.no_state_or_input(e, args[0].span, "a kinetic energy")?;
                }
                if name == "kinetic_energy" {
                    self.sys.kinetic.push(e)
                } else {
                    self.sys.potential.push(e)
                }
                Value::Unit
            }
            "gravity" => {
                self.arity(
                    name,
                    args,
                    &[1],
                    "one vector (the acceleration of gravity, e.g. `-g * N.y`)",
                    span,
                )?;
                let g = self.vector(&args[0])?;
                if self.sys.gravity.is_some() {
                    return Err(self.err(span, "gravity is already set; give one field".into()));
                }
                self.sys.gravity = Some((g, span));
                Value::Unit
            }
            "formulation" => {
                self.arity(
                    name,
                    args,
                    &[1],
                    "one string: \"recursive\", \"lagrange\" or \"auto\"",
                    span,
                )?;
                let Value::Str(s) = &args[0].value else {
                    return Err(self.kind_err(&args[0], "a string"));
                };
                let f = match s.as_str() {
                    "recursive" => Some(Formulation::Recursive),
                    "lagrange" => Some(Formulation::Lagrange),
                    "auto" => None,
                    other => {
                        return Err(self.err(
                            args[0].span,
                            format!("unknown formulation `{other}`; use \"recursive\", \"lagrange\" or \"auto\""),
                        ));
                    }
                };
                if self.sys.formulation.is_some() {
                    return Err(self.err(span, "the formulation is already chosen".into()));
                }
                self.sys.formulation = Some((f, args[0].span));
                Value::Unit
            }
            "force" => {
                self.arity(name, args, &[2], "(point, force vector)", span)?;
                let p = self.point(&args[0])?;
                let f = self.vector(&args[1])?;
                self.sys.forces.push((p, f, span));
                Value::Unit
            }
            "torque" => {
                self.arity(name, args, &[2], "(frame, torque vector)", span)?;
                let f = self.frame(&args[0])?;
                let t = self.vector(&args[1])?;
                self.sys.torques.push((f, t, span));
                Value::Unit
            }
            "linear_damper" => {
                self.arity(
                    name,
                    args,
                    &[2],
                    "(damping, length): a force −c·L̇ along the length L",
                    span,
                )?;
                let c = self.scalar(&args[0])?;
                let l = self.scalar(&args[1])?;
                self.no_state_or_input(l, args[1].span, "a damper's length")?;
                self.sys.dampers.push((c, l));
                Value::Unit
            }
            "linear_spring" => {
                self.arity(name, args, &[3], "(stiffness, length, rest length)", span)?;
                let (k, l, l0) = (
                    self.scalar(&args[0])?,
                    self.scalar(&args[1])?,
                    self.scalar(&args[2])?,
                );
                let ar = a(self);
                let d = ar.sub(l, l0);
                let d2 = ar.powi(d, 2);
                let h = ar.rational(crate::expr::Rational::HALF);
                let v = ar.mul(&[h, k, d2]);
                self.sys.potential.push(v);
                Value::Unit
            }
            "generalized_force" => {
                self.arity(name, args, &[2], "(coordinate, force)", span)?;
                let i = self.coord_index(&args[0])?;
                let f = self.scalar(&args[1])?;
                self.sys.direct_forces.push((i, f));
                Value::Unit
            }
            "constraint" => {
                self.arity(name, args, &[1], "one condition such as `R > 0`", span)?;
                let Value::Condition(e, kind) = args[0].value else {
                    return Err(self.kind_err(&args[0], "a condition such as `R > 0`"));
                };
                if !self.mech.arena.is_parameter_only(e) {
                    // State-dependent conditions are still checked at every evaluation.
                }
                self.sys.constraints.push(crate::model::Constraint {
                    description: snippet(&args[0].expr),
                    expr: e,
                    kind,
                    scale: None,
                });
                Value::Unit
            }
            "output" => {
                self.arity(
                    name,
                    args,
                    &[1, 2],
                    "a named scalar, or (\"name\", scalar)",
                    span,
                )?;
                let (oname, e, at) = if args.len() == 2 {
                    let Value::Str(s) = &args[0].value else {
                        return Err(self.kind_err(&args[0], "a name string"));
                    };
                    (s.clone(), self.scalar(&args[1])?, args[0].span)
                } else {
                    let syn::Expr::Path(p) = &args[0].expr else {
                        return Err(self.err(args[0].span, "an output needs a name: bind it with `let` first, or write `output(\"name\", expr)`".into()));
                    };
                    (path_str(&p.path), self.scalar(&args[0])?, args[0].span)
                };
                if !is_identifier(&oname) {
                    return Err(
                        self.err(at, format!("output name `{oname}` must be an identifier"))
                    );
                }
                if self.sys.outputs.iter().any(|o| o.name == oname) {
                    return Err(self.err(at, format!("output `{oname}` is declared twice")));
                }
                if self.mech.arena.has_accel(e) {
                    return Err(self.err(at, "an output may not depend on accelerations".into()));
                }
                self.sys.outputs.push(Output {
                    name: oname,
                    expr: e,
                });
                Value::Unit
            }
            "ReferenceFrame::inertial" => {
                self.arity(name, args, &[0], "no arguments", span)?;
                let f = self
                    .mech
                    .new_inertial_frame("")
                    .map_err(|e| self.err(span, e.0))?;
                Value::Frame(f)
            }
            "ReferenceFrame::orient_axis" => {
                self.arity(name, args, &[3], "(parent frame, axis vector, angle)", span)?;
                let parent = self.frame(&args[0])?;
                return self.orient_axis(parent, &args[1], &args[2], span);
            }
            "Point::fixed" => {
                self.arity(name, args, &[0], "no arguments", span)?;
                Value::Point(self.mech.new_fixed_point())
            }
            "Point::new" => {
                self.arity(
                    name,
                    args,
                    &[0],
                    "no arguments; place it with `set_pos`",
                    span,
                )?;
                Value::Point(self.mech.new_free_point())
            }
            "WrappingSphere::new" => {
                self.arity(name, args, &[2], "(radius, centre point)", span)?;
                let r = self.scalar(&args[0])?;
                let c = self.point(&args[1])?;
                self.check_radius(r, args[0].span)?;
                let g = Geometry::Sphere {
                    radius: r,
                    center: c,
                };
                self.sys.scene.surfaces.push(g.clone());
                Value::Geometry(Box::new(Obstacle {
                    geometry: g,
                    side: None,
                }))
            }
            "WrappingCylinder::new" => {
                self.arity(
                    name,
                    args,
                    &[3],
                    "(radius, point on the axis, axis vector)",
                    span,
                )?;
                let r = self.scalar(&args[0])?;
                let c = self.point(&args[1])?;
                let axis = self.vector(&args[2])?;
                self.check_radius(r, args[0].span)?;
                let g = self
                    .mech
                    .new_cylinder(r, c, &axis)
                    .map_err(|e| self.err(args[2].span, e.0))?;
                self.sys.scene.surfaces.push(g.clone());
                Value::Geometry(Box::new(Obstacle {
                    geometry: g,
                    side: None,
                }))
            }
            "LinearPathway::new" => {
                self.arity(name, args, &[2], "(origin point, insertion point)", span)?;
                let (pa, pb) = (self.point(&args[0])?, self.point(&args[1])?);
                let path = self.mech.straight_path(pa, pb);
                self.made_path(path, span)?
            }
            "Pathway::new" => {
                self.arity(
                    name,
                    args,
                    &[1],
                    "the origin point; continue with `.via(P)`, `.around(obstacle)`, `.to(B)`",
                    span,
                )?;
                let p = self.point(&args[0])?;
                Value::PathBuilder(Box::new(PathBuilder {
                    parts: Vec::new(),
                    last: p,
                    pending: None,
                }))
            }
            "path_force" => {
                self.arity(
                    name,
                    args,
                    &[2],
                    "(path, tension): a tension > 0 pulls the ends together",
                    span,
                )?;
                let Value::Path(path) = &args[0].value else {
                    return Err(self.kind_err(&args[0], "a path"));
                };
                let f = self.scalar(&args[1])?;
                self.sys.path_forces.push((path.length, f));
                Value::Unit
            }
            other if self.is_muscle_function(other) => {
                return self
                    .muscle_call(other, span, args)
                    .expect("a muscle function");
            }
            other => {
                let mut msg = format!("unknown function `{other}`");
                if let Some(s) = suggest(other, FUNCTIONS.iter().copied()) {
                    msg.push_str(&format!("; did you mean `{s}`?"));
                }
                return Err(self.err(span, msg));
            }
        })
    }

    /// SymPy requires a wrapping radius that is a constant: parameters only.
    fn check_radius(&self, r: ExprId, span: Span) -> R<()> {
        if !self.mech.arena.is_parameter_only(r) {
            return Err(self.err(
                span,
                "a wrapping radius must be constant (parameters only)".into(),
            ));
        }
        if let Some(n) = self.mech.arena.as_num(r)
            && n.to_f64() <= 0.0
        {
            return Err(self.err(span, "a wrapping radius must be positive".into()));
        }
        Ok(())
    }

    fn orient_axis(&mut self, parent: FrameId, axis: &Arg, angle: &Arg, span: Span) -> R<Value> {
        let ax = self.vector(axis)?;
        let th = self.scalar(angle)?;
        self.no_state_or_input(th, angle.span, "an orientation")?;
        let f = self
            .mech
            .orient_axis(parent, &ax, th)
            .map_err(|e| self.err(axis.span, e.0))?;
        let _ = span;
        Ok(Value::Frame(f))
    }

    pub(super) fn method_call(&mut self, m: &syn::ExprMethodCall) -> R<Value> {
        let recv = self.expr(&m.receiver)?;
        let name = m.method.to_string();
        let span = m.method.span();
        if let Value::Muscle(mu) = &recv
            && name == "musculotendon_dynamics"
        {
            // Its argument is a name (RIGID_TENDON …), not a value.
            let raw: Vec<syn::Expr> = m.args.iter().cloned().collect();
            let v = self.muscle_method((**mu).clone(), &name, span, &[], &raw)?;
            return self.done(v, m.span());
        }
        let args = self.args(m.args.iter())?;
        let v = match recv {
            Value::Muscle(mu) => self.muscle_method(*mu, &name, span, &args, &[])?,
            Value::Activation(a) => self.activation_method(*a, &name, span, &args)?,
            Value::Scalar(x) => self.scalar_method(x, &name, span, &args)?,
            Value::Vector(v) => self.vector_method(v, &name, span, &args)?,
            Value::Frame(f) => self.frame_method(f, &name, span, &args)?,
            Value::Point(p) => self.point_method(p, &name, span, &args)?,
            Value::Geometry(g) => self.geometry_method(&g, &name, span, &args)?,
            Value::Path(p) => self.path_method(&p, &name, span, &args)?,
            Value::PathBuilder(b) => self.builder_method(*b, &name, span, &args)?,
            other => return Err(self.err(span, format!("no method `{name}` on {}", other.kind()))),
        };
        self.done(v, m.span())
    }

    pub(super) fn no_method_pub(
        &self,
        on: &str,
        name: &str,
        span: Span,
        known: &[&str],
    ) -> crate::error::Diagnostic {
        self.no_method(on, name, span, known)
    }

    fn no_method(
        &self,
        on: &str,
        name: &str,
        span: Span,
        known: &[&str],
    ) -> crate::error::Diagnostic {
        let mut msg = format!("no method `{name}` on {on}");
        if let Some(s) = suggest(name, known.iter().copied()) {
            msg.push_str(&format!("; did you mean `{s}`?"));
        } else {
            msg.push_str(&format!(
                "; {on} has {}",
                known
                    .iter()
                    .map(|k| format!("`{k}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        self.err(span, msg)
    }

    fn scalar_method(&mut self, x: ExprId, name: &str, span: Span, args: &[Arg]) -> R<Value> {
        const KNOWN: &[&str] = &[
            "sin", "cos", "tan", "asin", "acos", "atan", "exp", "ln", "abs", "sinh", "cosh",
            "tanh", "sqrt", "powi", "powf", "pow", "atan2", "dt", "diff",
        ];
        if let Some(f) = unary_func(name) {
            self.arity(name, args, &[0], "no arguments", span)?;
            return Ok(Value::Scalar(self.func_scalar(f, x)));
        }
        Ok(Value::Scalar(match name {
            "sqrt" => {
                self.arity(name, args, &[0], "no arguments", span)?;
                self.mech.arena.sqrt(x)
            }
            "powi" | "powf" | "pow" => {
                self.arity(name, args, &[1], "one exponent", span)?;
                let e = self.scalar(&args[0])?;
                if name == "powi"
                    && !self
                        .mech
                        .arena
                        .as_num(e)
                        .is_some_and(|n| matches!(n, crate::expr::Num::Rat(r) if r.is_integer()))
                {
                    return Err(self.err(
                        args[0].span,
                        "`powi` takes an integer exponent; use `powf` for others".into(),
                    ));
                }
                let r = self.mech.arena.pow(x, e);
                if self.mech.arena.is_undefined(r) {
                    return Err(self.err(
                        args[0].span,
                        "this power has no real value (zero to a negative power?)".into(),
                    ));
                }
                r
            }
            "atan2" => {
                self.arity(
                    name,
                    args,
                    &[1],
                    "one scalar (x, as in Rust's `y.atan2(x)`)",
                    span,
                )?;
                let xx = self.scalar(&args[0])?;
                self.mech.arena.atan2(x, xx)
            }
            "dt" => {
                self.arity(name, args, &[0], "no arguments", span)?;
                self.no_state_or_input(x, span, "an expression differentiated in time")?;
                self.mech.arena.time_derivative(x)
            }
            "diff" => {
                self.arity(name, args, &[1], "one coordinate", span)?;
                let i = self.coord_index(&args[0])?;
                self.mech.arena.diff(x, Symbol::Coord(i))
            }
            _ => return Err(self.no_method("a scalar", name, span, KNOWN)),
        }))
    }

    fn vector_method(&mut self, v: Vector, name: &str, span: Span, args: &[Arg]) -> R<Value> {
        const KNOWN: &[&str] = &[
            "dot",
            "cross",
            "magnitude",
            "norm",
            "normalize",
            "express",
            "dt",
            "diff",
        ];
        Ok(match name {
            "dot" => {
                self.arity(name, args, &[1], "one vector", span)?;
                let w = self.vector(&args[0])?;
                Value::Scalar(self.mech.dot(&v, &w))
            }
            "cross" => {
                self.arity(name, args, &[1], "one vector", span)?;
                let w = self.vector(&args[0])?;
                Value::Vector(self.mech.cross(&v, &w))
            }
            "magnitude" | "norm" => {
                self.arity(name, args, &[0], "no arguments", span)?;
                if let Some(&(_, a, b)) = self.sys.scene.pos_from.iter().find(|(w, ..)| *w == v) {
                    self.sys.scene.segments.push((a, b));
                }
                Value::Scalar(self.mech.magnitude(&v))
            }
            "normalize" => {
                self.arity(name, args, &[0], "no arguments", span)?;
                Value::Vector(self.mech.normalize(&v).map_err(|e| self.err(span, e.0))?)
            }
            "express" => {
                self.arity(name, args, &[1], "one frame", span)?;
                let f = self.frame(&args[0])?;
                let c = self.mech.express(&v, f);
                Value::Vector(self.mech.vector_in(f, c))
            }
            "dt" => {
                self.arity(name, args, &[1], "the frame to differentiate in", span)?;
                let f = self.frame(&args[0])?;
                Value::Vector(self.mech.dt(&v, f))
            }
            "diff" => {
                self.arity(
                    name,
                    args,
                    &[1, 2],
                    "(coordinate) or (coordinate, frame)",
                    span,
                )?;
                let i = self.coord_index(&args[0])?;
                let mut w = v;
                if let Some(fa) = args.get(1) {
                    let f = self.frame(fa)?;
                    let c = self.mech.express(&w, f);
                    w = Vector::in_frame(f, c);
                }
                Value::Vector(self.mech.partial(&w, Symbol::Coord(i)))
            }
            _ => return Err(self.no_method("a vector", name, span, KNOWN)),
        })
    }

    fn frame_method(&mut self, f: FrameId, name: &str, span: Span, args: &[Arg]) -> R<Value> {
        const KNOWN: &[&str] = &[
            "orient_axis",
            "orient_body_fixed",
            "ang_vel_in",
            "vector",
            "x",
            "y",
            "z",
        ];
        Ok(match name {
            "orient_axis" => {
                self.arity(name, args, &[2], "(axis vector, angle)", span)?;
                return self.orient_axis(f, &args[0], &args[1], span);
            }
            "orient_body_fixed" => {
                self.arity(
                    name,
                    args,
                    &[2],
                    "((angle1, angle2, angle3), \"XYZ\")",
                    span,
                )?;
                let Value::Triple(angles) = args[0].value else {
                    return Err(self.kind_err(&args[0], "three angles `(a, b, c)`"));
                };
                for a in angles {
                    self.no_state_or_input(a, args[0].span, "an orientation")?;
                }
                let Value::Str(order) = &args[1].value else {
                    return Err(self.kind_err(&args[1], "a rotation order such as \"XYZ\""));
                };
                let g = self
                    .mech
                    .orient_body_fixed(f, angles, order)
                    .map_err(|e| self.err(args[1].span, e.0))?;
                Value::Frame(g)
            }
            "ang_vel_in" => {
                self.arity(name, args, &[1], "one frame", span)?;
                let g = self.frame(&args[0])?;
                Value::Vector(self.mech.ang_vel(f, g))
            }
            "vector" => {
                self.arity(name, args, &[1], "components `[x, y, z]`", span)?;
                let Value::Triple(c) = args[0].value else {
                    return Err(self.kind_err(&args[0], "three scalar components `[x, y, z]`"));
                };
                Value::Vector(self.mech.vector_in(f, c))
            }
            "x" | "y" | "z" => {
                return Err(self.err(
                    span,
                    format!(
                        "`{name}` is a unit vector, not a method: write `{}.{name}`",
                        self.mech.frame_name(f)
                    ),
                ));
            }
            _ => return Err(self.no_method("a frame", name, span, KNOWN)),
        })
    }

    fn point_method(&mut self, p: PointId, name: &str, span: Span, args: &[Arg]) -> R<Value> {
        const KNOWN: &[&str] = &["locate", "set_pos", "pos_from", "vel"];
        Ok(match name {
            "locate" => {
                self.arity(name, args, &[1], "one position vector", span)?;
                let v = self.vector(&args[0])?;
                for c in v.components() {
                    self.no_state_or_input(c, args[0].span, "a position")?;
                }
                Value::Point(self.mech.locate(p, v))
            }
            "set_pos" => {
                self.arity(
                    name,
                    args,
                    &[2],
                    "(other point, position vector from it)",
                    span,
                )?;
                let from = self.point(&args[0])?;
                let v = self.vector(&args[1])?;
                for c in v.components() {
                    self.no_state_or_input(c, args[1].span, "a position")?;
                }
                self.mech
                    .set_pos(p, from, v)
                    .map_err(|e| self.err(span, e.0))?;
                Value::Unit
            }
            "pos_from" => {
                self.arity(name, args, &[1], "one point", span)?;
                let from = self.point(&args[0])?;
                let v = self
                    .mech
                    .pos_from(p, from)
                    .map_err(|e| self.err(span, e.0))?;
                self.sys.scene.pos_from.push((v.clone(), p, from));
                Value::Vector(v)
            }
            "vel" => {
                self.arity(name, args, &[1], "the inertial frame", span)?;
                let f = self.frame(&args[0])?;
                Value::Vector(self.mech.vel(p, f).map_err(|e| self.err(span, e.0))?)
            }
            _ => return Err(self.no_method("a point", name, span, KNOWN)),
        })
    }

    fn geometry_method(&mut self, o: &Obstacle, name: &str, span: Span, args: &[Arg]) -> R<Value> {
        const KNOWN: &[&str] = &[
            "point_on_surface",
            "geodesic_length",
            "geodesic_end_vectors",
            "wrap",
            "side",
        ];
        let g = &o.geometry;
        let radius = match g {
            Geometry::Sphere { radius, .. } | Geometry::Cylinder { radius, .. } => *radius,
        };
        Ok(match name {
            "point_on_surface" => {
                self.arity(name, args, &[1], "one point", span)?;
                let p = self.point(&args[0])?;
                let r = self
                    .mech
                    .surface_residual(g, p)
                    .map_err(|e| self.err(args[0].span, e.0))?;
                Value::Condition(r, CondKind::Zero)
            }
            "geodesic_length" | "geodesic_end_vectors" => {
                self.arity(name, args, &[2], "two points on the surface", span)?;
                let (p1, p2) = (self.point(&args[0])?, self.point(&args[1])?);
                for (p, a) in [(p1, &args[0]), (p2, &args[1])] {
                    let r = self
                        .mech
                        .surface_residual(g, p)
                        .map_err(|e| self.err(a.span, e.0))?;
                    let what = format!("point `{}` of the {}", snippet(&a.expr), g.kind());
                    self.require_on_surface(r, radius, &what, a.span)?;
                }
                if name == "geodesic_length" {
                    self.sys.scene.arcs.push((g.clone(), p1, p2));
                    Value::Scalar(
                        self.mech
                            .geodesic_length(g, p1, p2)
                            .map_err(|e| self.err(span, e.0))?,
                    )
                } else {
                    let (a, b) = self
                        .mech
                        .geodesic_end_vectors(g, p1, p2)
                        .map_err(|e| self.err(span, e.0))?;
                    Value::Tuple(vec![Value::Vector(a), Value::Vector(b)])
                }
            }
            "wrap" => {
                self.arity(name, args, &[2], "(origin point, insertion point)", span)?;
                let (pa, pb) = (self.point(&args[0])?, self.point(&args[1])?);
                let path = self.mech.wrap_path(o, pa, pb);
                self.made_path(path, span)?
            }
            "side" => {
                self.arity(
                    name,
                    args,
                    &[1],
                    "one vector: paths pass on the side it points to",
                    span,
                )?;
                let v = self.vector(&args[0])?;
                if v.is_zero_vector() {
                    return Err(self.err(args[0].span, "the side vector is zero".into()));
                }
                Value::Geometry(Box::new(Obstacle {
                    geometry: g.clone(),
                    side: Some(v),
                }))
            }
            _ => return Err(self.no_method(g.kind(), name, span, KNOWN)),
        })
    }

    /// A path made by the model: kept for the picture, or its error here.
    fn made_path(&mut self, path: crate::mechanics::MechResult<Path>, span: Span) -> R<Value> {
        let path = path.map_err(|e| self.err(span, e.0))?;
        self.sys.scene.paths.push(path.clone());
        Ok(Value::Path(Box::new(path)))
    }

    fn path_method(&mut self, p: &Path, name: &str, span: Span, args: &[Arg]) -> R<Value> {
        const KNOWN: &[&str] = &[
            "length",
            "lengthening_speed",
            "moment_arm",
            "tangent_points",
            "wraps",
            "arc_length",
        ];
        let a = &mut self.mech.arena;
        let zero = a.zero();
        Ok(match name {
            "length" => {
                self.arity(name, args, &[0], "no arguments", span)?;
                Value::Scalar(p.length)
            }
            "lengthening_speed" => {
                self.arity(name, args, &[0], "no arguments", span)?;
                Value::Scalar(self.mech.arena.time_derivative(p.length))
            }
            "moment_arm" => {
                self.arity(name, args, &[1], "one coordinate", span)?;
                let i = self.coord_index(&args[0])?;
                let a = &mut self.mech.arena;
                let d = a.diff(p.length, Symbol::Coord(i));
                Value::Scalar(a.neg(d))
            }
            "wraps" => {
                self.arity(name, args, &[0], "no arguments", span)?;
                let w: Vec<ExprId> = p.wraps().map(|w| w.wraps).collect();
                let a = &mut self.mech.arena;
                let any = a.add(&w);
                let one = a.one();
                Value::Scalar(a.select(any, one, zero))
            }
            "arc_length" => {
                self.arity(name, args, &[0], "no arguments", span)?;
                let w: Vec<ExprId> = p.wraps().map(|w| w.arc_length).collect();
                Value::Scalar(self.mech.arena.add(&w))
            }
            "tangent_points" => {
                self.arity(name, args, &[0], "no arguments", span)?;
                let w: Vec<_> = p.wraps().collect();
                let [w] = w.as_slice() else {
                    return Err(self.err(
                        span,
                        format!(
                            "`tangent_points` is for a path around one obstacle; this path has {}",
                            w.len()
                        ),
                    ));
                };
                Value::Tuple(vec![Value::Point(w.t1), Value::Point(w.t2)])
            }
            _ => return Err(self.no_method("a path", name, span, KNOWN)),
        })
    }

    fn builder_method(
        &mut self,
        mut b: PathBuilder,
        name: &str,
        span: Span,
        args: &[Arg],
    ) -> R<Value> {
        const KNOWN: &[&str] = &["via", "around", "to"];
        Ok(match name {
            "via" | "to" => {
                self.arity(name, args, &[1], "one point", span)?;
                let p = self.point(&args[0])?;
                let part = match b.pending.take() {
                    Some((o, _)) => self.mech.wrap_path(&o, b.last, p),
                    None => self.mech.straight_path(b.last, p),
                }
                .map_err(|e| self.err(span, e.0))?;
                b.parts.push(part);
                b.last = p;
                if name == "via" {
                    Value::PathBuilder(Box::new(b))
                } else {
                    let path = self.mech.chain_paths(b.parts);
                    self.made_path(Ok(path), span)?
                }
            }
            "around" => {
                self.arity(name, args, &[1], "one obstacle", span)?;
                let Value::Geometry(o) = &args[0].value else {
                    return Err(self.kind_err(
                        &args[0],
                        "an obstacle (a WrappingSphere or WrappingCylinder)",
                    ));
                };
                if b.pending.is_some() {
                    return Err(self.err(
                        args[0].span,
                        "two obstacles with no via point between them are not supported yet: put a `.via(P)` between the two `.around(…)`".into(),
                    ));
                }
                b.pending = Some(((**o).clone(), args[0].span));
                Value::PathBuilder(Box::new(b))
            }
            _ => return Err(self.no_method("a pathway", name, span, KNOWN)),
        })
    }
}

fn is_identifier(s: &str) -> bool {
    let mut cs = s.chars();
    cs.next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && cs.all(|c| c.is_ascii_alphanumeric() || c == '_')
}
