//! Differentiation, memoized per (node, symbol), and the total time derivative.

use super::{Arena, ExprId, Func, Node, Rational, Symbol};

impl Arena {
    /// ∂e/∂s. Memoized, and iterative over the DAG: each node is
    /// differentiated once per symbol, however often it is shared.
    pub fn diff(&mut self, e: ExprId, s: Symbol) -> ExprId {
        if !self.may_contain(e, s) {
            return self.zero();
        }
        if let Some(&d) = self.diff_memo.get(&(e, s)) {
            return d;
        }
        let mut stack: Vec<(ExprId, bool)> = vec![(e, false)];
        while let Some((n, ready)) = stack.pop() {
            if self.diff_memo.contains_key(&(n, s)) {
                continue;
            }
            if !self.may_contain(n, s) {
                let z = self.zero();
                self.diff_memo.insert((n, s), z);
                continue;
            }
            if !ready {
                stack.push((n, true));
                for c in self.operands(n) {
                    if !self.diff_memo.contains_key(&(c, s)) {
                        stack.push((c, false));
                    }
                }
                continue;
            }
            let d = self.diff_node(n, s);
            self.diff_memo.insert((n, s), d);
        }
        self.diff_memo[&(e, s)]
    }

    /// The derivative of one node, its operands' derivatives being memoized.
    fn diff_node(&mut self, n: ExprId, s: Symbol) -> ExprId {
        let d = |a: &Arena, x: ExprId| a.diff_memo[&(x, s)];
        match self.node(n).clone() {
            Node::Sym(t) => {
                if t == s {
                    self.one()
                } else {
                    self.zero()
                }
            }
            Node::Rat(_) | Node::Float(_) | Node::Undefined => self.zero(),
            Node::Add(xs) => {
                let ds: Vec<ExprId> = xs.iter().map(|&x| d(self, x)).collect();
                self.add(&ds)
            }
            Node::Mul(xs) => {
                let mut terms = Vec::new();
                for i in 0..xs.len() {
                    let di = d(self, xs[i]);
                    if self.is_zero(di) {
                        continue;
                    }
                    let mut fs: Vec<ExprId> = Vec::with_capacity(xs.len());
                    fs.extend(xs[..i].iter().copied());
                    fs.push(di);
                    fs.extend(xs[i + 1..].iter().copied());
                    terms.push(self.mul(&fs));
                }
                self.add(&terms)
            }
            Node::Pow(b, e) => {
                let db = d(self, b);
                let de = d(self, e);
                if self.is_zero(de) {
                    // e · b^(e-1) · b'
                    let m1 = self.int(-1);
                    let em1 = self.add2(e, m1);
                    let p = self.pow(b, em1);
                    self.mul(&[e, p, db])
                } else {
                    // b^e · (e' ln b + e b'/b)
                    let lnb = self.func(Func::Ln, b);
                    let t1 = self.mul2(de, lnb);
                    let rb = self.recip(b);
                    let t2 = self.mul(&[e, db, rb]);
                    let sum = self.add2(t1, t2);
                    self.mul2(n, sum)
                }
            }
            Node::Func(f, u) => {
                let du = d(self, u);
                let outer = match f {
                    Func::Sin => self.func(Func::Cos, u),
                    Func::Cos => {
                        let s = self.func(Func::Sin, u);
                        self.neg(s)
                    }
                    Func::Tan => {
                        let t2 = self.powi(n, 2);
                        let one = self.one();
                        self.add2(one, t2)
                    }
                    Func::Asin | Func::Acos => {
                        let u2 = self.powi(u, 2);
                        let one = self.one();
                        let r = self.sub(one, u2);
                        let mh = self.rational(Rational::HALF.negated());
                        let p = self.pow(r, mh);
                        if f == Func::Acos { self.neg(p) } else { p }
                    }
                    Func::Atan => {
                        let u2 = self.powi(u, 2);
                        let one = self.one();
                        let r = self.add2(one, u2);
                        self.recip(r)
                    }
                    Func::Exp => n,
                    Func::Sinh => self.func(Func::Cosh, u),
                    Func::Cosh => self.func(Func::Sinh, u),
                    Func::Tanh => {
                        let t2 = self.powi(n, 2);
                        let one = self.one();
                        self.sub(one, t2)
                    }
                    Func::Ln => self.recip(u),
                    Func::Abs => {
                        let one = self.one();
                        let m1 = self.int(-1);
                        self.select(u, one, m1)
                    }
                    // Zero wherever it is differentiable.
                    Func::Floor => self.zero(),
                };
                self.mul2(outer, du)
            }
            Node::Atan2(y, x) => {
                // (x y' - y x') / (x² + y²)
                let dy = d(self, y);
                let dx = d(self, x);
                let a = self.mul2(x, dy);
                let b = self.mul2(y, dx);
                let num = self.sub(a, b);
                let x2 = self.powi(x, 2);
                let y2 = self.powi(y, 2);
                let den = self.add2(x2, y2);
                self.div(num, den)
            }
            Node::Select(c, a, b) => {
                let da = d(self, a);
                let db = d(self, b);
                self.select(c, da, db)
            }
            Node::Group(x) => {
                let dx = d(self, x);
                self.group(dx)
            }
        }
    }

    /// d/dt by the chain rule over every coordinate and speed:
    /// Σ ∂e/∂q_i · q̇_i + ∂e/∂q̇_i · q̈_i. Models have no explicit time.
    pub fn time_derivative(&mut self, e: ExprId) -> ExprId {
        let n = self.coord_names().len() as u32;
        let mut terms = Vec::new();
        for i in 0..n {
            let dq = self.diff(e, Symbol::Coord(i));
            if !self.is_zero(dq) {
                let qd = self.sym(Symbol::Speed(i));
                terms.push(self.mul2(dq, qd));
            }
            let dqd = self.diff(e, Symbol::Speed(i));
            if !self.is_zero(dqd) {
                let qdd = self.sym(Symbol::Accel(i));
                terms.push(self.mul2(dqd, qdd));
            }
        }
        self.add(&terms)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivative_of_sin_squared() {
        let mut a = Arena::new();
        let q = a.new_coord("q");
        let s = a.func(Func::Sin, q);
        let s2 = a.powi(s, 2);
        let d = a.diff(s2, Symbol::Coord(0));
        let c = a.func(Func::Cos, q);
        let two = a.int(2);
        assert_eq!(d, a.mul(&[two, s, c]));
    }

    #[test]
    fn time_derivative_uses_speeds() {
        let mut a = Arena::new();
        let q = a.new_coord("q");
        let d = a.time_derivative(q);
        assert_eq!(d, a.sym(Symbol::Speed(0)));
        let dd = a.time_derivative(d);
        assert_eq!(dd, a.sym(Symbol::Accel(0)));
    }

    #[test]
    fn deep_chains_do_not_overflow_the_stack() {
        let mut a = Arena::new();
        let q = a.new_coord("q");
        let mut e = q;
        for _ in 0..100_000 {
            e = a.func(Func::Sin, e);
        }
        let v = crate::expr::Evaluator::new(&a, &[e]).eval(&crate::expr::Inputs {
            q: &[0.5],
            ..Default::default()
        });
        assert!(v[0].is_finite());
        // Printing and differentiation build text or a product per level
        // (quadratic in depth), so keep this depth modest.
        let mut e = q;
        for _ in 0..3_000 {
            e = a.func(Func::Sin, e);
        }
        assert!(a.to_sympy(e).starts_with("sin(sin("));
        let d = a.diff(e, Symbol::Coord(0));
        assert!(!a.is_zero(d));
    }
}
