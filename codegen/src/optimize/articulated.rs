//! The solve of M q̈ = f for a kinematic tree in O(n), without forming M:
//! the articulated-body algorithm (Featherstone), unrolled like the LDLᵀ.
//!
//! For a tree, M = Σ_b J_bᵀ I_b J_b and f = τ + Σ_j S_jᵀ W_j, where I_b are
//! 6×6 symmetric blocks and the columns S_j of J_b are the twists of the
//! joints between body b and the root. Eliminating the joints leaves first
//! turns each subtree into one "articulated" block (a rank-one downdate per
//! joint), and q̈ follows root first. It is the LDLᵀ of M taken leaves first
//! with every L column kept implicitly in block form: O(n) work where the
//! factorization of a chain's dense M is O(n³), and M's O(n²) entries are
//! never needed. The pivots D_j are checked like the LDLᵀ's.

// Matrix code reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::solve::{bind, is_zero, minus_sum, mul, reciprocal};
use super::{CODE_SINGULAR, Expr, Stmt};
use crate::mechanics::tree::Articulated;

/// The tree with the program's leaves for its values.
pub(super) type Blocks = Articulated<Expr>;

type Sym6 = [[Expr; 6]; 6];

fn zero() -> Expr {
    Expr::Lit(0.0)
}

fn zeros6() -> [Expr; 6] {
    std::array::from_fn(|_| zero())
}

fn zeros66() -> Sym6 {
    std::array::from_fn(|_| zeros6())
}

/// Σ ±terms, folding zeros; `true` subtracts.
fn sum(terms: Vec<(bool, Expr)>) -> Expr {
    let mut terms: Vec<(bool, Expr)> = terms.into_iter().filter(|(_, t)| !is_zero(t)).collect();
    match terms.len() {
        0 => zero(),
        1 => {
            let (neg, t) = terms.pop().expect("one term");
            if neg { Expr::Neg(Box::new(t)) } else { t }
        }
        _ => {
            // The first term positive when any is, as `Expr::Sum` expects.
            if let Some(i) = terms.iter().position(|(neg, _)| !neg) {
                terms.swap(0, i);
            }
            Expr::Sum(terms)
        }
    }
}

fn dot(a: &[Expr; 6], b: &[Expr; 6]) -> Expr {
    sum((0..6).map(|k| (false, mul(&a[k], &b[k]))).collect())
}

/// The rigid block of (m, h, J): [[J, [h]×], [[h]×ᵀ, m 1]].
fn rigid(x: &[Expr; 10]) -> Sym6 {
    let mut b = zeros66();
    let [m, h0, h1, h2, j00, j01, j02, j11, j12, j22] = x.clone();
    let j = [[&j00, &j01, &j02], [&j01, &j11, &j12], [&j02, &j12, &j22]];
    for r in 0..3 {
        for c in 0..3 {
            b[r][c] = j[r][c].clone();
        }
        b[3 + r][3 + r] = m.clone();
    }
    let neg = |e: &Expr| {
        if is_zero(e) {
            zero()
        } else {
            Expr::Neg(Box::new(e.clone()))
        }
    };
    // [h]× = [[0, −h₂, h₁], [h₂, 0, −h₀], [−h₁, h₀, 0]] in the upper right.
    let hx = [
        [zero(), neg(&h2), h1.clone()],
        [h2.clone(), zero(), neg(&h0)],
        [neg(&h1), h0.clone(), zero()],
    ];
    for r in 0..3 {
        for c in 0..3 {
            b[r][3 + c] = hx[r][c].clone();
            b[3 + c][r] = hx[r][c].clone();
        }
    }
    b
}

/// Appends the solve and returns q̈ as leaves.
pub(super) fn solve(
    stmts: &mut Vec<Stmt>,
    n_vars: &mut u32,
    t: &Blocks,
    recip_const: &mut dyn FnMut(u32) -> u32,
) -> Vec<Expr> {
    let n = t.parent.len();
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
    for &j in &t.order {
        if let Some(p) = t.parent[j] {
            children[p].push(j);
        }
    }
    let leaf = |stmts: &mut Vec<Stmt>, n_vars: &mut u32, e: Expr| bind(stmts, n_vars, e);
    // What each joint passes to its parent: its articulated block after the
    // downdate, and its bias wrench.
    let mut passed_block: Vec<Option<Sym6>> = vec![None; n];
    let mut passed_bias: Vec<Option<[Expr; 6]>> = vec![None; n];
    let mut u_of: Vec<[Expr; 6]> = vec![zeros6(); n];
    let mut inv_d: Vec<Expr> = vec![zero(); n];
    let mut rest: Vec<Expr> = vec![zero(); n];
    for &j in t.order.iter().rev() {
        // I^A_j = I_j + Σ children's blocks; p^A_j = −W_j + Σ children's biases.
        let own = rigid(&t.inertia[j]);
        let mut ia = zeros66();
        for r in 0..6 {
            for c in r..6 {
                let mut terms = vec![(false, own[r][c].clone())];
                for &ch in &children[j] {
                    let b = passed_block[ch].as_ref().expect("children come first");
                    terms.push((false, b[r][c].clone()));
                }
                ia[r][c] = leaf(stmts, n_vars, sum(terms));
            }
        }
        for r in 0..6 {
            for c in 0..r {
                ia[r][c] = ia[c][r].clone();
            }
        }
        let mut pa = zeros6();
        for r in 0..6 {
            let mut terms = vec![(true, t.wrench[j][r].clone())];
            for &ch in &children[j] {
                let b = passed_bias[ch].as_ref().expect("children come first");
                terms.push((false, b[r].clone()));
            }
            pa[r] = leaf(stmts, n_vars, sum(terms));
        }
        let s = &t.twist[j];
        // U = I^A S, D = Sᵀ U, u = τ − Sᵀ p^A.
        let mut u = zeros6();
        for r in 0..6 {
            let terms = (0..6).map(|c| (false, mul(&ia[r][c], &s[c]))).collect();
            u[r] = leaf(stmts, n_vars, sum(terms));
        }
        let d = leaf(stmts, n_vars, dot(s, &u));
        match &d {
            Expr::Lit(v) if *v > 0.0 => {}
            _ => stmts.push(Stmt::RequirePivot {
                value: d.clone(),
                scale: None,
                code: CODE_SINGULAR,
            }),
        }
        inv_d[j] = reciprocal(stmts, n_vars, &d, recip_const);
        let sp = dot(s, &pa);
        rest[j] = leaf(stmts, n_vars, minus_sum(&t.tau[j], vec![sp]));
        if t.parent[j].is_some() {
            // Ū = U / D; the parent sees I^A − Ū Uᵀ and p^A + Ū u.
            let ubar: Vec<Expr> = (0..6)
                .map(|r| {
                    let v = mul(&u[r], &inv_d[j]);
                    leaf(stmts, n_vars, v)
                })
                .collect();
            let mut block = zeros66();
            for r in 0..6 {
                for c in r..6 {
                    let v = minus_sum(&ia[r][c], vec![mul(&ubar[r], &u[c])]);
                    block[r][c] = leaf(stmts, n_vars, v);
                }
            }
            for r in 0..6 {
                for c in 0..r {
                    block[r][c] = block[c][r].clone();
                }
            }
            let mut bias = zeros6();
            for r in 0..6 {
                let v = sum(vec![
                    (false, pa[r].clone()),
                    (false, mul(&ubar[r], &rest[j])),
                ]);
                bias[r] = leaf(stmts, n_vars, v);
            }
            passed_block[j] = Some(block);
            passed_bias[j] = Some(bias);
        }
        u_of[j] = u;
    }
    // Root first: q̈_j = (u_j − Uᵀ a_parent) / D_j, a_j = a_parent + S_j q̈_j.
    let mut acc: Vec<[Expr; 6]> = vec![zeros6(); n];
    let mut qdd = vec![zero(); n];
    for &j in &t.order {
        let a_p: [Expr; 6] = match t.parent[j] {
            Some(p) => acc[p].clone(),
            None => zeros6(),
        };
        let ua = dot(&u_of[j], &a_p);
        let num = leaf(stmts, n_vars, minus_sum(&rest[j], vec![ua]));
        qdd[j] = leaf(stmts, n_vars, mul(&num, &inv_d[j]));
        if !children[j].is_empty() {
            for r in 0..6 {
                let v = sum(vec![
                    (false, a_p[r].clone()),
                    (false, mul(&t.twist[j][r], &qdd[j])),
                ]);
                acc[j][r] = leaf(stmts, n_vars, v);
            }
        }
    }
    qdd
}

/// Drops the temporaries nothing reads: the solve binds every entry of its
/// blocks, and the zeros of a twist (a planar joint's) leave some unread.
pub(super) fn drop_unused(stmts: &mut Vec<Stmt>) {
    let mut used = std::collections::HashSet::new();
    let mut keep = vec![true; stmts.len()];
    for (i, s) in stmts.iter().enumerate().rev() {
        if let Stmt::Let { var, .. } = s
            && !used.contains(var)
        {
            keep[i] = false;
            continue;
        }
        used.extend(s.vars_read());
    }
    let mut k = keep.into_iter();
    stmts.retain(|_| k.next().expect("one flag per statement"));
}
