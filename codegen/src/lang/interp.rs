//! The interpreter: statements, bindings, operators. Calls and methods are
//! in `builtins.rs`; the model is assembled from what they record.

use std::collections::HashMap;

use proc_macro2::Span;
use syn::spanned::Spanned;

use super::value::{CondKind, Value};
use crate::error::Diagnostic;
use crate::expr::{Evaluator, ExprId, Func, Inputs, Symbol};
use crate::lagrange::lagranges_equations;
use crate::mechanics::pathway::{Path, Piece};
use crate::mechanics::tree::TreeInput;
use crate::mechanics::wrapping::Geometry;
use crate::mechanics::{FrameId, Mechanics, PointId, RigidBody, Vector};
use crate::model::{
    Constraint, Coordinate, Formulation, Model, ModelInput, Output, Parameter, Scene, SceneSurface,
    SceneWrap, State,
};

pub(super) type MakeDiag<'a> = dyn Fn(Span, String) -> Diagnostic + 'a;

/// Trees with fewer coordinates than this are derived both ways.
const COMPARE_BELOW: usize = 4;

/// The size of M and f that depends on the state: the nodes the step
/// functions compute (parameter-only ones go to `prepare`).
fn equation_cost(a: &crate::expr::Arena, eqs: &crate::lagrange::Equations) -> usize {
    let roots: Vec<ExprId> = eqs
        .mass_matrix
        .iter()
        .chain(&eqs.forcing)
        .copied()
        .collect();
    a.reachable(&roots)
        .into_iter()
        .filter(|&e| !a.is_parameter_only(e))
        .count()
}

/// Deepest expression nesting the interpreter follows.
const MAX_DEPTH: usize = 400;

pub(super) struct Interp<'a> {
    pub mech: Mechanics,
    diag: &'a MakeDiag<'a>,
    bindings: HashMap<String, Value>,
    /// Names that declare symbols, to refuse a second declaration.
    declared: HashMap<String, (&'static str, Span)>,
    pub coordinates: Vec<Coordinate>,
    /// First-order states, their rates (once given) and declarations.
    pub states: Vec<State>,
    pub state_rates: Vec<Option<ExprId>>,
    state_spans: Vec<Span>,
    pub inputs: Vec<ModelInput>,
    /// Musculotendons `actuator` has made act, by name.
    pub muscles: HashMap<String, super::muscles::MuscleInstance>,
    pub parameters: Vec<Parameter>,
    pub outputs: Vec<Output>,
    pub constraints: Vec<Constraint>,
    pub particles: Vec<(PointId, ExprId, Span)>,
    pub bodies: Vec<(RigidBody, Span)>,
    pub kinetic: Vec<ExprId>,
    pub potential: Vec<ExprId>,
    /// Where each coordinate was declared (its `coordinate` call).
    coordinate_spans: Vec<Span>,
    /// `formulation("…")`: the derivation asked for (`None` for auto).
    pub formulation: Option<(Option<Formulation>, Span)>,
    pub gravity: Option<(Vector, Span)>,
    pub forces: Vec<(PointId, Vector, Span)>,
    pub torques: Vec<(FrameId, Vector, Span)>,
    pub dampers: Vec<(ExprId, ExprId)>,
    pub direct_forces: Vec<(u32, ExprId)>,
    /// `path_force(path, F)`: (the path's length, its tension).
    pub path_forces: Vec<(ExprId, ExprId)>,
    /// Every path made, for the picture.
    pub paths_made: Vec<Path>,
    /// For the picture: surfaces made, `pos_from` results (to recognise
    /// their magnitudes), distances and geodesics measured.
    pub surfaces_made: Vec<Geometry>,
    pub pos_from_log: Vec<(Vector, PointId, PointId)>,
    pub measured_segments: Vec<(PointId, PointId)>,
    pub measured_arcs: Vec<(Geometry, PointId, PointId)>,
    depth: usize,
    rng: u64,
}

pub(super) type R<T> = Result<T, Diagnostic>;

/// Why a model function's name cannot name generated code, if it cannot.
/// The name becomes the C prefix (`<name>_rhs`) and, in CamelCase, the Rust
/// type: a raw identifier (`r#match`), a leading underscore (reserved in C
/// with what follows) or a name with no letters left in CamelCase is refused.
fn bad_model_name(name: &str) -> Option<String> {
    if let Some(plain) = name.strip_prefix("r#") {
        return Some(format!(
            "model name `{name}` is a raw identifier; `{plain}` is a keyword, so choose another name (it names the generated type and C functions)"
        ));
    }
    if name.starts_with('_') {
        return Some(format!(
            "model name `{name}` starts with an underscore, which C reserves for its own names in `{name}_rhs`; choose a name that starts with a letter"
        ));
    }
    // The CamelCase type joins the parts between underscores.
    let parts: Vec<&str> = name.split('_').filter(|s| !s.is_empty()).collect();
    if matches!(parts.as_slice(), ["self" | "Self"]) {
        return Some(format!(
            "model name `{name}` would name the Rust type `Self`, a keyword; choose another name"
        ));
    }
    let camel: String = parts
        .iter()
        .map(|p| {
            let mut c = p.chars();
            c.next()
                .map(|f| f.to_uppercase().chain(c).collect::<String>())
                .unwrap_or_default()
        })
        .collect();
    if PRELUDE.contains(&camel.as_str()) {
        return Some(format!(
            "model name `{name}` would name the Rust type `{camel}`, which shadows the prelude's `{camel}` where the generated code is included (and the generated code itself uses `Result`, `Ok` and `Err`); choose another name"
        ));
    }
    None
}

/// The names Rust's prelude (2021/2024) brings into every module: a model
/// type named like one would shadow it in the module that includes the
/// generated code, and would break the generated code itself for `Result`,
/// `Ok` and `Err`.
const PRELUDE: &[&str] = &[
    "AsMut",
    "AsRef",
    "Box",
    "Clone",
    "Copy",
    "Debug",
    "Default",
    "DoubleEndedIterator",
    "Drop",
    "Eq",
    "Err",
    "ExactSizeIterator",
    "Extend",
    "Fn",
    "FnMut",
    "FnOnce",
    "From",
    "FromIterator",
    "Future",
    "Hash",
    "Into",
    "IntoFuture",
    "IntoIterator",
    "Iterator",
    "None",
    "Ok",
    "Option",
    "Ord",
    "PartialEq",
    "PartialOrd",
    "Result",
    "Send",
    "Sized",
    "Some",
    "String",
    "Sync",
    "ToOwned",
    "ToString",
    "TryFrom",
    "TryInto",
    "Unpin",
    "Vec",
];

pub(super) fn interpret(func: &syn::ItemFn, diag: &MakeDiag<'_>, file: &str) -> R<Model> {
    if let Some(msg) = bad_model_name(&func.sig.ident.to_string()) {
        return Err(diag(func.sig.ident.span(), msg));
    }
    let mut it = Interp {
        mech: Mechanics::new(),
        diag,
        bindings: HashMap::new(),
        declared: HashMap::new(),
        coordinates: Vec::new(),
        states: Vec::new(),
        state_rates: Vec::new(),
        state_spans: Vec::new(),
        inputs: Vec::new(),
        muscles: HashMap::new(),
        parameters: Vec::new(),
        outputs: Vec::new(),
        constraints: Vec::new(),
        particles: Vec::new(),
        bodies: Vec::new(),
        kinetic: Vec::new(),
        coordinate_spans: Vec::new(),
        formulation: None,
        potential: Vec::new(),
        gravity: None,
        forces: Vec::new(),
        torques: Vec::new(),
        dampers: Vec::new(),
        direct_forces: Vec::new(),
        path_forces: Vec::new(),
        paths_made: Vec::new(),
        surfaces_made: Vec::new(),
        pos_from_log: Vec::new(),
        measured_segments: Vec::new(),
        measured_arcs: Vec::new(),
        depth: 0,
        rng: 0x9E37_79B9_7F4A_7C15,
    };
    if let Some(arg) = func.sig.inputs.first() {
        return Err(it.err(arg.span(), "a model function takes no arguments".into()));
    }
    // Statement by statement, so that every independent mistake is reported;
    // the names a failed `let` would bind are poisoned, not unknown.
    let mut errors: Vec<Diagnostic> = Vec::new();
    for stmt in &func.block.stmts {
        if let Err(d) = it.stmt(stmt) {
            if d.message != POISONED {
                errors.push(d);
            }
            if let syn::Stmt::Local(local) = stmt {
                for name in pattern_names(&local.pat) {
                    it.bind(&name, Value::Poisoned);
                }
            }
        }
    }
    if !errors.is_empty() {
        let mut first = errors.remove(0);
        first.related = errors;
        return Err(first);
    }
    it.finish(func, file)
}

/// The message of an error that was already reported where it arose.
pub(super) const POISONED: &str = "\u{0}poisoned";

fn pattern_names(p: &syn::Pat) -> Vec<String> {
    match p {
        syn::Pat::Ident(pi) => vec![pi.ident.to_string()],
        syn::Pat::Tuple(t) => t.elems.iter().flat_map(pattern_names).collect(),
        syn::Pat::Type(t) => pattern_names(&t.pat),
        _ => Vec::new(),
    }
}

impl Interp<'_> {
    pub fn err(&self, span: Span, msg: String) -> Diagnostic {
        (self.diag)(span, msg)
    }

    fn stmt(&mut self, stmt: &syn::Stmt) -> R<()> {
        match stmt {
            syn::Stmt::Local(local) => self.local(local),
            syn::Stmt::Expr(e, _) => {
                self.expr(e)?;
                Ok(())
            }
            syn::Stmt::Item(item) => Err(self.err(
                item.span(),
                "items (fn, use, struct, …) are not part of the model language; write statements"
                    .into(),
            )),
            syn::Stmt::Macro(m) => Err(self.err(
                m.mac.path.span(),
                format!(
                    "macros are not part of the model language (found `{}!`)",
                    path_str(&m.mac.path)
                ),
            )),
        }
    }

    fn local(&mut self, local: &syn::Local) -> R<()> {
        let Some(init) = &local.init else {
            return Err(self.err(
                local.pat.span(),
                "a `let` in a model needs a value: `let name = …;`".into(),
            ));
        };
        if let Some((else_tok, _)) = &init.diverge {
            return Err(self.err(
                else_tok.span(),
                "`let … else` is not part of the model language".into(),
            ));
        }
        match &local.pat {
            syn::Pat::Ident(pi) => {
                if pi.by_ref.is_some() || pi.subpat.is_some() {
                    return Err(self.err(pi.span(), "expected a plain name after `let`".into()));
                }
                let name = pi.ident.to_string();
                let value = self.let_value(&name, pi.ident.span(), &init.expr)?;
                self.bind(&name, value);
                Ok(())
            }
            syn::Pat::Tuple(pt) => {
                let value = self.expr(&init.expr)?;
                let Value::Tuple(items) = value else {
                    return Err(self.err(
                        init.expr.span(),
                        format!("expected a tuple to destructure, found {}", value.kind()),
                    ));
                };
                if items.len() != pt.elems.len() {
                    return Err(self.err(
                        pt.span(),
                        format!(
                            "the pattern has {} names but the value has {} parts",
                            pt.elems.len(),
                            items.len()
                        ),
                    ));
                }
                for (p, v) in pt.elems.iter().zip(items) {
                    match p {
                        syn::Pat::Ident(pi) => self.bind(&pi.ident.to_string(), v),
                        syn::Pat::Wild(_) => {}
                        other => {
                            return Err(self.err(
                                other.span(),
                                "expected a name or `_` in the tuple pattern".into(),
                            ));
                        }
                    }
                }
                Ok(())
            }
            syn::Pat::Wild(_) => {
                self.expr(&init.expr)?;
                Ok(())
            }
            syn::Pat::Type(pt) => Err(self.err(
                pt.ty.span(),
                "type annotations are not part of the model language; write `let name = …;`".into(),
            )),
            other => Err(self.err(
                other.span(),
                "expected a name, a tuple of names or `_` after `let`".into(),
            )),
        }
    }

    /// The value of `let name = init`: declarations take their name here.
    fn let_value(&mut self, name: &str, name_span: Span, init: &syn::Expr) -> R<Value> {
        if let syn::Expr::Call(call) = init
            && let syn::Expr::Path(p) = &*call.func
        {
            let f = path_str(&p.path);
            if f == "state" {
                self.declare(name, name_span, "a state")?;
                return self.state(name, call);
            }
            if f == "input" {
                return self.input(call);
            }
            if f == "coordinate" || f == "parameter" {
                self.declare(
                    name,
                    name_span,
                    if f == "coordinate" {
                        "a coordinate"
                    } else {
                        "a parameter"
                    },
                )?;
                return if f == "coordinate" {
                    self.coordinate(name, call)
                } else {
                    self.parameter(name, call)
                };
            }
        }
        let v = self.expr(init)?;
        match &v {
            Value::Frame(f) => self.mech.set_frame_name(*f, name),
            Value::Point(p) => self.mech.set_point_name(*p, name),
            _ => {}
        }
        Ok(v)
    }

    fn declare(&mut self, name: &str, span: Span, kind: &'static str) -> R<()> {
        if let Some((prev, at)) = self.declared.get(name) {
            let s = at.start();
            return Err(self.err(
                span,
                format!(
                    "`{name}` is already declared as {prev} (at {}:{})",
                    s.line,
                    s.column + 1
                ),
            ));
        }
        self.declared.insert(name.to_string(), (kind, span));
        Ok(())
    }

    pub(super) fn binding(&self, name: &str) -> Option<&Value> {
        self.bindings.get(name)
    }

    fn bind(&mut self, name: &str, v: Value) {
        if name != "_" {
            self.bindings.insert(name.to_string(), v);
        }
    }

    fn coordinate(&mut self, name: &str, call: &syn::ExprCall) -> R<Value> {
        let args: Vec<&syn::Expr> = call.args.iter().collect();
        if args.len() > 2 {
            return Err(self.err(
                call.span(),
                format!(
                    "`coordinate` takes (initial value, initial speed), got {} arguments",
                    args.len()
                ),
            ));
        }
        let mut init = [0.0; 2];
        for (i, a) in args.iter().enumerate() {
            init[i] = self.constant(
                a,
                if i == 0 {
                    "the initial value"
                } else {
                    "the initial speed"
                },
            )?;
        }
        let q = self.mech.arena.new_coord(name);
        self.coordinate_spans.push(call.func.span());
        self.coordinates.push(Coordinate {
            name: name.to_string(),
            initial_value: init[0],
            initial_speed: init[1],
        });
        Ok(Value::Scalar(q))
    }

    /// `let z = state(z0)` (its rate given later by `rate(z, …)`) or
    /// `let z = state(z0, rate)`.
    fn state(&mut self, name: &str, call: &syn::ExprCall) -> R<Value> {
        let args: Vec<&syn::Expr> = call.args.iter().collect();
        if args.is_empty() || args.len() > 2 {
            return Err(self.err(
                call.span(),
                format!(
                    "`state` takes (initial value) or (initial value, rate), got {} arguments",
                    args.len()
                ),
            ));
        }
        let z0 = self.constant(args[0], "the initial value")?;
        let z = self.mech.arena.new_state(name);
        self.states.push(State {
            name: name.to_string(),
            initial_value: z0,
        });
        self.state_spans.push(call.func.span());
        self.state_rates.push(None);
        if let Some(r) = args.get(1) {
            let i = self.states.len() - 1;
            let rate = self.expr(r)?;
            let Value::Scalar(rate) = rate else {
                return Err(self.err(
                    r.span(),
                    format!("a rate is a scalar, found {}", rate.kind()),
                ));
            };
            self.set_rate(i, rate, r.span())?;
        }
        Ok(Value::Scalar(z))
    }

    pub(super) fn push_state_span(&mut self, span: Span) {
        self.state_spans.push(span);
    }

    /// Records ż_i, refusing a second rate and accelerations.
    pub(super) fn set_rate(&mut self, i: usize, rate: ExprId, span: Span) -> R<()> {
        if self.state_rates[i].is_some() {
            return Err(self.err(
                span,
                format!("the state `{}` already has a rate", self.states[i].name),
            ));
        }
        if self.mech.arena.has_accel(rate) {
            return Err(self.err(span, "a rate may not depend on accelerations".into()));
        }
        self.state_rates[i] = Some(rate);
        Ok(())
    }

    /// `let u = input("name", default)`.
    fn input(&mut self, call: &syn::ExprCall) -> R<Value> {
        let args: Vec<&syn::Expr> = call.args.iter().collect();
        if args.len() != 2 {
            return Err(self.err(
                call.span(),
                format!(
                    "`input` takes (\"name\", default value), got {} arguments",
                    args.len()
                ),
            ));
        }
        let syn::Expr::Lit(syn::ExprLit {
            lit: syn::Lit::Str(s),
            ..
        }) = strip_paren(args[0])
        else {
            return Err(self.err(
                args[0].span(),
                "an input's name is a string literal, e.g. `input(\"tau\", 0.0)`".into(),
            ));
        };
        let uname = s.value();
        let default = self.constant(args[1], "the default value")?;
        self.new_input(&uname, default, args[0].span())
            .map(Value::Scalar)
    }

    /// Declares the input `name` (also for muscles' excitations).
    pub(super) fn new_input(&mut self, name: &str, default: f64, span: Span) -> R<ExprId> {
        let ok = {
            let mut cs = name.chars();
            cs.next()
                .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
                && cs.all(|c| c.is_ascii_alphanumeric() || c == '_')
        };
        if !ok {
            return Err(self.err(span, format!("input name `{name}` must be an identifier")));
        }
        let taken = self.inputs.iter().any(|u| u.name == name)
            || self.coordinates.iter().any(|c| c.name == name)
            || self.states.iter().any(|z| z.name == name)
            || self.parameters.iter().any(|p| p.name == name);
        if taken {
            return Err(self.err(
                span,
                format!("the name `{name}` is already taken; inputs need names of their own"),
            ));
        }
        self.inputs.push(ModelInput {
            name: name.to_string(),
            default,
        });
        Ok(self.mech.arena.new_input(name))
    }

    /// Refuses inputs and first-order states where a time derivative will be
    /// taken (positions, orientations, lengths of dampers, energies).
    pub(super) fn no_state_or_input(&self, e: ExprId, span: Span, what: &str) -> R<()> {
        if self.mech.arena.has_state_or_input(e) {
            return Err(self.err(
                span,
                format!("{what} may not depend on inputs or first-order states (their time derivatives are not part of the mechanics); use them in forces, torques and outputs"),
            ));
        }
        Ok(())
    }

    fn parameter(&mut self, name: &str, call: &syn::ExprCall) -> R<Value> {
        let args: Vec<&syn::Expr> = call.args.iter().collect();
        if args.len() != 1 {
            return Err(self.err(
                call.span(),
                format!(
                    "`parameter` takes one default value (a number or [x, y, z]), got {} arguments",
                    args.len()
                ),
            ));
        }
        let arg = args[0];
        if let syn::Expr::Array(_) | syn::Expr::Tuple(_) = strip_paren(arg) {
            let elems: Vec<&syn::Expr> = match strip_paren(arg) {
                syn::Expr::Array(a) => a.elems.iter().collect(),
                syn::Expr::Tuple(t) => t.elems.iter().collect(),
                _ => unreachable!("matched above"),
            };
            if elems.len() != 3 {
                return Err(self.err(
                    arg.span(),
                    format!("a vector parameter has 3 components, found {}", elems.len()),
                ));
            }
            let mut ids = [self.mech.arena.zero(); 3];
            for (k, e) in elems.iter().enumerate() {
                let d = self.constant(e, "a default component")?;
                let pname = format!("{name}_{}", ["x", "y", "z"][k]);
                ids[k] = self.mech.arena.new_param(&pname);
                self.parameters.push(Parameter {
                    name: pname,
                    default: d,
                });
            }
            return Ok(Value::Triple(ids));
        }
        let d = self.constant(arg, "the default value")?;
        let p = self.mech.arena.new_param(name);
        self.parameters.push(Parameter {
            name: name.to_string(),
            default: d,
        });
        Ok(Value::Scalar(p))
    }

    /// A numeric constant (defaults, initial values): any expression of numbers.
    fn constant(&mut self, e: &syn::Expr, what: &str) -> R<f64> {
        let v = self.expr(e)?;
        if let Value::Scalar(x) = v {
            if self.mech.arena.is_parameter_only(x)
                && self
                    .mech
                    .arena
                    .reachable(&[x])
                    .iter()
                    .all(|n| !matches!(self.mech.arena.node(*n), crate::expr::Node::Sym(_)))
            {
                let val = Evaluator::new(&self.mech.arena, &[x]).eval(&Inputs::default())[0];
                if val.is_finite() {
                    return Ok(val);
                }
            }
            return Err(self.err(e.span(), format!("{what} must be a number")));
        }
        Err(self.err(
            e.span(),
            format!("{what} must be a number, found {}", v.kind()),
        ))
    }

    // ----- expressions -----

    pub fn expr(&mut self, e: &syn::Expr) -> R<Value> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            self.depth = 0;
            return Err(self.err(
                e.span(),
                format!("expression nested more than {MAX_DEPTH} deep"),
            ));
        }
        let r = self.expr_inner(e);
        self.depth = self.depth.saturating_sub(1);
        r
    }

    fn expr_inner(&mut self, e: &syn::Expr) -> R<Value> {
        match e {
            syn::Expr::Lit(l) => self.literal(&l.lit),
            syn::Expr::Paren(p) => self.expr(&p.expr),
            syn::Expr::Group(g) => self.expr(&g.expr),
            syn::Expr::Reference(r) => self.expr(&r.expr),
            syn::Expr::Path(p) => self.path_value(p),
            syn::Expr::Unary(u) => self.unary(u),
            syn::Expr::Binary(b) => self.binary(b),
            syn::Expr::Call(c) => self.call(c),
            syn::Expr::MethodCall(m) => self.method_call(m),
            syn::Expr::Field(f) => self.field(f),
            syn::Expr::Tuple(t) => self.sequence(t.elems.iter(), t.span()),
            syn::Expr::Array(a) => self.sequence(a.elems.iter(), a.span()),
            syn::Expr::ForLoop(f) => Err(self.err(
                f.for_token.span(),
                "loops are not part of the model language: write each statement out".into(),
            )),
            syn::Expr::While(w) => Err(self.err(
                w.while_token.span(),
                "loops are not part of the model language: write each statement out".into(),
            )),
            syn::Expr::Loop(l) => Err(self.err(
                l.loop_token.span(),
                "loops are not part of the model language: write each statement out".into(),
            )),
            syn::Expr::Closure(c) => Err(self.err(
                c.or1_token.span(),
                "closures are not part of the model language".into(),
            )),
            syn::Expr::If(i) => Err(self.err(
                i.if_token.span(),
                "`if` is not part of the model language; use `piecewise(cond, a, b)`".into(),
            )),
            syn::Expr::Assign(a) => Err(self.err(
                a.eq_token.span(),
                "assignment is not part of the model language; bind a new name with `let`".into(),
            )),
            syn::Expr::Macro(m) => Err(self.err(
                m.mac.path.span(),
                format!(
                    "macros are not part of the model language (found `{}!`)",
                    path_str(&m.mac.path)
                ),
            )),
            other => Err(self.err(
                other.span(),
                format!("unsupported syntax in a model: `{}`", snippet(other)),
            )),
        }
    }

    fn literal(&mut self, lit: &syn::Lit) -> R<Value> {
        let a = &mut self.mech.arena;
        match lit {
            syn::Lit::Int(i) => match i.base10_digits().parse::<i64>() {
                Ok(n) => Ok(Value::Scalar(a.int(n))),
                Err(_) => match i.base10_digits().parse::<f64>() {
                    Ok(x) => Ok(Value::Scalar(a.float(x))),
                    Err(_) => Err(self.err(i.span(), "integer literal out of range".into())),
                },
            },
            syn::Lit::Float(f) => match f.base10_digits().parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(Value::Scalar(a.float(x))),
                _ => Err(self.err(f.span(), "float literal out of range".into())),
            },
            syn::Lit::Str(s) => Ok(Value::Str(s.value())),
            other => Err(self.err(other.span(), "expected a number or a string literal".into())),
        }
    }

    fn path_value(&mut self, p: &syn::ExprPath) -> R<Value> {
        let name = path_str(&p.path);
        if let Some(v) = self.bindings.get(&name) {
            if matches!(v, Value::Poisoned) {
                return Err(self.err(p.span(), POISONED.into()));
            }
            return Ok(v.clone());
        }
        match name.as_str() {
            "PI"
            | "pi"
            | "std::f64::consts::PI"
            | "f64::consts::PI"
            | "consts::PI"
            | "core::f64::consts::PI" => {
                return Ok(Value::Scalar(self.mech.arena.float(std::f64::consts::PI)));
            }
            "TAU" | "std::f64::consts::TAU" | "f64::consts::TAU" => {
                return Ok(Value::Scalar(self.mech.arena.float(std::f64::consts::TAU)));
            }
            _ => {}
        }
        let mut msg = format!("unknown name `{name}`");
        if let Some(s) = suggest(&name, self.bindings.keys().map(String::as_str)) {
            msg.push_str(&format!("; did you mean `{s}`?"));
        } else {
            msg.push_str("; bind it first with `let`");
        }
        Err(self.err(p.span(), msg))
    }

    fn sequence<'b>(
        &mut self,
        elems: impl Iterator<Item = &'b syn::Expr>,
        _span: Span,
    ) -> R<Value> {
        let mut vals = Vec::new();
        for e in elems {
            vals.push(self.expr(e)?);
        }
        if vals.len() == 3 && vals.iter().all(|v| matches!(v, Value::Scalar(_))) {
            let ids: Vec<ExprId> = vals
                .iter()
                .map(|v| {
                    if let Value::Scalar(x) = v {
                        *x
                    } else {
                        unreachable!("checked scalar")
                    }
                })
                .collect();
            return Ok(Value::Triple([ids[0], ids[1], ids[2]]));
        }
        Ok(Value::Tuple(vals))
    }

    fn unary(&mut self, u: &syn::ExprUnary) -> R<Value> {
        let v = self.expr(&u.expr)?;
        match (&u.op, v) {
            (syn::UnOp::Neg(_), Value::Scalar(x)) => {
                let r = self.mech.arena.neg(x);
                Ok(Value::Scalar(r))
            }
            (syn::UnOp::Neg(_), Value::Vector(v)) => Ok(Value::Vector(self.mech.neg(&v))),
            (syn::UnOp::Neg(_), Value::Triple(t)) => {
                Ok(Value::Triple(t.map(|x| self.mech.arena.neg(x))))
            }
            (syn::UnOp::Deref(_), v) => Ok(v),
            (op, v) => Err(self.err(
                op.span(),
                format!("this operator does not apply to {}", v.kind()),
            )),
        }
    }

    fn binary(&mut self, b: &syn::ExprBinary) -> R<Value> {
        use syn::BinOp as B;
        let l = self.expr(&b.left)?;
        let r = self.expr(&b.right)?;
        let span = b.op.span();
        let a = &mut self.mech.arena;
        let out = match (&b.op, l, r) {
            (B::Add(_), Value::Scalar(x), Value::Scalar(y)) => Value::Scalar(a.add2(x, y)),
            (B::Sub(_), Value::Scalar(x), Value::Scalar(y)) => Value::Scalar(a.sub(x, y)),
            (B::Mul(_), Value::Scalar(x), Value::Scalar(y)) => Value::Scalar(a.mul2(x, y)),
            (B::Div(_), Value::Scalar(x), Value::Scalar(y)) => {
                if a.is_zero(y) {
                    return Err(self.err(b.right.span(), "division by zero".into()));
                }
                Value::Scalar(a.div(x, y))
            }
            (B::Add(_), Value::Vector(x), Value::Vector(y)) => Value::Vector(self.mech.add(&x, &y)),
            (B::Sub(_), Value::Vector(x), Value::Vector(y)) => Value::Vector(self.mech.sub(&x, &y)),
            (B::Mul(_), Value::Scalar(s), Value::Vector(v))
            | (B::Mul(_), Value::Vector(v), Value::Scalar(s)) => {
                Value::Vector(self.mech.scale(&v, s))
            }
            (B::Div(_), Value::Vector(v), Value::Scalar(s)) => {
                if a.is_zero(s) {
                    return Err(self.err(b.right.span(), "division by zero".into()));
                }
                let r = a.recip(s);
                Value::Vector(self.mech.scale(&v, r))
            }
            (B::Gt(_), Value::Scalar(x), Value::Scalar(y)) => {
                Value::Condition(a.sub(x, y), CondKind::Positive)
            }
            (B::Lt(_), Value::Scalar(x), Value::Scalar(y)) => {
                Value::Condition(a.sub(y, x), CondKind::Positive)
            }
            (B::Ge(_), Value::Scalar(x), Value::Scalar(y)) => {
                Value::Condition(a.sub(x, y), CondKind::NonNegative)
            }
            (B::Le(_), Value::Scalar(x), Value::Scalar(y)) => {
                Value::Condition(a.sub(y, x), CondKind::NonNegative)
            }
            (B::Eq(_), Value::Scalar(x), Value::Scalar(y)) => {
                Value::Condition(a.sub(x, y), CondKind::Zero)
            }
            (B::Mul(_), Value::Vector(_), Value::Vector(_)) => {
                return Err(self.err(
                    span,
                    "cannot multiply two vectors with `*`; use `dot` or `cross`".into(),
                ));
            }
            (op, l, r) => {
                let opname = snippet(op);
                let hint = match (&l, &r) {
                    (Value::Vector(_), Value::Scalar(_)) | (Value::Scalar(_), Value::Vector(_)) => {
                        "; a vector cannot stand where a scalar belongs (take `.magnitude()` or a `dot` product)"
                    }
                    (Value::Triple(_), _) | (_, Value::Triple(_)) => {
                        "; give the components a frame with `N.vector([x, y, z])`"
                    }
                    _ => "",
                };
                return Err(self.err(
                    span,
                    format!(
                        "`{opname}` does not apply to {} and {}{hint}",
                        l.kind(),
                        r.kind()
                    ),
                ));
            }
        };
        self.check_defined(&out, b.span())?;
        Ok(out)
    }

    /// Refuses values that have no real value (`1/0`, `sqrt(-1)`).
    pub fn check_defined(&self, v: &Value, span: Span) -> R<()> {
        let a = &self.mech.arena;
        let bad = match v {
            Value::Scalar(x) | Value::Condition(x, _) => a.is_undefined(*x),
            Value::Vector(vv) => vv.components().any(|x| a.is_undefined(x)),
            Value::Triple(t) => t.iter().any(|x| a.is_undefined(*x)),
            _ => false,
        };
        if bad {
            return Err(self.err(span, "this expression has no real value (a division by zero, or a function outside its domain, on constants)".into()));
        }
        Ok(())
    }

    fn field(&mut self, f: &syn::ExprField) -> R<Value> {
        let base = self.expr(&f.base)?;
        match (&f.member, base) {
            (syn::Member::Named(id), Value::Frame(fr)) => {
                let axis = match id.to_string().as_str() {
                    "x" => 0,
                    "y" => 1,
                    "z" => 2,
                    other => {
                        return Err(self.err(
                            id.span(),
                            format!("a frame has unit vectors `x`, `y` and `z`, not `{other}`"),
                        ));
                    }
                };
                Ok(Value::Vector(self.mech.unit_vector(fr, axis)))
            }
            (syn::Member::Unnamed(i), Value::Tuple(items)) => items
                .get(i.index as usize)
                .cloned()
                .ok_or_else(|| self.err(i.span, format!("this tuple has {} parts", items.len()))),
            (syn::Member::Unnamed(i), Value::Triple(t)) => t
                .get(i.index as usize)
                .map(|x| Value::Scalar(*x))
                .ok_or_else(|| self.err(i.span, "a 3-tuple has parts 0, 1 and 2".into())),
            (m, v) => Err(self.err(
                m.span(),
                format!("no field `{}` on {}", snippet(m), v.kind()),
            )),
        }
    }

    // ----- random identity tests for wrapping points -----

    fn next_unit(&mut self) -> f64 {
        // splitmix64: deterministic, so derivation is reproducible.
        self.rng = self.rng.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.rng;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Makes sure `point` lies on a wrapping surface, given |r|² − R² as
    /// `residual`. Canonical zero proves it; otherwise the residual is
    /// evaluated at random parameter values and configurations: zero at all
    /// of them means an identity; zero only at the defaults makes it a
    /// constraint checked whenever the model is evaluated; nonzero at the
    /// defaults is an error here.
    pub fn require_on_surface(
        &mut self,
        residual: ExprId,
        radius: ExprId,
        what: &str,
        span: Span,
    ) -> R<()> {
        if self.mech.arena.is_zero(residual) {
            return Ok(());
        }
        let rr = self.mech.arena.powi(radius, 2);
        let ev = Evaluator::new(&self.mech.arena, &[residual, rr]);
        let defaults: Vec<f64> = self.parameters.iter().map(|p| p.default).collect();
        let q0: Vec<f64> = self.coordinates.iter().map(|c| c.initial_value).collect();
        let close = |v: &[f64]| v[0].abs() <= 1e-9 * v[1].abs().max(1.0);
        let at_default = ev.eval(&Inputs {
            params: &defaults,
            q: &q0,
            ..Default::default()
        });
        if !close(&at_default) {
            return Err(self.err(
                span,
                format!("{what} is not on the surface: |r|² − R² = {:.6} at the default parameters and initial coordinates", at_default[0]),
            ));
        }
        let mut finite = 0;
        let mut identity = true;
        for _ in 0..16 {
            let params: Vec<f64> = defaults
                .iter()
                .map(|d| {
                    if *d == 0.0 {
                        self.next_unit() - 0.5
                    } else {
                        d * (0.5 + self.next_unit())
                    }
                })
                .collect();
            let q: Vec<f64> = q0
                .iter()
                .map(|x| x + 3.0 * (self.next_unit() - 0.5))
                .collect();
            let v = ev.eval(&Inputs {
                params: &params,
                q: &q,
                ..Default::default()
            });
            if v.iter().all(|x| x.is_finite()) {
                finite += 1;
                identity &= close(&v);
            }
        }
        if identity && finite >= 4 {
            return Ok(());
        }
        self.constraints.push(Constraint {
            description: format!("{what} must lie on the surface"),
            expr: residual,
            kind: CondKind::Zero,
            scale: Some(rr),
        });
        Ok(())
    }

    // ----- assembly -----

    fn finish(mut self, func: &syn::ItemFn, file: &str) -> R<Model> {
        let name_span = func.sig.ident.span();
        if self.coordinates.is_empty() {
            return Err(self.err(name_span, "a model needs at least one generalized coordinate: `let q = coordinate(0.0, 0.0);`".into()));
        }
        let needs_frame = self
            .particles
            .first()
            .map(|p| p.2)
            .or(self.bodies.first().map(|b| b.1))
            .or(self.forces.first().map(|f| f.2));
        let n_frame = match (self.mech.inertial_frame(), needs_frame) {
            (Some(f), _) => Some(f),
            (None, Some(span)) => {
                return Err(self.err(span, "bodies and loads need an inertial frame: `let N = ReferenceFrame::inertial();`".into()));
            }
            (None, None) => None,
        };
        let nq = self.coordinates.len();
        let mut q_terms: Vec<Vec<ExprId>> = vec![Vec::new(); nq];
        for (p, force, span) in self.forces.clone() {
            let n = n_frame.expect("checked above");
            let v = self.mech.vel(p, n).map_err(|e| self.err(span, e.0))?;
            for (i, qt) in q_terms.iter_mut().enumerate() {
                let pv = self.mech.partial(&v, Symbol::Speed(i as u32));
                qt.push(self.mech.dot(&force, &pv));
            }
        }
        for (fr, torque, _span) in self.torques.clone() {
            let n = n_frame.expect("a torque implies a frame");
            let w = self.mech.ang_vel(fr, n);
            for (i, qt) in q_terms.iter_mut().enumerate() {
                let pw = self.mech.partial(&w, Symbol::Speed(i as u32));
                qt.push(self.mech.dot(&torque, &pw));
            }
        }
        for (c, len) in self.dampers.clone() {
            // Q_i = −c · L̇ · ∂L/∂q_i
            let a = &mut self.mech.arena;
            let ldot = a.time_derivative(len);
            for (i, qt) in q_terms.iter_mut().enumerate() {
                let dl = a.diff(len, Symbol::Coord(i as u32));
                let t = a.mul(&[c, ldot, dl]);
                qt.push(a.neg(t));
            }
        }
        for (len, f) in self.path_forces.clone() {
            // Virtual work: Q_i = −F ∂L/∂q_i, exact for moving attachments
            // and moving obstacles alike.
            let a = &mut self.mech.arena;
            for (i, qt) in q_terms.iter_mut().enumerate() {
                let dl = a.diff(len, Symbol::Coord(i as u32));
                let t = a.mul2(f, dl);
                qt.push(a.neg(t));
            }
        }
        for (i, f) in self.direct_forces.clone() {
            q_terms[i as usize].push(f);
        }
        let q: Vec<ExprId> = q_terms.iter().map(|ts| self.mech.arena.add(ts)).collect();
        let (asked, asked_span) = match self.formulation {
            Some((f, span)) => (f, Some(span)),
            None => (None, None),
        };
        // Small trees are derived both ways and keep the shorter equations:
        // Lagrange's canonical forms can beat the recursion on a body or two
        // (a particle on a sphere), never on a chain.
        let before = (asked.is_none() && nq < COMPARE_BELOW).then(|| self.mech.clone());
        let tree = match (asked, n_frame) {
            (Some(Formulation::Lagrange), _) => Err("asked for by the model".to_string()),
            (_, None) => Err("the model has no bodies".to_string()),
            _ if !self.kinetic.is_empty() => {
                Err("the model gives a kinetic energy of its own".to_string())
            }
            _ => {
                let particles: Vec<(PointId, ExprId)> =
                    self.particles.iter().map(|p| (p.0, p.1)).collect();
                let bodies: Vec<RigidBody> = self.bodies.iter().map(|b| b.0.clone()).collect();
                let input = TreeInput {
                    n: nq,
                    particles: &particles,
                    bodies: &bodies,
                    gravity: self.gravity.as_ref().map(|g| &g.0),
                };
                self.mech.tree_equations(&input).map_err(|e| e.0)
            }
        };
        let (t, v, eqs, formulation, reason) = match tree {
            Ok(tree) => {
                let a = &mut self.mech.arena;
                let v_user = a.add(&self.potential);
                let mut forcing = Vec::with_capacity(nq);
                for (i, (&qi, &bias)) in q.iter().zip(&tree.bias).enumerate() {
                    let dv = a.diff(v_user, Symbol::Coord(i as u32));
                    let fi = a.sub(qi, dv);
                    forcing.push(a.add2(fi, bias));
                }
                let v = a.add2(v_user, tree.gravity_potential);
                let eqs = crate::lagrange::Equations {
                    mass_matrix: tree.mass_matrix,
                    forcing,
                };
                let tree_cost = equation_cost(&self.mech.arena, &eqs);
                let mut chosen = (
                    tree.kinetic_energy,
                    v,
                    eqs,
                    Formulation::Recursive,
                    "a kinematic tree".to_string(),
                );
                if let Some(before) = before {
                    let tree_mech = std::mem::replace(&mut self.mech, before);
                    let lagrange = self
                        .lagrange(n_frame, &q)
                        .ok()
                        .map(|l| (equation_cost(&self.mech.arena, &l.2), l));
                    match lagrange {
                        Some((cost, (t, v, eqs))) if cost < tree_cost => {
                            let why = format!(
                                "a kinematic tree, but Lagrange's equations are shorter here ({cost} nodes against {tree_cost})"
                            );
                            chosen = (t, v, eqs, Formulation::Lagrange, why);
                        }
                        _ => self.mech = tree_mech,
                    }
                }
                chosen
            }
            Err(why) => {
                if let (Some(Formulation::Recursive), Some(span)) = (asked, asked_span) {
                    return Err(self.err(
                        span,
                        format!("the recursive formulation needs a kinematic tree: {why}"),
                    ));
                }
                let (t, v, eqs) = self.lagrange(n_frame, &q)?;
                (t, v, eqs, Formulation::Lagrange, why)
            }
        };
        // Differentiating can overflow a constant (`x.powf(1.5e308)` twice
        // differentiated): the equations then have no real value.
        {
            let a = &self.mech.arena;
            let bad = eqs
                .mass_matrix
                .iter()
                .chain(&eqs.forcing)
                .chain([&t, &v])
                .any(|&e| a.is_undefined(e));
            if bad {
                return Err(self.err(
                    name_span,
                    "the equations of motion have no real value: a constant overflows f64 (or divides by zero) when they are derived; check very large literals or exponents".into(),
                ));
            }
        }
        // A coordinate nothing with inertia moves has a zero row in M: its
        // acceleration is undefined at every state, a mistake in the model.
        for i in 0..nq {
            if self.mech.arena.is_zero(eqs.mass_matrix[i * nq + i]) {
                let name = self.coordinates[i].name.clone();
                return Err(self.err(
                    self.coordinate_spans[i],
                    format!(
                        "`{name}` has no inertia: nothing with a mass or an inertia moves with it, so M is singular everywhere (attach a particle or a body that it moves, or give a `kinetic_energy` in `{name}.dt()`)"
                    ),
                ));
            }
        }
        let mut state_rates = Vec::with_capacity(self.states.len());
        for (i, r) in self.state_rates.iter().enumerate() {
            match r {
                Some(r) => state_rates.push(*r),
                None => {
                    return Err(self.err(
                        self.state_spans[i],
                        format!(
                            "the state `{}` has no rate: give one with `rate({}, …)` or `state(z0, rate)`",
                            self.states[i].name, self.states[i].name
                        ),
                    ));
                }
            }
        }
        if let Some(k) = eqs
            .mass_matrix
            .iter()
            .position(|&m| self.mech.arena.has_state_or_input(m))
        {
            let i = k / nq;
            return Err(self.err(
                self.coordinate_spans[i],
                "the mass matrix depends on an input or a first-order state; inertia must depend on the coordinates only".into(),
            ));
        }
        let name = func.sig.ident.to_string();
        let scene = self.scene();
        Ok(Model {
            scene,
            name,
            file: file.to_string(),
            arena: self.mech.arena,
            coordinates: self.coordinates,
            states: self.states,
            state_rates,
            inputs: self.inputs,
            parameters: self.parameters,
            outputs: self.outputs,
            constraints: self.constraints,
            kinetic_energy: t,
            potential_energy: v,
            generalized_forces: q,
            mass_matrix: eqs.mass_matrix,
            forcing: eqs.forcing,
            formulation,
            formulation_reason: reason,
        })
    }

    /// T, V and the equations by Lagrange's method.
    fn lagrange(
        &mut self,
        n_frame: Option<FrameId>,
        q: &[ExprId],
    ) -> R<(ExprId, ExprId, crate::lagrange::Equations)> {
        let mut t_terms = self.kinetic.clone();
        let mut v_terms = self.potential.clone();
        let gravity = self.gravity.clone();
        for (p, m, span) in self.particles.clone() {
            let n = n_frame.expect("checked above");
            let t = self
                .mech
                .particle_kinetic_energy(p, m, n)
                .map_err(|e| self.err(span, e.0))?;
            t_terms.push(t);
            if let Some((g, gspan)) = &gravity {
                let r = self
                    .mech
                    .pos_from_fixed(p)
                    .map_err(|e| self.err(*gspan, e.0))?;
                let gr = self.mech.dot(g, &r);
                let v = self.mech.arena.mul2(m, gr);
                v_terms.push(self.mech.arena.neg(v));
            }
        }
        for (b, span) in self.bodies.clone() {
            let n = n_frame.expect("checked above");
            let t = self
                .mech
                .body_kinetic_energy(&b, n)
                .map_err(|e| self.err(span, e.0))?;
            t_terms.push(t);
            if let Some((g, gspan)) = &gravity {
                let r = self
                    .mech
                    .pos_from_fixed(b.center)
                    .map_err(|e| self.err(*gspan, e.0))?;
                let gr = self.mech.dot(g, &r);
                let v = self.mech.arena.mul2(b.mass, gr);
                v_terms.push(self.mech.arena.neg(v));
            }
        }
        let nq = self.coordinates.len();
        let a = &mut self.mech.arena;
        let t = a.add(&t_terms);
        let t = crate::lagrange::quadratic_form(a, t, nq);
        let v = a.add(&v_terms);
        let lag = a.sub(t, v);
        let eqs = lagranges_equations(a, lag, q);
        Ok((t, v, eqs))
    }

    /// The picture's [`Scene`], in the inertial frame; empty without one.
    /// Items whose position is not defined (a free point) are left out: a
    /// picture is never a reason to reject a model.
    fn scene(&mut self) -> Scene {
        let mut scene = Scene::default();
        let Some(n) = self.mech.inertial_frame() else {
            return scene;
        };
        let mut names: Vec<(String, PointId)> = self
            .bindings
            .iter()
            .filter_map(|(k, v)| match v {
                Value::Point(p) => Some((k.clone(), *p)),
                _ => None,
            })
            .collect();
        names.sort();
        let tangent: std::collections::HashSet<PointId> = self
            .paths_made
            .iter()
            .flat_map(|p| p.wraps().flat_map(|w| [w.t1, w.t2]))
            .collect();
        let mut index: HashMap<PointId, usize> = HashMap::new();
        let mut point = |mech: &mut Mechanics, scene: &mut Scene, p: PointId| -> Option<usize> {
            if let Some(&i) = index.get(&p) {
                return Some(i);
            }
            let r = mech.pos_from_fixed(p).ok()?;
            // Unbound tangent points go unlabelled; other points by id.
            let name = names.iter().find(|(_, q)| *q == p).map_or_else(
                || {
                    if tangent.contains(&p) {
                        String::new()
                    } else {
                        format!("P{}", p.0)
                    }
                },
                |(k, _)| k.clone(),
            );
            scene.points.push((name, mech.express(&r, n)));
            index.insert(p, scene.points.len() - 1);
            Some(scene.points.len() - 1)
        };
        let mut surfaces: Vec<Geometry> = Vec::new();
        for g in std::mem::take(&mut self.surfaces_made) {
            let s = match &g {
                Geometry::Sphere { radius, center } => {
                    let Ok(c) = self.mech.pos_from_fixed(*center) else {
                        continue;
                    };
                    SceneSurface::Sphere {
                        center: self.mech.express(&c, n),
                        radius: *radius,
                    }
                }
                Geometry::Cylinder {
                    radius,
                    center,
                    axis,
                } => {
                    let Ok(c) = self.mech.pos_from_fixed(*center) else {
                        continue;
                    };
                    SceneSurface::Cylinder {
                        center: self.mech.express(&c, n),
                        axis: self.mech.express(axis, n),
                        radius: *radius,
                    }
                }
            };
            if !scene.surfaces.contains(&s) {
                scene.surfaces.push(s);
                surfaces.push(g);
            }
        }
        for (a, b) in std::mem::take(&mut self.measured_segments) {
            if let (Some(i), Some(j)) = (
                point(&mut self.mech, &mut scene, a),
                point(&mut self.mech, &mut scene, b),
            ) && !scene.segments.contains(&(i, j))
            {
                scene.segments.push((i, j));
            }
        }
        for path in std::mem::take(&mut self.paths_made) {
            for piece in &path.pieces {
                let mut segment = |mech: &mut Mechanics, scene: &mut Scene, a, b| {
                    if let (Some(i), Some(j)) = (point(mech, scene, a), point(mech, scene, b))
                        && !scene.segments.contains(&(i, j))
                    {
                        scene.segments.push((i, j));
                    }
                };
                match piece {
                    Piece::Straight(a, b) => segment(&mut self.mech, &mut scene, *a, *b),
                    Piece::Wrap(w) => {
                        segment(&mut self.mech, &mut scene, w.from, w.t1);
                        segment(&mut self.mech, &mut scene, w.t2, w.to);
                        let center = match &w.obstacle.geometry {
                            Geometry::Sphere { center, .. } | Geometry::Cylinder { center, .. } => {
                                *center
                            }
                        };
                        let (Some(t1), Some(t2), Ok(c)) = (
                            point(&mut self.mech, &mut scene, w.t1),
                            point(&mut self.mech, &mut scene, w.t2),
                            self.mech.pos_from_fixed(center),
                        ) else {
                            continue;
                        };
                        let wrap = SceneWrap {
                            t1,
                            t2,
                            center: self.mech.express(&c, n),
                            axis: self.mech.express(&w.axis, n),
                            sweep: w.sweep,
                        };
                        if !scene.wraps.contains(&wrap) {
                            scene.wraps.push(wrap);
                        }
                    }
                }
            }
        }
        for (g, a, b) in std::mem::take(&mut self.measured_arcs) {
            let Some(k) = surfaces.iter().position(|s| *s == g) else {
                continue;
            };
            if let (Some(i), Some(j)) = (
                point(&mut self.mech, &mut scene, a),
                point(&mut self.mech, &mut scene, b),
            ) && !scene.arcs.contains(&(k, i, j))
            {
                scene.arcs.push((k, i, j));
            }
        }
        scene
    }

    pub fn func_scalar(&mut self, f: Func, x: ExprId) -> ExprId {
        self.mech.arena.func(f, x)
    }
}

pub(super) fn path_str(p: &syn::Path) -> String {
    p.segments
        .iter()
        .map(|s| s.ident.to_string())
        .collect::<Vec<_>>()
        .join("::")
}

pub(super) fn strip_paren(e: &syn::Expr) -> &syn::Expr {
    match e {
        syn::Expr::Paren(p) => strip_paren(&p.expr),
        _ => e,
    }
}

/// A short rendering of some syntax, for messages.
pub(super) fn snippet(t: &impl quote::ToTokens) -> String {
    let s = t.to_token_stream().to_string();
    if s.chars().count() > 40 {
        format!("{}…", s.chars().take(40).collect::<String>())
    } else {
        s
    }
}

/// The closest known name, when close enough to be a likely typo.
pub(super) fn suggest<'a>(name: &str, known: impl Iterator<Item = &'a str>) -> Option<String> {
    let mut best: Option<(usize, &str)> = None;
    for k in known {
        let d = levenshtein(name, k);
        if d <= 2.max(name.len() / 3) && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, k));
        }
    }
    best.map(|(_, k)| k.to_string())
}

fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != *cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}
