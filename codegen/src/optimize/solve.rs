//! The solve of M q̈ = f, unrolled for the model's n: an LDLᵀ factorization
//! of the symmetric M (no square roots), forward and back substitution.
//! Entries known to be zero are folded away, so a diagonal M costs one
//! reciprocal and one product per coordinate, and the coordinates are
//! eliminated in a minimum-degree order when that fills in fewer entries
//! than their own order: a branched tree's M (unrelated branches are zero)
//! then factors leaves first with no fill-in at all, as Featherstone's LTDL.

// Matrix code reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::{CODE_SINGULAR, Expr, Input, Stmt};

pub(super) fn is_zero(e: &Expr) -> bool {
    matches!(e, Expr::Lit(v) if *v == 0.0)
}

/// a·b, folding zeros and unit factors.
pub(super) fn mul(a: &Expr, b: &Expr) -> Expr {
    match (a, b) {
        _ if is_zero(a) || is_zero(b) => Expr::Lit(0.0),
        (Expr::Lit(x), _) if *x == 1.0 => b.clone(),
        (_, Expr::Lit(y)) if *y == 1.0 => a.clone(),
        (Expr::Lit(x), _) if *x == -1.0 => Expr::Neg(Box::new(b.clone())),
        (_, Expr::Lit(y)) if *y == -1.0 => Expr::Neg(Box::new(a.clone())),
        _ => Expr::Mul(vec![a.clone(), b.clone()]),
    }
}

/// `a − Σ products`, folding zeros.
pub(super) fn minus_sum(a: &Expr, products: Vec<Expr>) -> Expr {
    let products: Vec<Expr> = products.into_iter().filter(|p| !is_zero(p)).collect();
    if products.is_empty() {
        return a.clone();
    }
    let mut terms = Vec::new();
    if !is_zero(a) {
        terms.push((false, a.clone()));
    }
    terms.extend(products.into_iter().map(|p| (true, p)));
    if terms.len() == 1 {
        let (_, x) = terms.pop().expect("one term");
        return Expr::Neg(Box::new(x));
    }
    Expr::Sum(terms)
}

/// Binds `value` to a fresh temporary unless it is already a leaf.
pub(super) fn bind(stmts: &mut Vec<Stmt>, n_vars: &mut u32, value: Expr) -> Expr {
    match value {
        Expr::Lit(_) | Expr::Var(_) | Expr::Input(_) => value,
        _ => {
            let var = *n_vars;
            *n_vars += 1;
            stmts.push(Stmt::Let { var, value });
            Expr::Var(var)
        }
    }
}

/// 1/d as a leaf: folded for a literal, a constant from prepare for a
/// constant, else one division bound to a temporary.
pub(super) fn reciprocal(
    stmts: &mut Vec<Stmt>,
    n_vars: &mut u32,
    d: &Expr,
    recip_const: &mut dyn FnMut(u32) -> u32,
) -> Expr {
    match d {
        Expr::Lit(v) => Expr::Lit(1.0 / v),
        Expr::Input(Input::Const(k)) => Expr::Input(Input::Const(recip_const(*k))),
        d => bind(
            stmts,
            n_vars,
            Expr::Div(Box::new(Expr::Lit(1.0)), Box::new(d.clone())),
        ),
    }
}

/// The entries L gets when the coordinates are eliminated in `order`.
fn fill(pattern: &[Vec<bool>], order: &[usize]) -> usize {
    let n = pattern.len();
    let mut adj = pattern.to_vec();
    let mut gone = vec![false; n];
    let mut count = 0;
    for &v in order {
        let nb: Vec<usize> = (0..n)
            .filter(|&u| u != v && adj[v][u] && !gone[u])
            .collect();
        count += nb.len();
        for &a in &nb {
            for &b in &nb {
                adj[a][b] = true;
            }
        }
        gone[v] = true;
    }
    count
}

/// Greedy minimum degree: the coordinate with the fewest remaining
/// neighbours next (the later one on ties, so leaves declared after their
/// parents go first).
fn minimum_degree(pattern: &[Vec<bool>]) -> Vec<usize> {
    let n = pattern.len();
    let mut adj = pattern.to_vec();
    let mut gone = vec![false; n];
    let mut order = Vec::with_capacity(n);
    for _ in 0..n {
        let degree = |v: usize, adj: &[Vec<bool>], gone: &[bool]| {
            (0..n).filter(|&u| u != v && adj[v][u] && !gone[u]).count()
        };
        let v = (0..n)
            .filter(|&v| !gone[v])
            .min_by_key(|&v| (degree(v, &adj, &gone), std::cmp::Reverse(v)))
            .expect("a coordinate remains");
        let nb: Vec<usize> = (0..n)
            .filter(|&u| u != v && adj[v][u] && !gone[u])
            .collect();
        for &a in &nb {
            for &b in &nb {
                adj[a][b] = true;
            }
        }
        gone[v] = true;
        order.push(v);
    }
    order
}

/// An LDLᵀ factorization of M as statements already emitted, ready to solve
/// for any number of right-hand sides (the rhs's f, the Jacobian's columns)
/// without factoring again.
pub(super) struct Factors {
    /// The elimination order, when it is not the coordinates' own.
    order: Option<Vec<usize>>,
    /// L's entries (zero literals where structurally zero), in elimination order.
    l: Vec<Vec<Expr>>,
    d: Vec<Expr>,
    /// 1/d_j, made on first use; a constant pivot's reciprocal is a constant
    /// from prepare.
    inv_d: Vec<Option<Expr>>,
}

/// Appends the solve and returns q̈ as leaf expressions. `m` is the full
/// symmetric matrix (only its lower triangle is read); its entries and `f`'s
/// are leaves.
pub(super) fn ldlt(
    stmts: &mut Vec<Stmt>,
    n_vars: &mut u32,
    m: &[Vec<Expr>],
    f: &[Expr],
    recip_const: &mut dyn FnMut(u32) -> u32,
) -> Vec<Expr> {
    let mut factors = factor(stmts, n_vars, m, recip_const);
    factors.solve(stmts, n_vars, f, recip_const)
}

/// Appends the factorization of `m` (entries are leaves; only the lower
/// triangle is read), with a pivot check per coordinate.
pub(super) fn factor(
    stmts: &mut Vec<Stmt>,
    n_vars: &mut u32,
    m: &[Vec<Expr>],
    recip_const: &mut dyn FnMut(u32) -> u32,
) -> Factors {
    let n = m.len();
    let pattern: Vec<Vec<bool>> = (0..n)
        .map(|i| (0..n).map(|j| !is_zero(&m[i][j])).collect())
        .collect();
    let natural: Vec<usize> = (0..n).collect();
    let order = minimum_degree(&pattern);
    if fill(&pattern, &order) >= fill(&pattern, &natural) {
        return factor_in_order(stmts, n_vars, m, None, recip_const);
    }
    let pm: Vec<Vec<Expr>> = order
        .iter()
        .map(|&i| order.iter().map(|&j| m[i][j].clone()).collect())
        .collect();
    factor_in_order(stmts, n_vars, &pm, Some(order), recip_const)
}

impl Factors {
    /// 1/d_j as a leaf, emitted on first use.
    fn inverse(
        &mut self,
        stmts: &mut Vec<Stmt>,
        n_vars: &mut u32,
        j: usize,
        recip_const: &mut dyn FnMut(u32) -> u32,
    ) -> Expr {
        if let Some(r) = &self.inv_d[j] {
            return r.clone();
        }
        let r = reciprocal(stmts, n_vars, &self.d[j], recip_const);
        self.inv_d[j] = Some(r.clone());
        r
    }

    /// Appends the solve of M x = b (`b`'s entries are leaves, zero literals
    /// where structurally zero) and returns x as leaves; zeros stay literal
    /// zeros, so a sparse right-hand side costs only what it touches.
    pub(super) fn solve(
        &mut self,
        stmts: &mut Vec<Stmt>,
        n_vars: &mut u32,
        b: &[Expr],
        recip_const: &mut dyn FnMut(u32) -> u32,
    ) -> Vec<Expr> {
        let n = b.len();
        let b: Vec<Expr> = match &self.order {
            None => b.to_vec(),
            Some(order) => order.iter().map(|&i| b[i].clone()).collect(),
        };
        let zero = Expr::Lit(0.0);
        // L z = b, then y = z / d.
        let mut z = vec![zero.clone(); n];
        for i in 0..n {
            let prods = (0..i).map(|k| mul(&self.l[i][k], &z[k])).collect();
            z[i] = bind(stmts, n_vars, minus_sum(&b[i], prods));
        }
        let mut y = vec![zero.clone(); n];
        for i in 0..n {
            // A reciprocal rather than a division: the pivot is usually ready
            // long before b, so 1/d runs off the critical path.
            y[i] = if is_zero(&z[i]) {
                zero.clone()
            } else {
                let r = self.inverse(stmts, n_vars, i, recip_const);
                mul(&z[i], &r)
            };
        }
        // Lᵀ x = y, from the last row up.
        let mut x = vec![zero; n];
        for i in (0..n).rev() {
            let prods = (i + 1..n).map(|k| mul(&self.l[k][i], &x[k])).collect();
            x[i] = bind(stmts, n_vars, minus_sum(&y[i], prods));
        }
        match &self.order {
            None => x,
            Some(order) => {
                let mut out = vec![Expr::Lit(0.0); n];
                for (k, &i) in order.iter().enumerate() {
                    out[i] = x[k].clone();
                }
                out
            }
        }
    }
}

fn factor_in_order(
    stmts: &mut Vec<Stmt>,
    n_vars: &mut u32,
    m: &[Vec<Expr>],
    order: Option<Vec<usize>>,
    recip_const: &mut dyn FnMut(u32) -> u32,
) -> Factors {
    let n = m.len();
    let zero = Expr::Lit(0.0);
    // w[i][j] = L_ij d_j, l[i][j] = L_ij, d[j] the pivots.
    let mut w = vec![vec![zero.clone(); n]; n];
    let mut fa = Factors {
        order,
        l: vec![vec![zero.clone(); n]; n],
        d: vec![zero.clone(); n],
        inv_d: vec![None; n],
    };
    for i in 0..n {
        for j in 0..i {
            let prods = (0..j).map(|k| mul(&w[i][k], &fa.l[j][k])).collect();
            w[i][j] = bind(stmts, n_vars, minus_sum(&m[i][j], prods));
            if !is_zero(&w[i][j]) {
                let r = fa.inverse(stmts, n_vars, j, recip_const);
                fa.l[i][j] = bind(stmts, n_vars, mul(&w[i][j], &r));
            }
        }
        let prods: Vec<Expr> = (0..i).map(|k| mul(&w[i][k], &fa.l[i][k])).collect();
        let eliminated = prods.iter().any(|p| !is_zero(p));
        fa.d[i] = bind(stmts, n_vars, minus_sum(&m[i][i], prods));
        match &fa.d[i] {
            // A positive literal pivot needs no check.
            Expr::Lit(v) if *v > 0.0 => {}
            _ => stmts.push(Stmt::RequirePivot {
                value: fa.d[i].clone(),
                scale: eliminated.then(|| m[i][i].clone()),
                code: CODE_SINGULAR,
            }),
        }
    }
    fa
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree_pattern() -> Vec<Vec<bool>> {
        // 0 — 1 — {2 — 3, 4 — 5}: a trunk with two branches of two.
        let parent = [None, Some(0), Some(1), Some(2), Some(1), Some(4)];
        let anc = |mut j: usize, i: usize| loop {
            if j == i {
                return true;
            }
            match parent[j] {
                Some(p) => j = p,
                None => return false,
            }
        };
        (0..6)
            .map(|i| (0..6).map(|j| anc(i, j) || anc(j, i)).collect())
            .collect()
    }

    #[test]
    fn a_tree_factors_leaves_first_without_fill_in() {
        let p = tree_pattern();
        let nonzeros_below = (0..6).map(|i| (0..i).filter(|&j| p[i][j]).count()).sum();
        let md = minimum_degree(&p);
        assert_eq!(fill(&p, &md), nonzeros_below);
        assert!(fill(&p, &[0, 1, 2, 3, 4, 5]) > nonzeros_below);
    }

    #[test]
    fn a_dense_matrix_keeps_its_own_order() {
        let p = vec![vec![true; 4]; 4];
        let natural = [0, 1, 2, 3];
        assert_eq!(fill(&p, &minimum_degree(&p)), fill(&p, &natural));
    }
}
