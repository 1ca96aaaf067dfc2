//! Canonicalizing constructors.
//!
//! The rules are SymPy's automatic ones, no more: flatten nested sums and
//! products, fold numbers, collect `c1·x + c2·x → (c1+c2)·x` and
//! `x^a · x^b → x^(a+b)`, drop identities (`x+0`, `x·1`, `x^1`), distribute
//! integer powers over products, and order operands by id. Anything that
//! would need a choice (expanding, factoring, trigonometric identities) is
//! left alone, so construction stays linear in the operand count.

use std::collections::HashMap;

use super::{Arena, ExprId, Func, Node, Num, Rational, Symbol};

/// Turns an f64 into an exact rational when it is one with a small
/// power-of-two denominator (`0.5`, `1.25`, `3.0`): exact, and it lets
/// `0.5*x + 0.5*x` collect to `x`.
fn dyadic(x: f64) -> Option<Rational> {
    if !x.is_finite() {
        return None;
    }
    let mut scaled = x;
    let mut den: i64 = 1;
    for _ in 0..=20 {
        if scaled.fract() == 0.0 && scaled.abs() < 9.0e15 {
            return Rational::new(scaled as i128, den as i128);
        }
        scaled *= 2.0;
        den *= 2;
    }
    None
}

impl Arena {
    pub fn num(&mut self, n: Num) -> ExprId {
        match n {
            Num::Rat(r) => self.intern(Node::Rat(r)),
            Num::Float(x) => self.float(x),
        }
    }

    pub fn int(&mut self, n: i64) -> ExprId {
        self.intern(Node::Rat(Rational::integer(n)))
    }

    pub fn rational(&mut self, r: Rational) -> ExprId {
        self.intern(Node::Rat(r))
    }

    pub fn zero(&mut self) -> ExprId {
        self.int(0)
    }

    pub fn one(&mut self) -> ExprId {
        self.int(1)
    }

    pub fn undefined(&mut self) -> ExprId {
        self.intern(Node::Undefined)
    }

    /// A float constant; NaN and infinities are undefined.
    pub fn float(&mut self, x: f64) -> ExprId {
        if !x.is_finite() {
            return self.undefined();
        }
        match dyadic(x) {
            Some(r) => self.rational(r),
            None => self.intern(Node::Float(x.to_bits())),
        }
    }

    pub fn sym(&mut self, s: Symbol) -> ExprId {
        self.intern(Node::Sym(s))
    }

    pub fn add2(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.add(&[a, b])
    }

    pub fn sub(&mut self, a: ExprId, b: ExprId) -> ExprId {
        let nb = self.neg(b);
        self.add(&[a, nb])
    }

    pub fn neg(&mut self, a: ExprId) -> ExprId {
        let m1 = self.int(-1);
        self.mul(&[m1, a])
    }

    pub fn mul2(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.mul(&[a, b])
    }

    pub fn div(&mut self, a: ExprId, b: ExprId) -> ExprId {
        let m1 = self.int(-1);
        let rb = self.pow(b, m1);
        self.mul(&[a, rb])
    }

    pub fn recip(&mut self, a: ExprId) -> ExprId {
        let m1 = self.int(-1);
        self.pow(a, m1)
    }

    pub fn powi(&mut self, a: ExprId, n: i64) -> ExprId {
        let e = self.int(n);
        self.pow(a, e)
    }

    pub fn sqrt(&mut self, a: ExprId) -> ExprId {
        let h = self.rational(Rational::HALF);
        self.pow(a, h)
    }

    /// Splits a term into its numeric coefficient and the rest.
    fn split_coeff(&mut self, t: ExprId) -> (Num, ExprId) {
        if let Node::Mul(fs) = self.node(t)
            && let Some(c) = self.as_num(fs[0])
        {
            let rest: Vec<ExprId> = fs[1..].to_vec();
            let rest = if rest.len() == 1 {
                rest[0]
            } else {
                self.intern(Node::Mul(rest.into_boxed_slice()))
            };
            return (c, rest);
        }
        (Num::Rat(Rational::ONE), t)
    }

    /// `c · rest` for a canonical `rest` without a coefficient.
    fn with_coeff(&mut self, c: Num, rest: ExprId) -> ExprId {
        if c.is_one() {
            return rest;
        }
        if c.is_zero() {
            return self.zero();
        }
        let cid = self.num(c);
        if self.is_undefined(cid) {
            return cid;
        }
        let mut fs = vec![cid];
        match self.node(rest) {
            Node::Mul(xs) => fs.extend_from_slice(xs),
            _ => fs.push(rest),
        }
        self.intern(Node::Mul(fs.into_boxed_slice()))
    }

    /// An n-ary sum in canonical form.
    pub fn add(&mut self, terms: &[ExprId]) -> ExprId {
        let mut constant = Num::Rat(Rational::ZERO);
        let mut order: Vec<ExprId> = Vec::new();
        let mut coeffs: HashMap<ExprId, Num> = HashMap::new();
        let mut stack: Vec<ExprId> = terms.iter().rev().copied().collect();
        while let Some(t) = stack.pop() {
            match self.node(t) {
                Node::Undefined => return t,
                Node::Rat(_) | Node::Float(_) => {
                    constant = constant.plus(self.as_num(t).unwrap_or(Num::Rat(Rational::ZERO)))
                }
                Node::Add(xs) => stack.extend(xs.iter().rev().copied()),
                _ => {
                    let (c, rest) = self.split_coeff(t);
                    match coeffs.get_mut(&rest) {
                        Some(acc) => *acc = acc.plus(c),
                        None => {
                            coeffs.insert(rest, c);
                            order.push(rest);
                        }
                    }
                }
            }
        }
        self.collect_pythagorean(&mut order, &mut coeffs, &mut constant);
        self.merge_fixed_angles(&mut order, &mut coeffs);
        order.sort_unstable();
        let mut out = Vec::with_capacity(order.len() + 1);
        for rest in order {
            let c = coeffs[&rest];
            if !c.is_zero() {
                let t = self.with_coeff(c, rest);
                // Coefficients that overflowed when collected (2e308·q).
                if self.is_undefined(t) {
                    return t;
                }
                out.push(t);
            }
        }
        if !constant.is_zero() {
            let c = self.num(constant);
            if self.is_undefined(c) {
                return c;
            }
            out.insert(0, c);
        }
        match out.len() {
            0 => self.zero(),
            1 => out[0],
            _ => self.intern(Node::Add(out.into_boxed_slice())),
        }
    }

    /// `c·atan2(y₁, x₁) + c·atan2(y₂, x₂) → c·atan2(y₁x₂ + x₁y₂, x₁x₂ − y₁y₂)`
    /// for parameter-only angles, behind the choice x₁ > 0 and x₂ > 0 (each
    /// angle then lies in (−π/2, π/2), so their sum is the combined angle,
    /// with no whole turn lost); the two calls otherwise. Why: a pathway's
    /// wrap angle is such a sum (acos of each tangent point's distance), and
    /// atan2 is the dearest call in `prepare`: one fewer per pair.
    fn merge_fixed_angles(&mut self, order: &mut Vec<ExprId>, coeffs: &mut HashMap<ExprId, Num>) {
        let angle = |a: &Arena, r: ExprId| -> Option<(ExprId, ExprId)> {
            match a.node(r) {
                Node::Atan2(y, x) if a.is_parameter_only(r) && !a.is_constant(r) => Some((*y, *x)),
                _ => None,
            }
        };
        if order.iter().filter(|&&r| angle(self, r).is_some()).count() < 2 {
            return;
        }
        let mut k = 0;
        while k < order.len() {
            let (r1, c1) = (order[k], coeffs[&order[k]]);
            let Some((y1, x1)) = angle(self, r1).filter(|_| !c1.is_zero()) else {
                k += 1;
                continue;
            };
            let partner = (k + 1..order.len()).find(|&j| {
                let r2 = order[j];
                angle(self, r2).is_some() && coeffs[&r2] == c1
            });
            let Some(j) = partner else {
                k += 1;
                continue;
            };
            let r2 = order[j];
            let (y2, x2) = angle(self, r2).expect("an angle");
            let (y1x2, x1y2, x1x2, y1y2) = (
                self.mul2(y1, x2),
                self.mul2(x1, y2),
                self.mul2(x1, x2),
                self.mul2(y1, y2),
            );
            let y = self.add2(y1x2, x1y2);
            let x = self.sub(x1x2, y1y2);
            let merged = self.atan2(y, x);
            let cond = if x1 == x2 {
                x1
            } else {
                let m1 = self.int(-1);
                self.select(x1, x2, m1)
            };
            // The two calls as one sum, interned as `add` would build it
            // (two terms without coefficients, in id order), not through
            // `add`, which would merge them again.
            let pair: Box<[ExprId]> = if r1 < r2 {
                [r1, r2].into()
            } else {
                [r2, r1].into()
            };
            let both = self.intern(Node::Add(pair));
            let term = self.select(cond, merged, both);
            if term == both {
                // x₁ or x₂ is a number ≤ 0: the pair stays as it is.
                k += 1;
                continue;
            }
            coeffs.insert(r1, Num::Rat(Rational::ZERO));
            coeffs.insert(r2, Num::Rat(Rational::ZERO));
            match coeffs.get_mut(&term) {
                Some(acc) => *acc = acc.plus(c1),
                None => {
                    coeffs.insert(term, c1);
                    order.push(term);
                }
            }
            k += 1;
        }
    }

    /// `c·X·sin²u + c·X·cos²u → c·X`, repeated while it applies. This is the
    /// one trigonometric identity applied on construction: it is exact, never
    /// grows an expression, and it is what makes a particle on a sphere have
    /// M = diag(mR², mR² sin²θ) without a simplify pass.
    fn collect_pythagorean(
        &mut self,
        order: &mut Vec<ExprId>,
        coeffs: &mut HashMap<ExprId, Num>,
        constant: &mut Num,
    ) {
        let square_of = |a: &Arena, f: ExprId| -> Option<(Func, ExprId)> {
            if let Node::Pow(b, e) = a.node(f)
                && a.as_num(*e) == Some(Num::Rat(Rational::integer(2)))
                && let Node::Func(func @ (Func::Sin | Func::Cos), u) = a.node(*b)
            {
                return Some((*func, *u));
            }
            None
        };
        if !order.iter().any(|&r| {
            self.factors(r)
                .iter()
                .any(|&f| square_of(self, f).is_some())
        }) {
            return;
        }
        loop {
            let mut sines: HashMap<(ExprId, ExprId), ExprId> = HashMap::new();
            let mut found = None;
            'scan: for pass in [Func::Sin, Func::Cos] {
                for &r in order.iter() {
                    let c = coeffs[&r];
                    if c.is_zero() {
                        continue;
                    }
                    let fs = self.factors(r);
                    for (k, &f) in fs.iter().enumerate() {
                        let Some((func, u)) = square_of(self, f) else {
                            continue;
                        };
                        if func != pass {
                            continue;
                        }
                        let rest: Vec<ExprId> = fs
                            .iter()
                            .enumerate()
                            .filter(|(j, _)| *j != k)
                            .map(|(_, x)| *x)
                            .collect();
                        let cof = match rest.len() {
                            0 => self.one(),
                            1 => rest[0],
                            _ => self.intern(Node::Mul(rest.into_boxed_slice())),
                        };
                        if pass == Func::Sin {
                            sines.insert((u, cof), r);
                        } else if let Some(&rs) = sines.get(&(u, cof))
                            && coeffs[&rs] == c
                        {
                            found = Some((rs, r, cof, c));
                            break 'scan;
                        }
                    }
                }
            }
            let Some((rs, rc, cof, c)) = found else {
                return;
            };
            coeffs.insert(rs, Num::Rat(Rational::ZERO));
            coeffs.insert(rc, Num::Rat(Rational::ZERO));
            if let Some(n) = self.as_num(cof) {
                *constant = constant.plus(c.times(n));
                continue;
            }
            let (c2, rest) = self.split_coeff(cof);
            let add = c.times(c2);
            match coeffs.get_mut(&rest) {
                Some(acc) => *acc = acc.plus(add),
                None => {
                    coeffs.insert(rest, add);
                    order.push(rest);
                }
            }
        }
    }

    /// The factors of a product without coefficient (a lone term is its own factor).
    fn factors(&self, r: ExprId) -> Vec<ExprId> {
        match self.node(r) {
            Node::Mul(xs) => xs.to_vec(),
            _ => vec![r],
        }
    }

    /// An n-ary product in canonical form.
    pub fn mul(&mut self, factors: &[ExprId]) -> ExprId {
        let mut coeff = Num::Rat(Rational::ONE);
        let mut order: Vec<ExprId> = Vec::new();
        let mut exps: HashMap<ExprId, Vec<ExprId>> = HashMap::new();
        let one = self.one();
        let mut stack: Vec<ExprId> = factors.iter().rev().copied().collect();
        let mut has_zero = false;
        while let Some(f) = stack.pop() {
            match self.node(f).clone() {
                Node::Undefined => return f,
                Node::Rat(_) | Node::Float(_) => {
                    let n = self.as_num(f).unwrap_or(Num::Rat(Rational::ONE));
                    has_zero |= n.is_zero();
                    coeff = coeff.times(n);
                }
                Node::Mul(xs) => stack.extend(xs.iter().rev().copied()),
                node => {
                    let (b, e) = match node {
                        Node::Pow(b, e) => (b, e),
                        _ => (f, one),
                    };
                    match exps.get_mut(&b) {
                        Some(v) => v.push(e),
                        None => {
                            exps.insert(b, vec![e]);
                            order.push(b);
                        }
                    }
                }
            }
        }
        if has_zero {
            return self.zero();
        }
        let mut out: Vec<ExprId> = Vec::with_capacity(order.len());
        // Whether a power came out over another base (|x|^2k = x^2k).
        let mut rebased = false;
        for b in order {
            let es = exps.remove(&b).unwrap_or_default();
            let e = if es.len() == 1 { es[0] } else { self.add(&es) };
            let p = self.pow(b, e);
            match self.node(p).clone() {
                Node::Undefined => return p,
                Node::Rat(_) | Node::Float(_) => {
                    coeff = coeff.times(self.as_num(p).unwrap_or(Num::Rat(Rational::ONE)))
                }
                Node::Pow(nb, _) if nb != b => {
                    rebased = true;
                    out.push(p);
                }
                Node::Mul(xs) => {
                    rebased = true;
                    for x in xs.iter() {
                        match self.as_num(*x) {
                            Some(n) => coeff = coeff.times(n),
                            None => out.push(*x),
                        }
                    }
                }
                _ => {
                    rebased |= p != b;
                    out.push(p);
                }
            }
        }
        if coeff.is_zero() {
            return self.zero();
        }
        // |x|^2k came out as x^2k: merged with the other powers of x
        // (R²·|R|⁻² is 1). Each round merges two factors, so this ends.
        let base = |a: &Self, x: ExprId| match a.node(x) {
            Node::Pow(b, _) => *b,
            _ => x,
        };
        let mut bases = std::collections::HashSet::new();
        if rebased && out.iter().any(|&x| !bases.insert(base(self, x))) {
            let c = self.num(coeff);
            out.push(c);
            return self.mul(&out);
        }
        out.sort_unstable();
        if out.is_empty() {
            return self.num(coeff);
        }
        if coeff.is_one() && out.len() == 1 {
            return out[0];
        }
        if !coeff.is_one() {
            let c = self.num(coeff);
            // A coefficient that overflowed (q·1e308·4) has no real value,
            // and neither has the product.
            if self.is_undefined(c) {
                return c;
            }
            out.insert(0, c);
        }
        self.intern(Node::Mul(out.into_boxed_slice()))
    }

    /// `base ** exponent` in canonical form.
    pub fn pow(&mut self, b: ExprId, e: ExprId) -> ExprId {
        if self.is_undefined(b) {
            return b;
        }
        if self.is_undefined(e) {
            return e;
        }
        let bn = self.as_num(b);
        let en = self.as_num(e);
        if (bn.is_none() || en.is_none()) && self.is_constant(b) && self.is_constant(e) {
            // Constants that are not numbers ((1 − √2)^½): as in `func`.
            // Only a fractional power of a negative constant: a constant
            // reciprocal stays symbolic, for the factoring to cancel.
            let v =
                crate::expr::Evaluator::new(self, &[b, e]).eval(&crate::expr::Inputs::default());
            if v[1] != v[1].trunc() && super::eval::pow(v[0], v[1]).is_nan() {
                return self.undefined();
            }
        }
        if let Some(en) = en {
            if en.is_zero() {
                return self.one();
            }
            if en.is_one() {
                return b;
            }
        }
        if let Some(bn) = bn {
            if bn.is_one() {
                return self.one();
            }
            if bn.is_zero() {
                return match en {
                    Some(en) if en.is_negative() => self.undefined(),
                    Some(_) => self.zero(),
                    None => self.intern(Node::Pow(b, e)),
                };
            }
            if let Some(en) = en {
                return self.numeric_pow(bn, en, b, e);
            }
        }
        let e_int = match en {
            Some(Num::Rat(r)) if r.is_integer() => Some(r),
            _ => None,
        };
        match self.node(b).clone() {
            Node::Pow(inner, a) if e_int.is_some() => {
                let ne = self.mul2(a, e);
                self.pow(inner, ne)
            }
            Node::Mul(fs) if e_int.is_some() => {
                let parts: Vec<ExprId> = fs.iter().map(|&f| self.pow(f, e)).collect();
                self.mul(&parts)
            }
            // |x|^2k = x^2k.
            Node::Func(Func::Abs, inner) if self.is_even_integer(e) => self.pow(inner, e),
            // (x^2k)^e = |x|^(2k e) for real x: √(x²) is |x|, with no square
            // root on the critical path and no guard for its derivative at 0.
            Node::Pow(inner, a) if en.is_some() && self.is_even_integer(a) => {
                let ne = self.mul2(a, e);
                let base = if self.is_even_integer(ne) {
                    inner
                } else {
                    self.func(Func::Abs, inner)
                };
                self.pow(base, ne)
            }
            // A product of factors that are never negative takes the power
            // factor by factor: √(k x²) = √k |x|.
            Node::Mul(fs) if en.is_some() && fs.iter().all(|&f| self.is_nonnegative(f)) => {
                let parts: Vec<ExprId> = fs.iter().map(|&f| self.pow(f, e)).collect();
                self.mul(&parts)
            }
            _ => self.intern(Node::Pow(b, e)),
        }
    }

    /// `e` with numeric factors of sums spread over their terms, in `e` and
    /// in the terms of a sum `e`: k (a + b) → k a + k b.
    fn spread(&mut self, e: ExprId) -> ExprId {
        match self.node(e).clone() {
            Node::Mul(fs) if fs.len() == 2 && self.as_num(fs[0]).is_some() => {
                match self.node(fs[1]).clone() {
                    Node::Add(ts) => {
                        let k = fs[0];
                        let ns: Vec<ExprId> = ts
                            .iter()
                            .map(|&t| {
                                let kt = self.mul2(k, t);
                                self.spread(kt)
                            })
                            .collect();
                        self.add(&ns)
                    }
                    _ => e,
                }
            }
            Node::Add(ts) => {
                let ns: Vec<ExprId> = ts.iter().map(|&t| self.spread(t)).collect();
                self.add(&ns)
            }
            _ => e,
        }
    }

    /// −e with a sum's terms negated one by one, so that adding it to an
    /// equal sum collects to zero (`neg` keeps −(a + b) whole).
    fn negated_terms(&mut self, e: ExprId) -> ExprId {
        match self.node(e).clone() {
            Node::Add(ts) => {
                let ns: Vec<ExprId> = ts.iter().map(|&t| self.neg(t)).collect();
                self.add(&ns)
            }
            _ => self.neg(e),
        }
    }

    fn is_zero_num(&self, e: ExprId) -> bool {
        self.as_num(e).is_some_and(|n| n.is_zero())
    }

    fn is_even_integer(&self, e: ExprId) -> bool {
        matches!(self.as_num(e), Some(Num::Rat(r)) if r.is_integer() && r.numer() % 2 == 0)
    }

    /// Whether `e` is ≥ 0 for every real value of its symbols, by its form:
    /// a positive number, an even power, an absolute value.
    fn is_nonnegative(&self, e: ExprId) -> bool {
        if let Some(n) = self.as_num(e) {
            return !n.is_negative();
        }
        match self.node(e) {
            Node::Pow(_, a) => self.is_even_integer(*a),
            Node::Func(Func::Abs, _) => true,
            _ => false,
        }
    }

    fn numeric_pow(&mut self, bn: Num, en: Num, b: ExprId, e: ExprId) -> ExprId {
        if let (Num::Rat(br), Num::Rat(er)) = (bn, en) {
            if er.is_integer() {
                if let Some(r) = br.powi(er.numer()) {
                    return self.rational(r);
                }
                return self.float(br.to_f64().powf(er.to_f64()));
            }
            if br.is_negative() {
                // Real-valued engine: a negative base has no real fractional power.
                return self.undefined();
            }
            if let Some(root) = br.root(er.denom())
                && let Some(r) = root.powi(er.numer())
            {
                return self.rational(r);
            }
            // Keep irrational constants such as sqrt(2) exact.
            return self.intern(Node::Pow(b, e));
        }
        let x = bn.to_f64().powf(en.to_f64());
        self.float(x)
    }

    /// An elementary function, folded when its argument is a number.
    pub fn func(&mut self, f: Func, a: ExprId) -> ExprId {
        if self.is_undefined(a) {
            return a;
        }
        if let Some(n) = self.as_num(a) {
            let x = n.to_f64();
            let exact_zero = n.is_zero();
            match f {
                Func::Sin | Func::Tan | Func::Asin | Func::Atan | Func::Sinh | Func::Tanh
                    if exact_zero =>
                {
                    return a;
                }
                Func::Cos | Func::Exp | Func::Cosh if exact_zero => return self.one(),
                Func::Ln if n.is_one() => return self.zero(),
                Func::Acos if n.is_one() => return self.zero(),
                Func::Abs => {
                    return match n {
                        Num::Rat(r) if r.is_negative() => self.rational(r.negated()),
                        _ if x < 0.0 => self.float(-x),
                        _ => a,
                    };
                }
                Func::Floor => {
                    return match n {
                        // The denominator is positive.
                        Num::Rat(r) => self.int(r.numer().div_euclid(r.denom())),
                        _ => self.float(x.floor()),
                    };
                }
                _ => {}
            }
            let y = f.apply(x);
            if !y.is_finite() || (matches!(f, Func::Ln) && x <= 0.0) {
                return self.undefined();
            }
            if matches!(n, Num::Float(_)) {
                return self.float(y);
            }
            // An exact argument stays symbolic (sin(1)); it is a constant the
            // optimizer folds, and printing keeps it readable.
        } else if self.is_constant(a) {
            // A constant that is not a number (acos(√2)): evaluated once, so
            // that one outside the function's domain has no real value here
            // too, not a NaN for the optimizer to fold into the program.
            let x =
                crate::expr::Evaluator::new(self, &[a]).eval(&crate::expr::Inputs::default())[0];
            let y = f.apply(x);
            if !x.is_finite() || !y.is_finite() || (matches!(f, Func::Ln) && x <= 0.0) {
                return self.undefined();
            }
        }
        // Of a choice between numbers: the choice between the two values,
        // where both have one (constants the optimizer folds).
        if let Node::Select(c, t, e) = *self.node(a)
            && self.as_num(t).is_some()
            && self.as_num(e).is_some()
        {
            let (ft, fe) = (self.func(f, t), self.func(f, e));
            if [ft, fe]
                .iter()
                .all(|&v| self.is_constant(v) && !self.is_undefined(v))
            {
                return self.select(c, ft, fe);
            }
        }
        match (f, self.node(a).clone()) {
            (Func::Abs, Node::Func(Func::Abs, _)) => a,
            _ => self.intern(Node::Func(f, a)),
        }
    }

    pub fn atan2(&mut self, y: ExprId, x: ExprId) -> ExprId {
        if self.is_undefined(y) {
            return y;
        }
        if self.is_undefined(x) {
            return x;
        }
        if let (Some(yn), Some(xn)) = (self.as_num(y), self.as_num(x)) {
            if yn.is_zero() && !xn.is_negative() && !xn.is_zero() {
                return self.zero();
            }
            return self.float(yn.to_f64().atan2(xn.to_f64()));
        }
        // A number against a choice between numbers (a pathway's guard,
        // `d > 0 ? k : 1`): both branches fold, and the call leaves the program.
        for (i, e) in [y, x].into_iter().enumerate() {
            let other = if i == 0 { x } else { y };
            if let Node::Select(c, a, b) = *self.node(e)
                && self.as_num(other).is_some()
                && self.as_num(a).is_some()
                && self.as_num(b).is_some()
            {
                let (ta, tb) = if i == 0 {
                    (self.atan2(a, x), self.atan2(b, x))
                } else {
                    (self.atan2(y, a), self.atan2(y, b))
                };
                return self.select(c, ta, tb);
            }
        }
        // Behind a choice made by the parameters alone (a pathway's guard):
        // when the chosen branch turns with a coordinate, the choice is
        // taken outside, so that branch loses its atan2.
        for (i, e) in [y, x].into_iter().enumerate() {
            if let Node::Select(c, a, b) = *self.node(e)
                && self.is_parameter_only(c)
            {
                let (ya, xa, yb, xb) = if i == 0 { (a, x, b, x) } else { (y, a, y, b) };
                if self.turning_with(ya, xa).is_some() {
                    let ta = self.atan2(ya, xa);
                    let tb = self.atan2(yb, xb);
                    return self.select(c, ta, tb);
                }
            }
        }
        if let Some(theta) = self.angle_of(y, x) {
            // atan2(k sin θ, k cos θ) = θ reduced by whole turns: no atan2
            // on the critical path, and its derivative is 1, as SymPy's
            // geodesics have it.
            return self.whole_turns(theta);
        }
        if let Some((q, b, a)) = self.turning_with(y, x) {
            // (x, y) = R(q) (a, b) with a, b free of q: its angle is q plus
            // the angle of (a, b), which is typically parameter-only (a
            // point fixed in a frame turning by q) and goes to prepare.
            let phi = self.atan2(b, a);
            let angle = self.add2(q, phi);
            return self.whole_turns(angle);
        }
        self.intern(Node::Atan2(y, x))
    }

    /// The angle of (x, y) in [0, 2π): atan2 shifted by 2π where it is
    /// negative (SymPy's `_directional_atan`). For a point turning with an
    /// angle θ this is θ − 2π ⌊θ/2π⌋: one floor, no atan2 and no select.
    pub fn atan2_turn(&mut self, y: ExprId, x: ExprId) -> ExprId {
        let theta = match self.angle_of(y, x) {
            Some(t) => Some(t),
            None => self.turning_with(y, x).map(|(q, b, a)| {
                let phi = self.atan2(b, a);
                self.add2(q, phi)
            }),
        };
        if let Some(theta) = theta {
            let two_pi = self.float(std::f64::consts::TAU);
            let inv = self.float(1.0 / std::f64::consts::TAU);
            let turns = self.mul2(theta, inv);
            let k = self.func(Func::Floor, turns);
            let shift = self.mul2(two_pi, k);
            return self.sub(theta, shift);
        }
        let raw = self.atan2(y, x);
        let two_pi = self.float(std::f64::consts::TAU);
        let wrapped = self.add2(raw, two_pi);
        // atan2 < 0 → shift by 2π; select tests `−atan2 > 0`.
        let neg = self.neg(raw);
        self.select(neg, wrapped, raw)
    }

    /// θ reduced by whole turns into atan2's range (−π, π]:
    /// θ + 2π ⌊(π − θ)/2π⌋.
    fn whole_turns(&mut self, theta: ExprId) -> ExprId {
        let two_pi = self.float(std::f64::consts::TAU);
        let inv = self.float(1.0 / std::f64::consts::TAU);
        let pi = self.float(std::f64::consts::PI);
        let rest = self.sub(pi, theta);
        let turns = self.mul2(rest, inv);
        let k = self.func(Func::Floor, turns);
        let shift = self.mul2(two_pi, k);
        self.add2(theta, shift)
    }

    /// A coordinate q with (x, y) = R(q) (a, b), and (q, b, a): exactly
    /// when ∂x/∂q = −y and ∂y/∂q = x as identities of the DAG (then (x, y)
    /// turns rigidly with q, and (a, b) is its value at q = 0).
    fn turning_with(&mut self, y: ExprId, x: ExprId) -> Option<(ExprId, ExprId, ExprId)> {
        let coords: Vec<u32> = self
            .reachable(&[x, y])
            .into_iter()
            .filter_map(|e| match self.node(e) {
                Node::Sym(Symbol::Coord(i)) => Some(*i),
                _ => None,
            })
            .collect();
        for i in coords {
            let q = Symbol::Coord(i);
            // Sums collect like terms, so an identity folds to zero once
            // numeric factors of sums are spread over their terms.
            let dx = self.diff(x, q);
            let dy = self.diff(y, q);
            let (dx, dy, ys) = (self.spread(dx), self.spread(dy), self.spread(y));
            let nx = self.spread(x);
            let nx = self.negated_terms(nx);
            let (sx, sy) = (self.add2(dx, ys), self.add2(dy, nx));
            if !(self.is_zero_num(sx) && self.is_zero_num(sy)) {
                continue;
            }
            let zero = self.zero();
            let at_zero: HashMap<Symbol, ExprId> = [(q, zero)].into_iter().collect();
            let a = self.substitute(x, &at_zero);
            let b = self.substitute(y, &at_zero);
            let qe = self.sym(q);
            return Some((qe, b, a));
        }
        None
    }

    /// θ when `y` = k sin θ and `x` = k cos θ for one positive number k.
    fn angle_of(&mut self, y: ExprId, x: ExprId) -> Option<ExprId> {
        let (ky, sy) = self.split_coeff(y);
        let (kx, sx) = self.split_coeff(x);
        if ky != kx || ky.is_negative() || ky.is_zero() {
            return None;
        }
        match (self.node(sy), self.node(sx)) {
            (Node::Func(Func::Sin, a), Node::Func(Func::Cos, b)) if a == b => Some(*a),
            _ => None,
        }
    }

    /// `x` kept whole inside the sums and products it is used in (see
    /// [`Node::Group`]); anything but a sum is its own group.
    pub fn group(&mut self, x: ExprId) -> ExprId {
        match self.node(x) {
            Node::Add(_) => self.intern(Node::Group(x)),
            _ => x,
        }
    }

    /// Piecewise `if cond > 0 { then } else { otherwise }`.
    pub fn select(&mut self, cond: ExprId, then: ExprId, otherwise: ExprId) -> ExprId {
        for x in [cond, then, otherwise] {
            if self.is_undefined(x) {
                return x;
            }
        }
        if then == otherwise {
            return then;
        }
        if let Some(c) = self.as_num(cond) {
            return if c.to_f64() > 0.0 { then } else { otherwise };
        }
        // A choice on the same condition inside a branch is already made.
        if let Node::Select(c2, a, _) = *self.node(then)
            && c2 == cond
        {
            return self.select(cond, a, otherwise);
        }
        if let Node::Select(c2, _, b) = *self.node(otherwise)
            && c2 == cond
        {
            return self.select(cond, then, b);
        }
        self.intern(Node::Select(cond, then, otherwise))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn like_terms_and_factors_collect() {
        let mut a = Arena::new();
        let x = a.new_param("x");
        let y = a.new_param("y");
        let xx = a.add2(x, x);
        let two = a.int(2);
        let two_x = a.mul2(two, x);
        assert_eq!(xx, two_x);
        let sq = a.mul2(x, x);
        assert_eq!(sq, a.powi(x, 2));
        let z = a.sub(x, x);
        assert!(a.is_zero(z));
        let xy = a.mul2(x, y);
        let yx = a.mul2(y, x);
        assert_eq!(xy, yx);
        let s = a.sqrt(x);
        let s2 = a.mul2(s, s);
        assert_eq!(s2, x);
        let q = a.div(x, x);
        assert_eq!(q, a.one());
    }

    #[test]
    fn sine_squared_plus_cosine_squared_collects() {
        let mut a = Arena::new();
        let x = a.new_param("x");
        let r = a.new_param("r");
        let s = a.func(Func::Sin, x);
        let c = a.func(Func::Cos, x);
        let s2 = a.powi(s, 2);
        let c2 = a.powi(c, 2);
        let r2 = a.powi(r, 2);
        let t1 = a.mul(&[r2, s2]);
        let t2 = a.mul(&[r2, c2]);
        assert_eq!(a.add(&[t1, t2]), r2);
        let one = a.add(&[s2, c2]);
        assert_eq!(one, a.one());
    }

    #[test]
    fn half_float_is_exact() {
        let mut a = Arena::new();
        let x = a.new_param("x");
        let h = a.float(0.5);
        let hx = a.mul2(h, x);
        let sum = a.add2(hx, hx);
        assert_eq!(sum, x);
    }

    #[test]
    fn literal_division_by_zero_is_undefined() {
        let mut a = Arena::new();
        let x = a.new_param("x");
        let z = a.zero();
        let d = a.div(x, z);
        assert!(a.is_undefined(d));
        let m = a.int(-1);
        let s = a.sqrt(m);
        assert!(a.is_undefined(s));
        let two = a.int(2);
        let ac = a.func(Func::Acos, two);
        assert!(a.is_undefined(ac));
    }

    #[test]
    fn integer_powers_distribute_over_products() {
        let mut a = Arena::new();
        let x = a.new_param("x");
        let y = a.new_param("y");
        let xy = a.mul2(x, y);
        let p = a.powi(xy, 2);
        let x2 = a.powi(x, 2);
        let y2 = a.powi(y, 2);
        assert_eq!(p, a.mul2(x2, y2));
    }

    #[test]
    fn roots_of_even_powers_are_absolute_values() {
        let mut a = Arena::new();
        let x = a.new_param("x");
        let y = a.new_param("y");
        let ax = a.func(Func::Abs, x);
        let x2 = a.powi(x, 2);
        assert_eq!(a.sqrt(x2), ax);
        // √(k x²) = √k |x| for a positive k; |x|² = x².
        let k = a.float(0.0144);
        let kx2 = a.mul2(k, x2);
        let r = a.sqrt(kx2);
        let k12 = a.float(0.12);
        assert_eq!(r, a.mul2(k12, ax));
        assert_eq!(a.powi(ax, 2), x2);
        // (x²)^(−3/2) = |x|^−3; x⁴ under a root is x² again.
        let m32 = a.rational(Rational::new(-3, 2).unwrap());
        let p = a.pow(x2, m32);
        let m3 = a.int(-3);
        assert_eq!(p, a.pow(ax, m3));
        let x4 = a.powi(x, 4);
        assert_eq!(a.sqrt(x4), x2);
        // Not when a factor may be negative: √(x² y) stays a root.
        let x2y = a.mul2(x2, y);
        let r = a.sqrt(x2y);
        assert!(matches!(a.node(r), Node::Pow(..)));
    }

    #[test]
    fn atan2_of_a_sine_and_cosine_is_the_angle_reduced_by_whole_turns() {
        let mut a = Arena::new();
        let t = a.new_param("t");
        let (s, c) = (a.func(Func::Sin, t), a.func(Func::Cos, t));
        let k = a.float(0.5);
        let (ks, kc) = (a.mul2(k, s), a.mul2(k, c));
        let e = a.atan2(ks, kc);
        assert!(
            !a.reachable(&[e])
                .iter()
                .any(|&n| matches!(a.node(n), Node::Atan2(..)))
        );
        for i in -400..=400 {
            let x = f64::from(i) * 0.0437 + 0.001;
            let p = [x];
            let inputs = crate::expr::Inputs {
                params: &p,
                ..Default::default()
            };
            let got = crate::expr::Evaluator::new(&a, &[e]).eval(&inputs)[0];
            let want = x.sin().atan2(x.cos());
            assert!(
                (got - want).abs() < 1e-12,
                "atan2(sin {x}, cos {x}): {got} vs {want}"
            );
        }
        // Different factors, or a negative one, keep the atan2.
        let m = a.float(-0.5);
        let (ms, mc) = (a.mul2(m, s), a.mul2(m, c));
        let e = a.atan2(ms, mc);
        assert!(matches!(a.node(e), Node::Atan2(..)));
        let e = a.atan2(ks, c);
        assert!(matches!(a.node(e), Node::Atan2(..)));
    }

    #[test]
    fn the_angle_of_a_point_turning_with_a_coordinate_is_the_coordinate_plus_a_constant() {
        let mut a = Arena::new();
        let q = a.new_coord("q");
        let r = a.new_coord("r");
        let pa = a.new_param("a");
        let pb = a.new_param("b");
        let pc = a.new_param("c");
        let (s, c) = (a.func(Func::Sin, q), a.func(Func::Cos, q));
        // (x, y) = R(q) (a, b r): b r is free of q, so r may stay.
        let br = a.mul2(pb, r);
        let ac = a.mul2(pa, c);
        let bs = a.mul2(br, s);
        let x = a.sub(ac, bs);
        let as_ = a.mul2(pa, s);
        let bc = a.mul2(br, c);
        let y = a.add2(as_, bc);
        // Behind a choice made by a parameter alone, as the pathways guard.
        let one = a.one();
        let xg = a.select(pc, x, one);
        let turned = a.atan2(y, x);
        let atan2_of_q = a
            .reachable(&[turned])
            .into_iter()
            .any(|n| match *a.node(n) {
                Node::Atan2(u, v) => {
                    a.may_contain(u, Symbol::Coord(0)) || a.may_contain(v, Symbol::Coord(0))
                }
                _ => false,
            });
        assert!(!atan2_of_q, "an atan2 of q is left");
        let e = a.atan2(y, xg);
        assert!(matches!(*a.node(e), Node::Select(cc, t, _) if cc == pc && t == turned));
        for i in 0..200 {
            let t = f64::from(i) * 0.173 - 17.0;
            let (av, bv, rv) = (
                0.3 + 0.01 * f64::from(i % 7),
                -0.2 + 0.05 * f64::from(i % 9),
                0.5 + 0.1 * f64::from(i % 5),
            );
            let cv = if i % 3 == 0 { -1.0 } else { 1.0 };
            let (p, qs) = ([av, bv, cv], [t, rv]);
            let inputs = crate::expr::Inputs {
                params: &p,
                q: &qs,
                ..Default::default()
            };
            let got = crate::expr::Evaluator::new(&a, &[e]).eval(&inputs)[0];
            let (xv, yv) = (
                av * t.cos() - bv * rv * t.sin(),
                av * t.sin() + bv * rv * t.cos(),
            );
            let want = if cv > 0.0 {
                yv.atan2(xv)
            } else {
                yv.atan2(1.0)
            };
            assert!((got - want).abs() < 1e-12, "q = {t}: {got} vs {want}");
        }
    }

    #[test]
    fn the_turning_angle_is_atan2_shifted_into_zero_to_two_pi() {
        let mut a = Arena::new();
        let t = a.new_param("t");
        let k = a.new_param("k");
        let (s, c) = (a.func(Func::Sin, t), a.func(Func::Cos, t));
        // A plain pair, and one no identity takes (k sin t over cos t).
        let turn = a.atan2_turn(s, c);
        assert!(
            !a.reachable(&[turn])
                .iter()
                .any(|&n| matches!(a.node(n), Node::Atan2(..) | Node::Select(..)))
        );
        let ks = a.mul2(k, s);
        let other = a.atan2_turn(ks, c);
        for i in -300i32..=300 {
            let x = f64::from(i) * 0.0613 + 0.002;
            let kv = 0.5 + f64::from(i.rem_euclid(5)) * 0.3;
            let p = [x, kv];
            let inputs = crate::expr::Inputs {
                params: &p,
                ..Default::default()
            };
            let v = crate::expr::Evaluator::new(&a, &[turn, other]).eval(&inputs);
            for (got, (yy, xx)) in v
                .into_iter()
                .zip([(x.sin(), x.cos()), (kv * x.sin(), x.cos())])
            {
                let raw = yy.atan2(xx);
                let want = if raw < 0.0 {
                    raw + std::f64::consts::TAU
                } else {
                    raw
                };
                assert!((got - want).abs() < 1e-12, "t = {x}: {got} vs {want}");
            }
        }
    }

    #[test]
    fn two_parameter_only_angles_sum_through_one_atan2_where_both_lie_right_of_the_axis() {
        let mut a = Arena::new();
        let y1 = a.new_param("y1");
        let y2 = a.new_param("y2");
        let r = a.new_param("r");
        let x2 = a.new_param("x2");
        let q = a.new_coord("q");
        let three = a.int(3);
        // 3·atan2(y1, r) + 3·atan2(y2, r) + q: one atan2 behind r > 0.
        let t1 = a.atan2(y1, r);
        let t2 = a.atan2(y2, r);
        let (u1, u2) = (a.mul2(three, t1), a.mul2(three, t2));
        let same_x = a.add(&[u1, q, u2]);
        // atan2(y1, r) − atan2(y2, x2): coefficients differ, left alone;
        // atan2(y1, r) + atan2(y2, x2): behind r > 0 and x2 > 0.
        let t3 = a.atan2(y2, x2);
        let differ = a.sub(t1, t3);
        let two_x = a.add2(t1, t3);
        let calls = |a: &Arena, e: ExprId| {
            a.reachable(&[e])
                .into_iter()
                .filter(|&n| matches!(a.node(n), Node::Atan2(..)))
                .count()
        };
        assert!(matches!(a.node(differ), Node::Add(xs) if xs.len() == 2));
        assert_eq!(calls(&a, differ), 2);
        // The merged angle and, for the other case, the two calls.
        assert_eq!(calls(&a, same_x), 3);
        assert!(matches!(a.node(two_x), Node::Select(..)));
        // Adding the fallback again builds no deeper choice.
        let again = a.add2(two_x, q);
        let again = a.sub(again, q);
        assert_eq!(again, two_x);
        let mut worst: f64 = 0.0;
        for i in 0..400 {
            let f = f64::from(i);
            let (y1v, y2v) = (7.0 * (0.37 * f).sin(), -5.0 * (0.61 * f).cos());
            let rv = if i % 5 == 0 {
                -0.4 - 0.01 * f
            } else {
                1e-3 + 0.02 * f
            };
            let x2v = if i % 7 == 0 {
                0.0
            } else {
                3.0 * (0.29 * f).sin()
            };
            let qv = 0.1 * f - 20.0;
            let (p, qs) = ([y1v, y2v, rv, x2v], [qv]);
            let inputs = crate::expr::Inputs {
                params: &p,
                q: &qs,
                ..Default::default()
            };
            let got = crate::expr::Evaluator::new(&a, &[same_x, two_x]).eval(&inputs);
            let want = [
                3.0 * y1v.atan2(rv) + qv + 3.0 * y2v.atan2(rv),
                y1v.atan2(rv) + y2v.atan2(x2v),
            ];
            for (g, w) in got.iter().zip(want) {
                worst = worst.max((g - w).abs() / w.abs().max(1.0));
            }
        }
        assert!(worst < 1e-14, "worst {worst}");
    }

    #[test]
    fn a_function_of_a_choice_between_numbers_is_a_choice_between_values() {
        let mut a = Arena::new();
        let c = a.new_param("c");
        let (k, one, quarter) = (a.float(0.02), a.one(), a.float(-0.25));
        let guard = a.select(c, k, one);
        let e = a.atan2(quarter, guard);
        let Node::Select(cc, t, f) = *a.node(e) else {
            panic!("{:?}", a.node(e));
        };
        assert_eq!(cc, c);
        assert_eq!(a.as_num(t).unwrap().to_f64(), (-0.25f64).atan2(0.02));
        assert_eq!(a.as_num(f).unwrap().to_f64(), (-0.25f64).atan2(1.0));
        let e = a.atan2(guard, quarter);
        assert!(matches!(a.node(e), Node::Select(..)));
        let e = a.func(Func::Exp, guard);
        let Node::Select(_, t, f) = *a.node(e) else {
            panic!("{:?}", a.node(e));
        };
        assert_eq!(a.as_num(t).unwrap().to_f64(), 0.02f64.exp());
        // e¹ stays exact, a constant.
        assert!(matches!(a.node(f), Node::Func(Func::Exp, _)) && a.is_constant(f));
        // A branch without a real value keeps the call.
        let minus = a.float(-1.0);
        let guard = a.select(c, k, minus);
        let e = a.func(Func::Ln, guard);
        assert!(matches!(a.node(e), Node::Func(Func::Ln, _)));
    }

    #[test]
    fn an_even_power_of_an_absolute_value_merges_with_the_powers_of_its_argument() {
        let mut a = Arena::new();
        let r = a.new_param("r");
        let x = a.new_param("x");
        let abs = a.func(Func::Abs, r);
        let inv = a.powi(abs, -1);
        let r2 = a.powi(r, 2);
        // r² · |r|⁻¹ · |r|⁻¹ · x = x
        assert_eq!(a.mul(&[r2, inv, inv, x]), x);
        let r3 = a.powi(r, 3);
        let e = a.mul(&[inv, r3, inv]);
        assert_eq!(e, r);
        // √(r²) = |r| meets |r|⁻¹.
        let half = a.rational(Rational::HALF);
        let root = a.pow(r2, half);
        assert_eq!(a.mul(&[root, inv, x]), x);
    }

    #[test]
    fn a_choice_inside_a_branch_of_the_same_choice_is_already_made() {
        let mut a = Arena::new();
        let c = a.new_param("c");
        let (x, y, z) = (a.new_param("x"), a.new_param("y"), a.new_param("z"));
        let inner = a.select(c, x, y);
        assert_eq!(a.select(c, z, inner), a.select(c, z, y));
        assert_eq!(a.select(c, inner, z), a.select(c, x, z));
    }
}
