//! Pivot checks moved to where they cost nothing: after the last output.
//!
//! A check in the middle of a function (a pivot of the solve) is an early
//! return, so the C compiler splits the function into blocks there and
//! sinks every computation the check does not need past it. On a 3-D
//! 20-link chain gcc sank the whole velocity-dependent half of the rhs past
//! the last pivot, where everything the first half had computed was live at
//! once: 7,200 stack accesses, 122 KB of machine code. Checks gathered
//! before the first store are no better (gcc sinks past them just the
//! same); after the last store nothing can move past them, the function is
//! one block in the schedule's order, 110 KB and about 12 % faster.
//!
//! What a caller sees does not change. The return code is the same:
//! statements are pure, so each check sees the same value, and the checks
//! keep their order, so the first that fails decides it. A passing call
//! computes what it computed, bit for bit. A failing call used to return
//! before it used the bad pivot; now it computes on, so the solve must not
//! divide by that pivot, nor by later pivots made from garbage:
//!
//! - `ok_k`, a new temporary where check k stood, is positive while checks
//!   1..k all hold (`ok_k = ok_{k−1} > 0 ? test_k : −1`, `test_k` the
//!   check's own test written as a value that must be positive);
//! - a division by pivot k, `a / d_k`, becomes
//!   `ok_k > 0 ? a / (ok_k > 0 ? d_k : 1) : 0`, so after the first failure
//!   every reciprocal is 0 and what follows is sums of the finite values
//!   the old code had computed before it returned (no new operation can
//!   raise a floating-point exception; tests/c_backend.rs runs with traps
//!   on);
//! - a check of a constant (a pivot that is a parameter-only `c[k]`, whose
//!   reciprocal `prepare` computed) reads nothing the function computes, so
//!   it goes first instead, where it returns before any use of it.
//!
//! The outputs of a failing call are unspecified (the headers say so), as
//! they already were for a non-finite result.

use super::{Expr, Function, PIVOT_TOLERANCE, Stmt};
use crate::expr::Func;

/// Whether the expression reads a temporary.
fn reads_vars(e: &Expr) -> bool {
    e.any(|x| matches!(x, Expr::Var(_)))
}

/// Moves the pivot checks (see the module comment).
pub(super) fn defer(f: &mut Function) {
    let old = std::mem::take(&mut f.stmts);
    let mut first = Vec::new();
    let mut body = Vec::with_capacity(old.len() + 8);
    let mut deferred = Vec::new();
    // Per pivot checked so far: its value and its `ok` temporary.
    let mut guards: Vec<(Expr, u32)> = Vec::new();
    let mut ok: Option<u32> = None;
    for mut s in old {
        match &s {
            Stmt::RequirePivot { value, scale, code } => {
                let constant = !reads_vars(value) && !scale.as_ref().is_some_and(reads_vars);
                // First only if no earlier check could have failed with
                // another code.
                if constant && deferred.iter().all(|d| code_of(d) == Some(*code)) {
                    first.push(s);
                    continue;
                }
                let test = test_value(value, scale);
                let now = match ok {
                    None => test,
                    Some(prev) => Expr::Select(
                        Box::new(Expr::Var(prev)),
                        Box::new(test),
                        Box::new(Expr::Lit(-1.0)),
                    ),
                };
                let var = f.n_vars;
                f.n_vars += 1;
                body.push(Stmt::Let { var, value: now });
                ok = Some(var);
                guards.push((value.clone(), var));
                deferred.push(s);
            }
            _ => {
                if !guards.is_empty() {
                    match &mut s {
                        Stmt::Let { value, .. } | Stmt::Store { value, .. } => {
                            guard_divisions(value, &guards)
                        }
                        Stmt::SinCos { arg, .. } => guard_divisions(arg, &guards),
                        _ => {}
                    }
                }
                body.push(s);
            }
        }
    }
    let at = body
        .iter()
        .position(|s| matches!(s, Stmt::RequireFiniteOutputs { .. }))
        .unwrap_or(body.len());
    let tail = body.split_off(at);
    first.extend(body);
    first.extend(deferred);
    first.extend(tail);
    f.stmts = first;
}

fn code_of(s: &Stmt) -> Option<i32> {
    match s {
        Stmt::RequirePivot { code, .. } => Some(*code),
        _ => None,
    }
}

/// The check as a value that must be positive: `value`, or `value −
/// tol·|scale|` for `value > tol·|scale|` (the same test: a difference of
/// finite doubles is zero only when they are equal).
fn test_value(value: &Expr, scale: &Option<Expr>) -> Expr {
    match scale {
        None => value.clone(),
        Some(sc) => Expr::Sum(vec![
            (false, value.clone()),
            (
                true,
                Expr::Mul(vec![
                    Expr::Lit(PIVOT_TOLERANCE),
                    Expr::Call(Func::Abs, Box::new(sc.clone())),
                ]),
            ),
        ]),
    }
}

/// Replaces every division by a checked pivot by its guarded form.
fn guard_divisions(e: &mut Expr, guards: &[(Expr, u32)]) {
    match e {
        Expr::Input(_) | Expr::Var(_) | Expr::Lit(_) => {}
        Expr::Sum(ts) => ts
            .iter_mut()
            .for_each(|t| guard_divisions(&mut t.1, guards)),
        Expr::Mul(fs) => fs.iter_mut().for_each(|f| guard_divisions(f, guards)),
        Expr::Neg(a) | Expr::Sqrt(a) | Expr::Call(_, a) => guard_divisions(a, guards),
        Expr::Div(a, b) => {
            guard_divisions(a, guards);
            match guards.iter().find(|(v, _)| *v == **b) {
                Some((_, ok)) => {
                    let ok = || Box::new(Expr::Var(*ok));
                    let d = Expr::Select(ok(), b.clone(), Box::new(Expr::Lit(1.0)));
                    let q = Expr::Div(a.clone(), Box::new(d));
                    *e = Expr::Select(ok(), Box::new(q), Box::new(Expr::Lit(0.0)));
                }
                None => guard_divisions(b, guards),
            }
        }
        Expr::Atan2(a, b) | Expr::Powf(a, b) => {
            guard_divisions(a, guards);
            guard_divisions(b, guards);
        }
        Expr::Select(c, a, b) => {
            guard_divisions(c, guards);
            guard_divisions(a, guards);
            guard_divisions(b, guards);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Input, Kind};
    use super::*;

    fn let_(var: u32, value: Expr) -> Stmt {
        Stmt::Let { var, value }
    }

    fn x(i: u32) -> Expr {
        Expr::Input(Input::Coord(i))
    }

    fn pivot(value: Expr, scale: Option<Expr>) -> Stmt {
        Stmt::RequirePivot {
            value,
            scale,
            code: 1,
        }
    }

    fn recip(d: Expr) -> Expr {
        Expr::Div(Box::new(Expr::Lit(1.0)), Box::new(d))
    }

    fn function(stmts: Vec<Stmt>, n_vars: u32) -> Function {
        Function {
            kind: Kind::Rhs,
            stmts,
            n_out: 1,
            n_vars,
            pattern: None,
        }
    }

    fn sel(c: Expr, a: Expr, b: f64) -> Expr {
        Expr::Select(Box::new(c), Box::new(a), Box::new(Expr::Lit(b)))
    }

    #[test]
    fn checks_move_after_the_last_store_and_divisions_take_their_guards() {
        let store = |slot, v| Stmt::Store {
            slot,
            value: Expr::Var(v),
        };
        let mut f = function(
            vec![
                let_(0, x(0)),
                pivot(Expr::Var(0), None),
                let_(1, recip(Expr::Var(0))),
                pivot(Expr::Var(1), Some(x(1))),
                let_(2, recip(Expr::Var(1))),
                store(0, 2),
                Stmt::RequireFiniteOutputs { code: 2 },
            ],
            3,
        );
        defer(&mut f);
        let guarded = |d: u32, ok: u32| {
            let q = Expr::Div(
                Box::new(Expr::Lit(1.0)),
                Box::new(sel(Expr::Var(ok), Expr::Var(d), 1.0)),
            );
            sel(Expr::Var(ok), q, 0.0)
        };
        let test1 = Expr::Sum(vec![
            (false, Expr::Var(1)),
            (
                true,
                Expr::Mul(vec![
                    Expr::Lit(PIVOT_TOLERANCE),
                    Expr::Call(Func::Abs, Box::new(x(1))),
                ]),
            ),
        ]);
        assert_eq!(
            f.stmts,
            vec![
                let_(0, x(0)),
                let_(3, Expr::Var(0)),
                let_(1, guarded(0, 3)),
                let_(4, sel(Expr::Var(3), test1, -1.0)),
                let_(2, guarded(1, 4)),
                store(0, 2),
                pivot(Expr::Var(0), None),
                pivot(Expr::Var(1), Some(x(1))),
                Stmt::RequireFiniteOutputs { code: 2 },
            ]
        );
        assert_eq!(f.n_vars, 5);
    }

    #[test]
    fn a_check_of_a_constant_goes_first() {
        let c = Expr::Input(Input::Const(4));
        let mut f = function(
            vec![
                let_(0, x(0)),
                pivot(c.clone(), None),
                let_(
                    1,
                    Expr::Mul(vec![Expr::Var(0), Expr::Input(Input::Const(5))]),
                ),
            ],
            2,
        );
        defer(&mut f);
        assert_eq!(
            f.stmts,
            vec![
                pivot(c, None),
                let_(0, x(0)),
                let_(
                    1,
                    Expr::Mul(vec![Expr::Var(0), Expr::Input(Input::Const(5))])
                ),
            ]
        );
    }
}
