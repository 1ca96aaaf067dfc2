//! Substitution of symbols by expressions.

use std::collections::HashMap;

use super::{Arena, ExprId, Node, Symbol};

impl Arena {
    /// `e` with symbols replaced by expressions, rebuilt through the
    /// canonical constructors (iteratively, in id order).
    pub fn substitute(&mut self, e: ExprId, map: &HashMap<Symbol, ExprId>) -> ExprId {
        let mut done: HashMap<ExprId, ExprId> = HashMap::new();
        for n in self.reachable(&[e]) {
            let get = |x: &ExprId| done[x];
            let new = match self.node(n).clone() {
                Node::Sym(s) => map.get(&s).copied().unwrap_or(n),
                Node::Rat(_) | Node::Float(_) | Node::Undefined => n,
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
            };
            done.insert(n, new);
        }
        done[&e]
    }
}
