//! Checks moved to where they cost nothing: after the last output.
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
//! The return code does not change: statements are pure, so each check
//! sees the same value, and the checks keep their order, so the first that
//! fails still decides it. What a failing call leaves in its outputs is
//! unspecified (the headers say so), as it already was for a non-finite
//! result. A pivot used to return before its reciprocal was taken; now
//! every division by a checked pivot divides by the guarded pivot
//! (`pivot` where the check holds, else 1, tested exactly as the check
//! tests it), so a failing input computes finite garbage and raises no
//! floating-point exception (tests/c_backend.rs runs with traps on), and
//! a passing one gets the bits it got before.

use super::{Expr, PIVOT_TOLERANCE, Stmt};
use crate::expr::Func;

fn is_check(s: &Stmt) -> bool {
    matches!(s, Stmt::RequirePivot { .. } | Stmt::RequireCondition { .. })
}

/// Moves every check to just after the last store (before the finite
/// check of the outputs, which stays last), in their order, and guards the
/// divisions by the pivots checked.
pub(super) fn defer(stmts: &mut Vec<Stmt>) {
    let (checks, mut rest): (Vec<Stmt>, Vec<Stmt>) =
        std::mem::take(stmts).into_iter().partition(is_check);
    let guards: Vec<(Expr, Expr)> = checks
        .iter()
        .filter_map(|c| match c {
            Stmt::RequirePivot { value, scale, .. } => Some((value.clone(), guarded(value, scale))),
            _ => None,
        })
        .collect();
    if !guards.is_empty() {
        for s in &mut rest {
            match s {
                Stmt::Let { value, .. } | Stmt::Store { value, .. } => {
                    guard_divisions(value, &guards)
                }
                Stmt::SinCos { arg, .. } => guard_divisions(arg, &guards),
                _ => {}
            }
        }
    }
    let at = rest
        .iter()
        .position(|s| matches!(s, Stmt::RequireFiniteOutputs { .. }))
        .unwrap_or(rest.len());
    let tail = rest.split_off(at);
    rest.extend(checks);
    rest.extend(tail);
    *stmts = rest;
}

/// The pivot where its check holds, else 1: `value > 0`, or
/// `value > tol·|scale|` as `value − tol·|scale| > 0` (the same test: a
/// difference of finite doubles is zero only when they are equal).
fn guarded(value: &Expr, scale: &Option<Expr>) -> Expr {
    let cond = match scale {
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
    };
    Expr::Select(
        Box::new(cond),
        Box::new(value.clone()),
        Box::new(Expr::Lit(1.0)),
    )
}

/// Replaces every divisor that is a checked pivot by its guard.
fn guard_divisions(e: &mut Expr, guards: &[(Expr, Expr)]) {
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
                Some((_, g)) => **b = g.clone(),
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
    use super::super::{Expr, Input, Test};
    use super::*;

    fn let_(var: u32) -> Stmt {
        Stmt::Let {
            var,
            value: Expr::Input(Input::Coord(var)),
        }
    }

    fn pivot(var: u32, code: i32) -> Stmt {
        Stmt::RequirePivot {
            value: Expr::Var(var),
            scale: None,
            code,
        }
    }

    #[test]
    fn checks_move_after_the_last_store_in_their_order() {
        let store = |slot| Stmt::Store {
            slot,
            value: Expr::Var(0),
        };
        let cond = Stmt::RequireCondition {
            value: Expr::Var(3),
            test: Test::Positive,
            scale: None,
            index: 0,
        };
        let mut s = vec![
            let_(0),
            pivot(0, 1),
            let_(1),
            cond.clone(),
            let_(2),
            store(0),
            pivot(2, 2),
            store(1),
            Stmt::RequireFiniteOutputs { code: 2 },
        ];
        defer(&mut s);
        assert_eq!(
            s,
            vec![
                let_(0),
                let_(1),
                let_(2),
                store(0),
                store(1),
                pivot(0, 1),
                cond,
                pivot(2, 2),
                Stmt::RequireFiniteOutputs { code: 2 },
            ]
        );
    }

    #[test]
    fn a_division_by_a_deferred_pivot_divides_by_its_guard() {
        let recip = |d: Expr| Expr::Div(Box::new(Expr::Lit(1.0)), Box::new(d));
        let scaled = Stmt::RequirePivot {
            value: Expr::Var(1),
            scale: Some(Expr::Input(Input::Coord(0))),
            code: 1,
        };
        let mut s = vec![
            let_(0),
            pivot(0, 1),
            Stmt::Let {
                var: 2,
                value: recip(Expr::Var(0)),
            },
            let_(1),
            scaled.clone(),
            Stmt::Let {
                var: 3,
                value: recip(Expr::Var(1)),
            },
        ];
        defer(&mut s);
        let one = Box::new(Expr::Lit(1.0));
        let g0 = Expr::Select(Box::new(Expr::Var(0)), Box::new(Expr::Var(0)), one.clone());
        let tol = Expr::Mul(vec![
            Expr::Lit(PIVOT_TOLERANCE),
            Expr::Call(Func::Abs, Box::new(Expr::Input(Input::Coord(0)))),
        ]);
        let g1 = Expr::Select(
            Box::new(Expr::Sum(vec![(false, Expr::Var(1)), (true, tol)])),
            Box::new(Expr::Var(1)),
            one,
        );
        assert_eq!(
            s,
            vec![
                let_(0),
                Stmt::Let {
                    var: 2,
                    value: recip(g0),
                },
                let_(1),
                Stmt::Let {
                    var: 3,
                    value: recip(g1),
                },
                pivot(0, 1),
                scaled,
            ]
        );
    }

    #[test]
    fn without_stores_the_checks_go_last() {
        let mut s = vec![pivot(0, 1), let_(0), pivot(0, 2), let_(1)];
        defer(&mut s);
        assert_eq!(s, vec![let_(0), let_(1), pivot(0, 1), pivot(0, 2)]);
    }
}
