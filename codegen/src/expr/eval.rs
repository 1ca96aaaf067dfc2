//! Numeric evaluation of a set of roots, compiled once into a flat tape.

use super::{Arena, ExprId, Node, Symbol};

/// Values for the leaves of an expression.
#[derive(Clone, Copy, Debug, Default)]
pub struct Inputs<'a> {
    pub params: &'a [f64],
    pub q: &'a [f64],
    pub qd: &'a [f64],
    pub qdd: &'a [f64],
    /// First-order states z.
    pub z: &'a [f64],
    /// Inputs u.
    pub u: &'a [f64],
}

#[derive(Clone, Debug)]
enum Op {
    Const(f64),
    Sym(Symbol),
    Add(Vec<u32>),
    Mul(Vec<u32>),
    Pow(u32, u32),
    Func(super::Func, u32),
    Atan2(u32, u32),
    Select(u32, u32, u32),
    Copy(u32),
    Nan,
}

/// Evaluates fixed roots repeatedly: the reachable subgraph is flattened
/// into slots in topological order, so each evaluation is one pass.
#[derive(Clone, Debug)]
pub struct Evaluator {
    ops: Vec<Op>,
    roots: Vec<u32>,
}

impl Evaluator {
    pub fn new(arena: &Arena, roots: &[ExprId]) -> Evaluator {
        let order = arena.reachable(roots);
        let mut slot = std::collections::HashMap::with_capacity(order.len());
        for (i, e) in order.iter().enumerate() {
            slot.insert(*e, i as u32);
        }
        let s = |e: &ExprId| slot[e];
        let ops = order
            .iter()
            .map(|&e| match arena.node(e) {
                Node::Rat(r) => Op::Const(r.to_f64()),
                Node::Float(b) => Op::Const(f64::from_bits(*b)),
                Node::Sym(sym) => Op::Sym(*sym),
                Node::Add(xs) => Op::Add(xs.iter().map(s).collect()),
                Node::Mul(xs) => Op::Mul(xs.iter().map(s).collect()),
                Node::Pow(a, b) => Op::Pow(s(a), s(b)),
                Node::Func(f, a) => Op::Func(*f, s(a)),
                Node::Atan2(a, b) => Op::Atan2(s(a), s(b)),
                Node::Select(c, a, b) => Op::Select(s(c), s(a), s(b)),
                Node::Group(a) => Op::Copy(s(a)),
                Node::Undefined => Op::Nan,
            })
            .collect();
        Evaluator {
            ops,
            roots: roots.iter().map(s).collect(),
        }
    }

    /// Evaluates every root; a missing input reads as NaN.
    pub fn eval(&self, inputs: &Inputs<'_>) -> Vec<f64> {
        let mut v = vec![0.0f64; self.ops.len()];
        let get = |xs: &[f64], i: u32| xs.get(i as usize).copied().unwrap_or(f64::NAN);
        for (i, op) in self.ops.iter().enumerate() {
            v[i] = match op {
                Op::Const(c) => *c,
                Op::Sym(Symbol::Param(j)) => get(inputs.params, *j),
                Op::Sym(Symbol::Coord(j)) => get(inputs.q, *j),
                Op::Sym(Symbol::Speed(j)) => get(inputs.qd, *j),
                Op::Sym(Symbol::Accel(j)) => get(inputs.qdd, *j),
                Op::Sym(Symbol::State(j)) => get(inputs.z, *j),
                Op::Sym(Symbol::Input(j)) => get(inputs.u, *j),
                Op::Add(xs) => xs.iter().map(|&x| v[x as usize]).sum(),
                Op::Mul(xs) => xs.iter().map(|&x| v[x as usize]).product(),
                Op::Pow(a, b) => pow(v[*a as usize], v[*b as usize]),
                Op::Func(f, a) => f.apply(v[*a as usize]),
                Op::Atan2(a, b) => crate::trig::atan2(v[*a as usize], v[*b as usize]),
                Op::Copy(a) => v[*a as usize],
                Op::Select(c, a, b) => {
                    if v[*c as usize] > 0.0 {
                        v[*a as usize]
                    } else {
                        v[*b as usize]
                    }
                }
                Op::Nan => f64::NAN,
            };
        }
        self.roots.iter().map(|&r| v[r as usize]).collect()
    }
}

/// `x^e` with the exact forms the generated code uses: whole powers up to
/// the 64th by multiplication, halves up to ±32 by sqrt, powf beyond (the
/// tape's and the emitters' lowering follows the same bounds).
pub fn pow(x: f64, e: f64) -> f64 {
    if e == e.trunc() && e.abs() <= 64.0 {
        let n = e as i32;
        let p = x.powi(n.abs());
        return if n < 0 { 1.0 / p } else { p };
    }
    if e == 0.5 {
        return x.sqrt();
    }
    if e == -0.5 {
        return 1.0 / x.sqrt();
    }
    if e == e.trunc() {
        // A whole power beyond the multiplied-out range: powf is exact in
        // sign and magnitude there (the halves' branch below would take a
        // square root of a negative base).
        return x.powf(e);
    }
    if (e * 2.0).fract() == 0.0 && (e * 2.0).abs() <= 64.0 {
        // x^(k/2) = sqrt(x)^k
        let n = (e * 2.0) as i32;
        let p = x.sqrt().powi(n.abs());
        return if n < 0 { 1.0 / p } else { p };
    }
    x.powf(e)
}
