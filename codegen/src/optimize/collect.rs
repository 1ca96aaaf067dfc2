//! Linear combinations collected over their state-dependent parts:
//! Σᵢ pᵢ·(aᵢ + bᵢ·cos q + cᵢ·sin q) → A + B·cos q + C·sin q, with A, B and
//! C parameter-only (hoisted into `prepare` as one constant each).
//!
//! The pattern comes from the mechanics: a dot product of a vector whose
//! components are fixed in one frame (an attachment point, a lever arm)
//! with a vector expressed in another multiplies each fixed component by a
//! sum over the rotation's entries. The arena keeps such a product whole,
//! as it must (distributing every coefficient would lose the sharing of
//! the sum), so this pass expands a sum's terms into their inner sums
//! where that does not lengthen the sum, and collects the terms with the
//! same state-dependent factors under one parameter-only coefficient.

use std::collections::HashMap;

use crate::expr::{Arena, ExprId, Node};

/// Rewrites every sum reachable from `roots`; returns the new roots.
pub(super) fn collect_sums(a: &mut Arena, roots: &[ExprId]) -> Vec<ExprId> {
    a.rewrite(roots, |a, n, done| {
        let Node::Add(xs) = a.node(n).clone() else {
            return None;
        };
        let v: Vec<ExprId> = xs.iter().map(|x| done[x]).collect();
        Some(collect_one(a, &v))
    })
}

/// A term as its parameter-only factors (numbers included) and the rest.
fn split(a: &Arena, t: ExprId) -> (Vec<ExprId>, Vec<ExprId>) {
    let factors: Vec<ExprId> = match a.node(t) {
        Node::Mul(fs) => fs.to_vec(),
        _ => vec![t],
    };
    factors.into_iter().partition(|&f| a.is_parameter_only(f))
}

/// The terms of a sum as (coefficient factors, state-dependent factors),
/// each term `P·(Σ uⱼ)` whose one state-dependent factor is a sum (not a
/// group: those are kept whole on purpose) expanded into its `P·uⱼ` when
/// `expand`.
fn terms(a: &Arena, ts: &[ExprId], expand: bool) -> Vec<(Vec<ExprId>, Vec<ExprId>)> {
    let mut out = Vec::new();
    for &t in ts {
        let (p, s) = split(a, t);
        match (expand, s.as_slice()) {
            (true, [inner]) if matches!(a.node(*inner), Node::Add(_)) => {
                let Node::Add(us) = a.node(*inner) else {
                    unreachable!()
                };
                for &u in us.iter() {
                    let (mut pu, su) = split(a, u);
                    pu.extend(&p);
                    out.push((pu, su));
                }
            }
            _ => out.push((p, s)),
        }
    }
    out
}

/// The terms grouped by their state-dependent factors, in order of first
/// appearance: (state part, its coefficients).
fn grouped(a: &mut Arena, parts: Vec<(Vec<ExprId>, Vec<ExprId>)>) -> Vec<(ExprId, Vec<ExprId>)> {
    let mut index: HashMap<ExprId, usize> = HashMap::new();
    let mut out: Vec<(ExprId, Vec<ExprId>)> = Vec::new();
    for (p, s) in parts {
        let key = a.mul(&s);
        let coeff = a.mul(&p);
        match index.get(&key) {
            Some(&k) => out[k].1.push(coeff),
            None => {
                index.insert(key, out.len());
                out.push((key, vec![coeff]));
            }
        }
    }
    out
}

/// Whether summing each group's numeric coefficients keeps what the terms
/// computed apart: not when one swamps another (1e20·(q + s) + 8·q as
/// (1e20 + 8)·q + 1e20·s loses the 8·q where q + s cancels) or when they
/// cancel each other.
fn sums_safely(a: &Arena, groups: &[(ExprId, Vec<ExprId>)]) -> bool {
    groups.iter().all(|(_, cs)| {
        let nums: Vec<f64> = cs
            .iter()
            .filter_map(|&c| a.as_num(c))
            .map(|n| n.to_f64())
            .collect();
        if nums.len() < 2 {
            return true;
        }
        let max = nums.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let min = nums.iter().fold(f64::INFINITY, |m, x| m.min(x.abs()));
        let sum: f64 = nums.iter().sum();
        max <= min * SPREAD && sum.abs() * CANCEL >= max
    })
}

/// Whether the expanded terms' numeric coefficients stay within [`SPREAD`]
/// of one another: expanding 2e20·(q + s) beside a 4.5 sums 2e20·q + 4.5
/// first, and the 4.5 is lost where q + s cancels.
fn expands_safely(a: &Arena, parts: &[(Vec<ExprId>, Vec<ExprId>)]) -> bool {
    let mut max = 0.0f64;
    let mut min = f64::INFINITY;
    for (p, _) in parts {
        let c: f64 = p
            .iter()
            .filter_map(|&f| a.as_num(f))
            .map(|n| n.to_f64())
            .product();
        if c != 0.0 {
            max = max.max(c.abs());
            min = min.min(c.abs());
        }
    }
    max <= min * SPREAD
}

/// The largest ratio of two numeric coefficients summed into one (2^26:
/// half the digits of the smaller one survive), and of a sum of them to
/// its largest term (2^10).
const SPREAD: f64 = 67_108_864.0;
const CANCEL: f64 = 1024.0;

fn collect_one(a: &mut Arena, terms_in: &[ExprId]) -> ExprId {
    let sum = a.add(terms_in);
    let Node::Add(ts) = a.node(sum).clone() else {
        return sum;
    };
    // Coefficients near the ends of the f64 range are left alone, as in
    // the factoring: summed first, they can overflow where the model's
    // products did not.
    if ts.iter().any(|&t| {
        split(a, t)
            .0
            .iter()
            .any(|&f| a.as_num(f).is_some_and(super::factor::extreme))
    }) {
        return sum;
    }
    // Nothing to gain without a parameter-only coefficient somewhere.
    let expandable = ts.iter().any(|&t| {
        let (p, s) = split(a, t);
        !p.is_empty() && matches!(s.as_slice(), [x] if matches!(a.node(*x), Node::Add(_)))
    });
    let plain = grouped(a, terms(a, &ts, false));
    if !sums_safely(a, &plain) {
        return sum;
    }
    let mut best = plain;
    if expandable && expands_safely(a, &terms(a, &ts, true)) {
        let expanded = grouped(a, terms(a, &ts, true));
        // Never a longer sum: each group costs what a term did.
        if expanded.len() <= ts.len() && sums_safely(a, &expanded) {
            best = expanded;
        }
    }
    if best.len() == ts.len() && best.iter().all(|(_, c)| c.len() == 1) {
        return sum;
    }
    let out: Vec<ExprId> = best
        .into_iter()
        .map(|(key, coeffs)| {
            let c = a.add(&coeffs);
            a.mul2(c, key)
        })
        .collect();
    a.add(&out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::Func;

    /// The terms of a sum (a lone term is its own).
    fn terms_of(a: &Arena, e: ExprId) -> usize {
        match a.node(e) {
            Node::Add(ts) => ts.len(),
            _ => 1,
        }
    }

    #[test]
    fn fixed_components_dotted_with_a_rotated_vector_collect_over_sin_and_cos() {
        // Σᵢ kᵢ·(aᵢ + bᵢ cos q + cᵢ sin q), numbers and parameters alike,
        // becomes A + B cos q + C sin q.
        let mut a = Arena::new();
        let q = a.new_coord("q");
        let p = a.new_param("p");
        let (c, s) = (a.func(Func::Cos, q), a.func(Func::Sin, q));
        let mut outer = Vec::new();
        for (k, (x, y, z)) in [
            (0.015, -0.02, -0.25),
            (-0.02, 0.015, 0.04),
            (0.3, 0.1, -0.7),
        ]
        .into_iter()
        .enumerate()
        {
            let (x, y, z) = (a.float(x), a.float(y), a.float(z));
            let (yc, zs) = (a.mul2(y, c), a.mul2(z, s));
            let inner = a.add(&[x, yc, zs]);
            let coeff = if k == 1 { p } else { a.float(0.1 + k as f64) };
            outer.push(a.mul2(coeff, inner));
        }
        let e = a.add(&outer);
        assert_eq!(terms_of(&a, e), 3);
        let out = collect_sums(&mut a, &[e])[0];
        // A + B cos q + C sin q, A's terms parameter-only (one constant
        // when lowered).
        let Node::Add(ts) = a.node(out).clone() else {
            unreachable!()
        };
        let parts: Vec<Vec<ExprId>> = ts.iter().map(|t| split(&a, *t).1).collect();
        assert_eq!(parts.iter().filter(|p| **p == [c]).count(), 1);
        assert_eq!(parts.iter().filter(|p| **p == [s]).count(), 1, "{parts:?}");
        assert_eq!(parts.iter().filter(|p| !p.is_empty()).count(), 2);
        for qv in [0.0, 0.7, -2.1] {
            let inputs = crate::expr::Inputs {
                params: &[1.7],
                q: &[qv],
                ..Default::default()
            };
            let v = crate::expr::Evaluator::new(&a, &[e, out]).eval(&inputs);
            assert!((v[0] - v[1]).abs() <= 1e-15 * v[0].abs().max(1.0), "{v:?}");
        }
    }

    #[test]
    fn a_sum_that_would_grow_or_a_group_is_left_whole() {
        let mut a = Arena::new();
        let q = a.new_coord("q");
        let r = a.new_coord("r");
        let p = a.new_param("p");
        let (c, s) = (a.func(Func::Cos, q), a.func(Func::Sin, r));
        // p·(cos q + sin r) + q: expanded it would be three terms.
        let inner = a.add2(c, s);
        let t = a.mul2(p, inner);
        let e = a.add2(t, q);
        assert_eq!(collect_sums(&mut a, &[e])[0], e);
        // A group is kept whole on purpose.
        let g = a.group(inner);
        let t1 = a.mul2(p, g);
        let three = a.int(3);
        let t2 = a.mul2(three, c);
        let e = a.add2(t1, t2);
        assert_eq!(collect_sums(&mut a, &[e])[0], e);
        // Regression (model_fuzz at 3000 cases): 1e20·(q + r) + 8·q stays
        // whole; (1e20 + 8)·q + 1e20·r gave 0 for 8q where q + r = 0.
        let big = a.float(1e20);
        let qr = a.add2(q, r);
        let wide = a.mul2(big, qr);
        let eight = a.int(8);
        let small = a.mul2(eight, q);
        let e = a.add2(wide, small);
        assert_eq!(collect_sums(&mut a, &[e])[0], e);
        // Nor is 2e20·(q + r) + 4.5 + p expanded (model_fuzz at 20000
        // cases): 2e20·q + 4.5 summed first loses the 4.5.
        let big = a.float(2e20);
        let wide = a.mul2(big, qr);
        let half = a.float(4.5);
        let e = a.add(&[wide, half, p]);
        assert_eq!(collect_sums(&mut a, &[e])[0], e);
        // But p·cos q + 3·cos q share their state part.
        let t1 = a.mul2(p, c);
        let e = a.add2(t1, t2);
        let out = collect_sums(&mut a, &[e])[0];
        assert_eq!(terms_of(&a, out), 1);
    }
}
