//! The solve of M q̈ = f, unrolled for the model's n: an LDLᵀ factorization
//! of the symmetric M (no square roots), forward and back substitution.
//! Entries known to be zero are folded away, so a diagonal M costs one
//! reciprocal and one product per coordinate.

// Matrix code reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::{CODE_SINGULAR, Expr, Input, Stmt};

fn is_zero(e: &Expr) -> bool {
    matches!(e, Expr::Lit(v) if *v == 0.0)
}

fn mul(a: &Expr, b: &Expr) -> Expr {
    match (a, b) {
        _ if is_zero(a) || is_zero(b) => Expr::Lit(0.0),
        (Expr::Lit(x), _) if *x == 1.0 => b.clone(),
        (_, Expr::Lit(y)) if *y == 1.0 => a.clone(),
        _ => Expr::Mul(vec![a.clone(), b.clone()]),
    }
}

/// `a − Σ products`, folding zeros.
fn minus_sum(a: &Expr, products: Vec<Expr>) -> Expr {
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
fn bind(stmts: &mut Vec<Stmt>, n_vars: &mut u32, value: Expr) -> Expr {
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
    let n = f.len();
    let zero = Expr::Lit(0.0);
    // w[i][j] = L_ij d_j, l[i][j] = L_ij, d[j] the pivots, inv_d[j] = 1/d_j
    // made on first use; a constant pivot's reciprocal is a constant from
    // prepare.
    let mut w = vec![vec![zero.clone(); n]; n];
    let mut l = vec![vec![zero.clone(); n]; n];
    let mut d = vec![zero.clone(); n];
    let mut inv_d: Vec<Option<Expr>> = vec![None; n];
    let mut inverse = |stmts: &mut Vec<Stmt>,
                       n_vars: &mut u32,
                       inv_d: &mut Vec<Option<Expr>>,
                       d: &Expr,
                       j: usize|
     -> Expr {
        if let Some(r) = &inv_d[j] {
            return r.clone();
        }
        let r = match d {
            Expr::Lit(v) => Expr::Lit(1.0 / v),
            Expr::Input(Input::Const(k)) => Expr::Input(Input::Const(recip_const(*k))),
            _ => bind(
                stmts,
                n_vars,
                Expr::Div(Box::new(Expr::Lit(1.0)), Box::new(d.clone())),
            ),
        };
        inv_d[j] = Some(r.clone());
        r
    };
    for i in 0..n {
        for j in 0..i {
            let prods = (0..j).map(|k| mul(&w[i][k], &l[j][k])).collect();
            w[i][j] = bind(stmts, n_vars, minus_sum(&m[i][j], prods));
            if !is_zero(&w[i][j]) {
                let r = inverse(stmts, n_vars, &mut inv_d, &d[j], j);
                l[i][j] = bind(stmts, n_vars, mul(&w[i][j], &r));
            }
        }
        let prods: Vec<Expr> = (0..i).map(|k| mul(&w[i][k], &l[i][k])).collect();
        let eliminated = prods.iter().any(|p| !is_zero(p));
        d[i] = bind(stmts, n_vars, minus_sum(&m[i][i], prods));
        match &d[i] {
            // A positive literal pivot needs no check.
            Expr::Lit(v) if *v > 0.0 => {}
            _ => stmts.push(Stmt::RequirePivot {
                value: d[i].clone(),
                scale: eliminated.then(|| m[i][i].clone()),
                code: CODE_SINGULAR,
            }),
        }
    }
    // L z = f, then y = z / d.
    let mut z = vec![zero.clone(); n];
    for i in 0..n {
        let prods = (0..i).map(|k| mul(&l[i][k], &z[k])).collect();
        z[i] = bind(stmts, n_vars, minus_sum(&f[i], prods));
    }
    let mut y = vec![zero.clone(); n];
    for i in 0..n {
        // A reciprocal rather than a division: the pivot is usually ready
        // long before f, so 1/d runs off the critical path.
        y[i] = if is_zero(&z[i]) {
            zero.clone()
        } else {
            let r = inverse(stmts, n_vars, &mut inv_d, &d[i], i);
            mul(&z[i], &r)
        };
    }
    // Lᵀ x = y, from the last row up.
    let mut x = vec![zero; n];
    for i in (0..n).rev() {
        let prods = (i + 1..n).map(|k| mul(&l[k][i], &x[k])).collect();
        x[i] = bind(stmts, n_vars, minus_sum(&y[i], prods));
    }
    x
}
