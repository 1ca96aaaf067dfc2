//! Substitution of symbols by expressions.

use std::collections::HashMap;

use super::{Arena, ExprId, Node, Symbol};

impl Arena {
    /// `e` with symbols replaced by expressions, rebuilt through the
    /// canonical constructors.
    pub fn substitute(&mut self, e: ExprId, map: &HashMap<Symbol, ExprId>) -> ExprId {
        self.rewrite(&[e], |a, n, _| match a.node(n) {
            Node::Sym(s) => Some(map.get(s).copied().unwrap_or(n)),
            _ => None,
        })[0]
    }

    /// The DAG under `roots` rebuilt bottom up (iteratively, in id order,
    /// each node once, from its operands' new ids), and the new roots.
    /// `hook(arena, node, done)` rebuilds the nodes a rewrite changes (their
    /// operands' new ids are in `done`); for the others it answers `None`
    /// and the node is rebuilt through the canonical constructors.
    pub fn rewrite(
        &mut self,
        roots: &[ExprId],
        mut hook: impl FnMut(&mut Arena, ExprId, &HashMap<ExprId, ExprId>) -> Option<ExprId>,
    ) -> Vec<ExprId> {
        let mut done: HashMap<ExprId, ExprId> = HashMap::new();
        for n in self.reachable(roots) {
            let new = match hook(self, n, &done) {
                Some(x) => x,
                None => self.rebuild(n, &done),
            };
            done.insert(n, new);
        }
        roots.iter().map(|r| done[r]).collect()
    }

    /// Node `n` with its operands replaced by their new ids.
    fn rebuild(&mut self, n: ExprId, done: &HashMap<ExprId, ExprId>) -> ExprId {
        let get = |x: &ExprId| done[x];
        match self.node(n).clone() {
            Node::Sym(_) | Node::Rat(_) | Node::Float(_) | Node::Undefined => n,
            Node::Add(xs) => {
                let v: Vec<ExprId> = xs.iter().map(get).collect();
                self.add(&v)
            }
            Node::Mul(xs) => {
                let v: Vec<ExprId> = xs.iter().map(get).collect();
                self.mul(&v)
            }
            Node::Pow(b, x) => self.pow(get(&b), get(&x)),
            Node::Func(f, a) => self.func(f, get(&a)),
            Node::Atan2(y, x) => self.atan2(get(&y), get(&x)),
            Node::Select(c, a, b) => self.select(get(&c), get(&a), get(&b)),
            Node::Group(x) => self.group(get(&x)),
        }
    }
}

impl Arena {
    /// `e` as the branch of `piecewise(cond, …)` taken when `cond > 0`
    /// (`when_positive`) or otherwise, with every partial function's
    /// state-dependent argument guarded: replaced by a harmless value where
    /// the branch is not taken (1 for ln, powers and quotients, 0 for exp,
    /// sinh, cosh, tan, asin and acos). Where the branch is taken it is the
    /// same value; where it is not, straight-line code that computes it
    /// anyway raises no FP exception (no log(0), sqrt(−1), 1/0 or overflow).
    /// Parameter-only arguments are guarded too (a parameter set may make
    /// the untaken branch undefined, and prepare would then trap): under a
    /// state-dependent condition that moves them from prepare to the step
    /// functions; under a condition on parameters alone the guarded select
    /// is parameter-only and stays in prepare. Only plain numbers are left
    /// as they are.
    pub fn guard_branch(&mut self, cond: ExprId, e: ExprId, when_positive: bool) -> ExprId {
        let one = self.one();
        let zero = self.zero();
        let guard = |a: &mut Arena, x: ExprId, safe: ExprId| -> ExprId {
            if a.as_num(x).is_some() {
                x
            } else if when_positive {
                a.select(cond, x, safe)
            } else {
                a.select(cond, safe, x)
            }
        };
        self.rewrite(&[e], |a, n, done| {
            let get = |x: &ExprId| done[x];
            match a.node(n).clone() {
                Node::Pow(b, x) => {
                    let (b2, x2) = (get(&b), get(&x));
                    Some(match a.as_num(x2) {
                        // Positive integer powers are total.
                        Some(k) if !k.is_negative() && k.to_f64().fract() == 0.0 => a.pow(b2, x2),
                        Some(_) => {
                            let g = guard(a, b2, one);
                            a.pow(g, x2)
                        }
                        None => {
                            let gb = guard(a, b2, one);
                            let gx = guard(a, x2, zero);
                            a.pow(gb, gx)
                        }
                    })
                }
                Node::Func(f, x) => {
                    let x2 = get(&x);
                    let safe = match f {
                        super::Func::Ln => Some(one),
                        super::Func::Exp
                        | super::Func::Sinh
                        | super::Func::Cosh
                        | super::Func::Tan
                        | super::Func::Asin
                        | super::Func::Acos => Some(zero),
                        _ => None,
                    };
                    Some(match safe {
                        Some(s) => {
                            let g = guard(a, x2, s);
                            a.func(f, g)
                        }
                        None => a.func(f, x2),
                    })
                }
                _ => None,
            }
        })[0]
    }
}
