//! Common factors out of sums: Σ g·F·Xᵢ → g·F·Σ Xᵢ.
//!
//! Derivatives come out as sums whose terms share a coefficient and factors
//! (`2R·cosθ·a + 2R·sinθ·b`); pulling those out saves one multiplication per
//! term and lets the coefficient merge with the constants around it, which
//! the parameter hoisting then folds into one `c[k]`.

use std::collections::HashMap;

use crate::expr::{Arena, ExprId, Node, Num, Rational};

fn gcd(a: i64, b: i64) -> i64 {
    let (mut a, mut b) = (a.unsigned_abs(), b.unsigned_abs());
    while b != 0 {
        let t = a % b;
        a = b;
        b = t;
    }
    a as i64
}

/// Rewrites every sum reachable from `roots`; returns the new roots.
pub(super) fn factor_sums(a: &mut Arena, roots: &[ExprId]) -> Vec<ExprId> {
    a.rewrite(roots, |a, n, done| {
        let get = |x: &ExprId| done[x];
        match a.node(n).clone() {
            Node::Add(xs) => {
                let v: Vec<ExprId> = xs.iter().map(get).collect();
                Some(factor_one(a, &v))
            }
            Node::Pow(b, x) => {
                // A sum of quotients factored into a product is not raised
                // to a power beyond ±1: the power would distribute over the
                // factors, and (s·(1 + 1/q))² overflows to 0·∞ at s = 0,
                // q = 1e-300, where the model squares 0/q + 0 = 0.
                let (b2, x2) = (get(&b), get(&x));
                let beyond_one = a.as_num(x2).is_some_and(|e| e.to_f64().abs() > 1.0);
                if beyond_one && matches!(a.node(b2), Node::Mul(_)) && has_quotient(a, b) {
                    Some(a.pow(b, x2))
                } else {
                    Some(a.pow(b2, x2))
                }
            }
            Node::Group(x) => Some(regroup(a, get(&x))),
            _ => None,
        }
    })
}

/// Whether `e` is a sum with a term that divides (a negative power).
fn has_quotient(a: &mut Arena, e: ExprId) -> bool {
    let Node::Add(ts) = a.node(e).clone() else {
        return false;
    };
    ts.iter().any(|&t| {
        split(a, t)
            .1
            .iter()
            .any(|(_, x)| a.as_num(*x).is_some_and(|n| n.is_negative()))
    })
}

/// A group's operand after factoring: a sum stays one group; a product that
/// factoring made of it (`g·F·Σ Xᵢ`) keeps its sums grouped, so the sums
/// it is used in cannot flatten them again when they take its factors out.
fn regroup(a: &mut Arena, x: ExprId) -> ExprId {
    match a.node(x).clone() {
        Node::Mul(fs) => {
            let fs: Vec<ExprId> = fs.iter().map(|&f| a.group(f)).collect();
            a.mul(&fs)
        }
        _ => a.group(x),
    }
}

/// Whether taking b^m out of b^e leaves exactly b^(e − m): the exponents
/// are added in f64 once they are not small rationals, and 1e20 − 1 is
/// 1e20 there, so s·s^(1e20 − 1) would be s^(1e20 + 1)·… where the model
/// had s^1e20 (at s = −1 the sign flips).
fn splits_exactly(e: Num, m: Num) -> bool {
    let rest = e.plus(m.times(Num::Rat(Rational::integer(-1))));
    if let (Num::Rat(_), Num::Rat(_), Num::Rat(_)) = (e, m, rest) {
        return true;
    }
    // e − m exact in f64: its rounding error by TwoSum is zero.
    let (x, y) = (e.to_f64(), -m.to_f64());
    let s = x + y;
    let yy = s - x;
    let err = (x - (s - yy)) + (y - yy);
    s.is_finite() && err == 0.0
}

/// A term as (coefficient, [(base, exponent)]).
fn split(a: &mut Arena, t: ExprId) -> (Num, Vec<(ExprId, ExprId)>) {
    let factors: Vec<ExprId> = match a.node(t) {
        Node::Mul(fs) => fs.to_vec(),
        _ => vec![t],
    };
    let one = a.one();
    let mut coeff = Num::Rat(Rational::ONE);
    let mut out = Vec::new();
    for f in factors {
        if let Some(n) = a.as_num(f) {
            coeff = coeff.times(n);
            continue;
        }
        match a.node(f) {
            Node::Pow(b, e) if a.as_num(*e).is_some() => out.push((*b, *e)),
            _ => out.push((f, one)),
        }
    }
    (coeff, out)
}

fn factor_one(a: &mut Arena, terms: &[ExprId]) -> ExprId {
    let sum = a.add(terms);
    let Node::Add(ts) = a.node(sum).clone() else {
        return sum;
    };
    let parts: Vec<(Num, Vec<(ExprId, ExprId)>)> = ts.iter().map(|&t| split(a, t)).collect();
    // Coefficients near the ends of the f64 range (1e308·q·x + 1e308·q·y)
    // are left alone: taking q out multiplies 1e308 by the rest first,
    // which can overflow where the model's 1e308·q did not (q = 0).
    if parts.iter().any(|(c, _)| extreme(*c)) {
        return sum;
    }
    // The coefficient: gcd of the numerators over the lcm of the denominators.
    let mut g: Option<(i64, i64)> = None;
    for (c, _) in &parts {
        let Num::Rat(r) = c else {
            g = None;
            break;
        };
        // In i128: the lcm of two i64 denominators can leave i64 (it would
        // wrap in a release build), and the bound below drops it anyway.
        g = Some(match g {
            None => (r.numer().unsigned_abs() as i64, r.denom()),
            Some((n, d)) => {
                let l = (d as i128) / (gcd(d, r.denom()) as i128) * (r.denom() as i128);
                (gcd(n, r.numer()), l.min(i64::MAX as i128) as i64)
            }
        });
        if g.is_some_and(|(_, d)| d > 1 << 40) {
            g = None;
            break;
        }
    }
    // Only a coefficient of at least one comes out: the terms left inside
    // shrink, so none overflows where the model's own did not (taking ½ out
    // of q − 3/2 made 2q − 3, and 1e308/(q − 3/2) became 2e308/(2q − 3)),
    // and none rounds a tiny coefficient to zero.
    let coeff = g
        .and_then(|(n, d)| Rational::new(n as i128, d as i128))
        .filter(|r| !r.is_one() && !r.is_zero() && r.to_f64() >= 1.0);
    // Bases in every term with a numeric exponent of one sign: the smallest.
    let mut common: Vec<(ExprId, Num)> = Vec::new();
    if let Some((_, first)) = parts.first() {
        for &(b, e) in first {
            let Some(e0) = a.as_num(e) else { continue };
            let mut m = e0;
            let mut everywhere = true;
            for (_, fs) in &parts[1..] {
                match fs
                    .iter()
                    .find(|(bb, _)| *bb == b)
                    .and_then(|(_, ee)| a.as_num(*ee))
                {
                    Some(x) if x.is_negative() == e0.is_negative() => {
                        let closer = if e0.is_negative() {
                            x.to_f64() > m.to_f64()
                        } else {
                            x.to_f64() < m.to_f64()
                        };
                        if closer {
                            m = x;
                        }
                    }
                    _ => {
                        everywhere = false;
                        break;
                    }
                }
            }
            // Every term's exponent must split exactly around m.
            let exact = everywhere
                && parts.iter().all(|(_, fs)| {
                    fs.iter()
                        .filter(|(bb, _)| *bb == b)
                        .all(|(_, ee)| a.as_num(*ee).is_some_and(|x| splits_exactly(x, m)))
                });
            if exact {
                common.push((b, m));
            }
        }
    }
    if coeff.is_none() && common.is_empty() {
        return partial(a, ts.to_vec(), 0);
    }
    let mut outer: Vec<ExprId> = Vec::new();
    if let Some(c) = coeff {
        outer.push(a.rational(c));
    }
    for &(b, e) in &common {
        let en = a.num(e);
        outer.push(a.pow(b, en));
    }
    let divisor = a.mul(&outer);
    let inv = a.recip(divisor);
    let reduced: Vec<ExprId> = ts.iter().map(|&t| a.mul2(t, inv)).collect();
    let inner = partial(a, reduced, 0);
    a.mul2(divisor, inner)
}

/// A coefficient whose product with an ordinary value may leave the f64
/// range: beyond 2^±500.
pub(super) fn extreme(c: Num) -> bool {
    let v = c.to_f64().abs();
    v != 0.0 && !(1e-150..=1e150).contains(&v)
}

/// Greedy factoring of a factor shared by some of the terms:
/// F·x + F·y + z → F·(x + y) + z, the most frequent factor first.
fn partial(a: &mut Arena, terms: Vec<ExprId>, depth: u32) -> ExprId {
    if depth > 6 || terms.len() < 3 {
        return a.add(&terms);
    }
    let mut count: HashMap<ExprId, usize> = HashMap::new();
    for &t in &terms {
        let (_, fs) = split(a, t);
        for (b, e) in fs {
            if a.as_num(e).is_some_and(|n| !n.is_negative()) {
                *count.entry(b).or_default() += 1;
            }
        }
    }
    let best = count
        .iter()
        .filter(|(_, c)| **c >= 2 && **c < terms.len())
        .max_by(|x, y| x.1.cmp(y.1).then(y.0.cmp(x.0)))
        .map(|(b, _)| *b);
    let Some(b) = best else { return a.add(&terms) };
    let (with, without): (Vec<ExprId>, Vec<ExprId>) = terms.into_iter().partition(|&t| {
        split(a, t)
            .1
            .iter()
            .any(|(x, e)| *x == b && !a.as_num(*e).is_some_and(|n| n.is_negative()))
    });
    // Take out b to the smallest power the terms hold, never more: taking
    // `s` out of √s·x + √s·y would leave s^(−½) inside, a division by zero
    // at s = 0 that the model never had.
    let mut least: Option<Num> = None;
    for &t in &with {
        for (x, e) in split(a, t).1 {
            if x == b
                && let Some(n) = a.as_num(e)
                && least.is_none_or(|m| n.to_f64() < m.to_f64())
            {
                least = Some(n);
            }
        }
    }
    // An exponent that does not split exactly around the least leaves the
    // terms as they are.
    if let Some(m) = least
        && !with.iter().all(|&t| {
            split(a, t)
                .1
                .iter()
                .filter(|(x, _)| *x == b)
                .all(|(_, e)| a.as_num(*e).is_none_or(|n| splits_exactly(n, m)))
        })
    {
        let mut all = with;
        all.extend(without);
        return a.add(&all);
    }
    let power = match least {
        Some(n) => {
            let e = a.num(n);
            a.pow(b, e)
        }
        None => b,
    };
    let inv = a.recip(power);
    let reduced: Vec<ExprId> = with.iter().map(|&t| a.mul2(t, inv)).collect();
    let inner = partial(a, reduced, depth + 1);
    let grouped = a.mul2(power, inner);
    let rest = partial(a, without, depth + 1);
    a.add2(grouped, rest)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::{Evaluator, Inputs};

    #[test]
    fn a_base_whose_exponents_do_not_split_exactly_stays_in_its_terms() {
        // Regression (model_fuzz at 3000 cases): s − 1e20·s^1e20 became
        // s·(1 − 1e20·s^(1e20 − 1)), and 1e20 − 1 is 1e20 in f64: at
        // s = −1 the product's sign flipped.
        let mut a = Arena::new();
        let s = a.new_coord("s");
        let big = a.float(1e20);
        let p = a.pow(s, big);
        let m = a.float(-1e20);
        let t = a.mul2(m, p);
        let e = a.add2(s, t);
        let out = factor_sums(&mut a, &[e])[0];
        let inputs = Inputs {
            q: &[-1.0],
            ..Default::default()
        };
        let v = Evaluator::new(&a, &[e, out]).eval(&inputs);
        assert_eq!(v[0], v[1], "{v:?}");
        // Small exponents still factor: s + 3·s² → s·(1 + 3·s).
        let three = a.int(3);
        let s2 = a.powi(s, 2);
        let t = a.mul2(three, s2);
        let e = a.add2(s, t);
        let out = factor_sums(&mut a, &[e])[0];
        assert!(matches!(a.node(out), Node::Mul(_)), "{:?}", a.node(out));
    }
}
