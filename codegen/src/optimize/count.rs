//! Operation counts of a straight-line program, by kind.

use super::{Expr, Stmt};
use crate::expr::Func;

/// How many operations of each kind a function performs (the pivot and
/// finiteness checks aside).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OpCounts {
    /// Additions, subtractions and negations.
    pub add: usize,
    pub mul: usize,
    pub div: usize,
    pub sqrt: usize,
    /// Calls of sin, cos, tan, asin, acos, atan, atan2, exp, ln and pow.
    pub transcendental: usize,
    /// abs and piecewise selects.
    pub other: usize,
}

impl OpCounts {
    pub fn total(&self) -> usize {
        self.add + self.mul + self.div + self.sqrt + self.transcendental + self.other
    }
}

pub(super) fn count(stmts: &[Stmt]) -> OpCounts {
    let mut c = OpCounts::default();
    let mut stack: Vec<&Expr> = Vec::new();
    for s in stmts {
        match s {
            Stmt::Let { value, .. } | Stmt::Store { value, .. } => stack.push(value),
            Stmt::SinCos { arg, .. } => {
                c.transcendental += 2;
                stack.push(arg);
            }
            Stmt::RequirePivot { value, .. } | Stmt::RequireCondition { value, .. } => {
                stack.push(value)
            }
            Stmt::RequireFiniteOutputs { .. } => {}
        }
        while let Some(e) = stack.pop() {
            match e {
                Expr::Input(_) | Expr::Var(_) | Expr::Lit(_) => {}
                Expr::Sum(ts) => {
                    c.add += ts.len() - 1 + usize::from(ts.first().is_some_and(|t| t.0));
                    stack.extend(ts.iter().map(|t| &t.1));
                }
                Expr::Neg(a) => {
                    c.add += 1;
                    stack.push(a);
                }
                Expr::Mul(fs) => {
                    c.mul += fs.len() - 1;
                    stack.extend(fs);
                }
                Expr::Div(a, b) => {
                    c.div += 1;
                    stack.push(a);
                    stack.push(b);
                }
                Expr::Sqrt(a) => {
                    c.sqrt += 1;
                    stack.push(a);
                }
                Expr::Call(f, a) => {
                    if matches!(f, Func::Abs | Func::Floor) {
                        c.other += 1;
                    } else {
                        c.transcendental += 1;
                    }
                    stack.push(a);
                }
                Expr::Atan2(a, b) | Expr::Powf(a, b) => {
                    c.transcendental += 1;
                    stack.push(a);
                    stack.push(b);
                }
                Expr::Select(x, a, b) => {
                    c.other += 1;
                    stack.push(x);
                    stack.push(a);
                    stack.push(b);
                }
            }
        }
    }
    c
}
