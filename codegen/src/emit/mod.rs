//! Emitters: one backend per language over the optimizer's program.
//!
//! **Invariant:** the emitters know nothing about mechanics or the
//! expression DAG; they print [`crate::optimize::Program`] and nothing else.
//! Output is deterministic: the same program gives byte-identical text.

pub mod c;
pub mod manifest;
pub mod rust;
mod writer;

pub use writer::SourceWriter;

use crate::optimize::{Expr, Function, Program, Stmt, Test};
use crate::trig::Trig;

/// The version written into generated files and the C version macro.
pub const SINEW_VERSION: &str = env!("CARGO_PKG_VERSION");

/// Bumped when the generated C ABI (signatures, array layouts) changes.
/// 2: `<model>_energy` returns a status code (2 when T + V is not finite)
/// and writes the energy through a pointer, like the other functions.
/// 3: x = [q; qd; z] and the inputs u. 4: the exact Jacobians and the
/// implicit form. 5: `<model>_rhs_batch`.
pub const ABI_VERSION: u32 = 5;

/// How an expression's leaves are spelled: in a function of one state, or
/// as lane `l` of a block of states in a batched rhs (`c/batch.rs`,
/// `rust/batch.rs`). The same for every backend.
#[derive(Clone, Copy)]
pub(crate) struct At {
    kind: crate::optimize::Kind,
    lanes: bool,
}

impl At {
    /// The batched rhs's spelling.
    pub(crate) const LANES_RHS: At = At {
        kind: crate::optimize::Kind::Rhs,
        lanes: true,
    };

    pub(crate) fn one(kind: crate::optimize::Kind) -> At {
        At { kind, lanes: false }
    }

    pub(crate) fn lanes(kind: crate::optimize::Kind) -> At {
        At { kind, lanes: true }
    }
}

/// A function's statements as the backends print them: with the sin/cos
/// kernel, two adjacent independent [`Stmt::SinCos`] become one two-lane
/// call, which computes the same bits faster.
pub(crate) enum Printed<'a> {
    One(&'a Stmt),
    SinCosPair([(u32, u32, &'a Expr); 2]),
}

pub(crate) fn printed<'a>(p: &Program, stmts: &'a [Stmt]) -> Vec<Printed<'a>> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < stmts.len() {
        if p.trig == Trig::Kernel
            && let (
                Stmt::SinCos { sin, cos, arg },
                Some(Stmt::SinCos {
                    sin: s2,
                    cos: c2,
                    arg: a2,
                }),
            ) = (&stmts[i], stmts.get(i + 1))
            && !reads_var(a2, *sin)
            && !reads_var(a2, *cos)
        {
            out.push(Printed::SinCosPair([(*sin, *cos, arg), (*s2, *c2, a2)]));
            i += 2;
            continue;
        }
        out.push(Printed::One(&stmts[i]));
        i += 1;
    }
    out
}

/// What a language prints for each statement of the IR. [`walk`] visits a
/// function's statements in order and calls one method per statement, so
/// the statement structure lives here once and a backend is only its
/// spelling of each (as cbindgen's `LanguageBackend`).
pub(crate) trait StatementBackend {
    /// `let t{var} = value;`
    fn bind(&mut self, var: u32, value: &Expr);
    /// sin and cos of one argument, by the kernel or libm.
    fn sin_cos(&mut self, sin: u32, cos: u32, arg: &Expr);
    /// Two independent sin/cos pairs in one two-lane kernel call.
    fn sin_cos_pair(&mut self, pairs: [(u32, u32, &Expr); 2]);
    /// `out[slot] = value;`
    fn store(&mut self, slot: u32, value: &Expr);
    /// Return `code` unless `value > tol·|scale|` (`> 0` without a scale).
    fn require_pivot(&mut self, value: &Expr, scale: Option<&Expr>, code: i32);
    /// Return the invalid-parameters error for constraint `index` unless
    /// `value` passes `test`.
    fn require_condition(&mut self, value: &Expr, test: Test, scale: Option<&Expr>, index: u32);
    /// Return `code` unless the function's `n_out` results are finite.
    fn require_finite_outputs(&mut self, n_out: usize, code: i32);
}

/// Prints `f`'s statements through `backend`, in order.
pub(crate) fn walk(p: &Program, f: &Function, backend: &mut impl StatementBackend) {
    for item in printed(p, &f.stmts) {
        match item {
            Printed::SinCosPair(pairs) => backend.sin_cos_pair(pairs),
            Printed::One(Stmt::Let { var, value }) => backend.bind(*var, value),
            Printed::One(Stmt::SinCos { sin, cos, arg }) => backend.sin_cos(*sin, *cos, arg),
            Printed::One(Stmt::Store { slot, value }) => backend.store(*slot, value),
            Printed::One(Stmt::RequirePivot { value, scale, code }) => {
                backend.require_pivot(value, scale.as_ref(), *code)
            }
            Printed::One(Stmt::RequireCondition {
                value,
                test,
                scale,
                index,
            }) => backend.require_condition(value, *test, scale.as_ref(), *index),
            Printed::One(Stmt::RequireFiniteOutputs { code }) => {
                backend.require_finite_outputs(f.n_out, *code)
            }
        }
    }
}

/// Whether the C calls the one-lane kernel: a sin/cos pair not printed
/// two at a time.
pub(crate) fn uses_single_sin_cos(p: &Program) -> bool {
    p.functions.iter().any(|f| {
        printed(p, &f.stmts)
            .iter()
            .any(|s| matches!(s, Printed::One(Stmt::SinCos { .. })))
    })
}

/// Whether any function prints a two-lane sin/cos call.
pub(crate) fn uses_sin_cos_pairs(p: &Program) -> bool {
    p.functions.iter().any(|f| {
        printed(p, &f.stmts)
            .iter()
            .any(|s| matches!(s, Printed::SinCosPair(_)))
    })
}

fn reads_var(e: &Expr, v: u32) -> bool {
    e.any(|x| matches!(x, Expr::Var(w) if *w == v))
}

/// `sphere_muscle` → `SphereMuscle`.
pub fn type_name(model: &str) -> String {
    model
        .split('_')
        .filter(|s| !s.is_empty())
        .map(|s| {
            let mut c = s.chars();
            match c.next() {
                Some(f) => f.to_ascii_uppercase().to_string() + c.as_str(),
                None => String::new(),
            }
        })
        .collect()
}

/// A double literal that reads back exactly (shortest round-trip form).
/// The optimizer folds no constant to a non-finite value (the arena makes
/// those undefined, a model error); should one reach here it is C99's
/// `NAN` or `INFINITY`, so the function reports it as error 2 at run time
/// instead of failing to compile.
pub fn float_literal(v: f64) -> String {
    if v.is_nan() {
        return "NAN".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "INFINITY" } else { "-INFINITY" }.into();
    }
    let s = format!("{v:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}
