//! The interpreter: statements, bindings, operators. Calls and methods are
//! in `builtins.rs`; the model is assembled from what they record.

use std::collections::HashMap;

use proc_macro2::Span;
use syn::ext::IdentExt;
use syn::spanned::Spanned;

use super::value::{CondKind, Value};
use crate::error::Diagnostic;
use crate::expr::{Evaluator, ExprId, Func, Inputs};
use crate::mechanics::system::{StateDecl, System};
use crate::mechanics::{Mechanics, PointId};
use crate::model::{Constraint, Coordinate, Model, ModelInput, Parameter, State};

pub(super) type MakeDiag<'a> = dyn Fn(Span, String) -> Diagnostic + 'a;

/// Deepest expression nesting the interpreter follows.
const MAX_DEPTH: usize = 400;

pub(super) struct Interp<'a> {
    pub mech: Mechanics,
    diag: &'a MakeDiag<'a>,
    bindings: HashMap<String, Value>,
    /// Names that declare symbols, to refuse a second declaration.
    declared: HashMap<String, (&'static str, Span)>,
    /// What the model is made of, as the statements declare it.
    pub sys: System<Span>,
    /// Musculotendons `actuator` has made act, by name.
    pub muscles: HashMap<String, super::muscles::MuscleInstance>,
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
        sys: System::default(),
        muscles: HashMap::new(),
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
        syn::Pat::Ident(pi) => vec![pi.ident.unraw().to_string()],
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
                // `r#loop` names the model's `loop`: generated names carry no `r#`.
                let name = pi.ident.unraw().to_string();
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
                        syn::Pat::Ident(pi) => self.bind(&pi.ident.unraw().to_string(), v),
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
        self.sys.coordinates.push((
            Coordinate {
                name: name.to_string(),
                initial_value: init[0],
                initial_speed: init[1],
            },
            call.func.span(),
        ));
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
        let (z, i) = self.push_state(name, z0, call.func.span());
        if let Some(r) = args.get(1) {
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

    /// Declares a first-order state (its rate to come): its symbol and index.
    pub(super) fn push_state(&mut self, name: &str, initial: f64, at: Span) -> (ExprId, usize) {
        let z = self.mech.arena.new_state(name);
        self.sys.states.push(StateDecl {
            state: State {
                name: name.to_string(),
                initial_value: initial,
                defined_by: None,
            },
            rate: None,
            at,
        });
        (z, self.sys.states.len() - 1)
    }

    /// Records ż_i, refusing a second rate and accelerations.
    pub(super) fn set_rate(&mut self, i: usize, rate: ExprId, span: Span) -> R<()> {
        if self.sys.states[i].rate.is_some() {
            return Err(self.err(
                span,
                format!(
                    "the state `{}` already has a rate",
                    self.sys.states[i].state.name
                ),
            ));
        }
        if self.mech.arena.has_accel(rate) {
            return Err(self.err(span, "a rate may not depend on accelerations".into()));
        }
        self.sys.states[i].rate = Some(rate);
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
        let taken = self.sys.inputs.iter().any(|u| u.name == name)
            || self.sys.coordinates.iter().any(|c| c.0.name == name)
            || self.sys.states.iter().any(|z| z.state.name == name)
            || self.sys.parameters.iter().any(|p| p.name == name);
        if taken {
            return Err(self.err(
                span,
                format!("the name `{name}` is already taken; inputs need names of their own"),
            ));
        }
        self.sys.inputs.push(ModelInput {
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
                self.sys.parameters.push(Parameter {
                    name: pname,
                    default: d,
                });
            }
            return Ok(Value::Triple(ids));
        }
        let d = self.constant(arg, "the default value")?;
        let p = self.mech.arena.new_param(name);
        self.sys.parameters.push(Parameter {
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
        let defaults: Vec<f64> = self.sys.parameters.iter().map(|p| p.default).collect();
        let q0: Vec<f64> = self
            .sys
            .coordinates
            .iter()
            .map(|c| c.0.initial_value)
            .collect();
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
        self.sys.constraints.push(Constraint {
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
        let d = crate::equations::derive(&mut self.mech, &self.sys)
            .map_err(|e| self.err(e.at.unwrap_or(name_span), e.message))?;
        let names: Vec<(String, PointId)> = self
            .bindings
            .iter()
            .filter_map(|(k, v)| match v {
                Value::Point(p) => Some((k.clone(), *p)),
                _ => None,
            })
            .collect();
        let sys = self.sys;
        let scene = sys.scene.draw(&mut self.mech, &names);
        Ok(Model {
            scene,
            name: func.sig.ident.to_string(),
            file: file.to_string(),
            arena: self.mech.arena,
            coordinates: sys.coordinates.into_iter().map(|c| c.0).collect(),
            states: sys.states.into_iter().map(|z| z.state).collect(),
            state_rates: d.state_rates,
            inputs: sys.inputs,
            parameters: sys.parameters,
            outputs: sys.outputs,
            constraints: sys.constraints,
            kinetic_energy: d.kinetic_energy,
            potential_energy: d.potential_energy,
            generalized_forces: d.generalized_forces,
            mass_matrix: d.mass_matrix,
            forcing: d.forcing,
            formulation: d.formulation,
            formulation_reason: d.reason,
            articulated: d.articulated,
        })
    }

    pub fn func_scalar(&mut self, f: Func, x: ExprId) -> ExprId {
        self.mech.arena.func(f, x)
    }
}

pub(super) fn path_str(p: &syn::Path) -> String {
    p.segments
        .iter()
        .map(|s| s.ident.unraw().to_string())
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
