//! The exact derivatives: ∂ẋ/∂x and ∂ẋ/∂u of the explicit form, and the
//! implicit form r(x, ẋ, u) = [q̇ − v; M v̇ − f; ż − g] with its Jacobians.
//!
//! Every derivative is symbolic (the DAG's own `diff`), scheduled with M and
//! f so the two share their subexpressions. The mechanical rows are never a
//! symbolic inverse: with q̈ solved by the rhs's LDLᵀ,
//! ∂q̈/∂x_k = M⁻¹ (∂f/∂x_k − (∂M/∂x_k) q̈), one more solve per column with
//! the same factors. Structural zeros stay zero literals from the DAG to the
//! stores, so they cost nothing; the sparse functions store only the
//! structurally nonzero entries, listed in their [`Pattern`].

use super::lower::{Lowerer, Mode};
use super::solve::{self, Factors, is_zero};
use super::{CODE_NON_FINITE, Expr, Function, Input, Kind, Pattern, Stmt};
use crate::expr::{Arena, ExprId, Symbol};

/// The derivatives of the model's equations that the functions need, as DAG
/// nodes (the zero node where structurally zero).
struct Derivatives {
    n: usize,
    nz: usize,
    /// M's upper triangle (i ≤ j), row by row.
    upper: Vec<ExprId>,
    forcing: Vec<ExprId>,
    rates: Vec<ExprId>,
    /// ∂f_i/∂x_k, row-major (n × nx).
    df_dx: Vec<ExprId>,
    /// ∂f_i/∂u_k (n × nu).
    df_du: Vec<ExprId>,
    /// ∂M_ij/∂q_k for i ≤ j, by (upper index, k).
    dm_dq: Vec<ExprId>,
    /// ∂g_m/∂x_k (nz × nx).
    dg_dx: Vec<ExprId>,
    /// ∂g_m/∂u_k (nz × nu).
    dg_du: Vec<ExprId>,
}

impl Derivatives {
    fn new(
        arena: &mut Arena,
        mass_matrix: &[ExprId],
        forcing: &[ExprId],
        rates: &[ExprId],
        nu: usize,
    ) -> Derivatives {
        let n = forcing.len();
        let nz = rates.len();
        let xs: Vec<Symbol> = (0..n as u32)
            .map(Symbol::Coord)
            .chain((0..n as u32).map(Symbol::Speed))
            .chain((0..nz as u32).map(Symbol::State))
            .collect();
        let us: Vec<Symbol> = (0..nu as u32).map(Symbol::Input).collect();
        let mut upper = Vec::new();
        for i in 0..n {
            for j in i..n {
                upper.push(mass_matrix[i * n + j]);
            }
        }
        let mut table = |exprs: &[ExprId], syms: &[Symbol]| -> Vec<ExprId> {
            let mut out = Vec::with_capacity(exprs.len() * syms.len());
            for &e in exprs {
                for &s in syms {
                    out.push(arena.diff(e, s));
                }
            }
            out
        };
        let df_dx = table(forcing, &xs);
        let df_du = table(forcing, &us);
        let dm_dq = table(&upper, &xs[..n]);
        let dg_dx = table(rates, &xs);
        let dg_du = table(rates, &us);
        Derivatives {
            n,
            nz,
            upper,
            forcing: forcing.to_vec(),
            rates: rates.to_vec(),
            df_dx,
            df_du,
            dm_dq,
            dg_dx,
            dg_du,
        }
    }

    fn nx(&self) -> usize {
        2 * self.n + self.nz
    }

    /// Index of M_ij (any order) in `upper`.
    fn upper_index(&self, i: usize, j: usize) -> usize {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        i * self.n - i * (i + 1) / 2 + j
    }
}

/// Leaves of everything scheduled, by the same layout as [`Derivatives`].
struct Values {
    m: Vec<Vec<Expr>>,
    f: Vec<Expr>,
    g: Vec<Expr>,
    df_dx: Vec<Expr>,
    df_du: Vec<Expr>,
    dm_dq: Vec<Expr>,
    dg_dx: Vec<Expr>,
    dg_du: Vec<Expr>,
}

/// Which of the derivative tables a function needs scheduled.
#[derive(Clone, Copy, Default)]
struct Needs {
    m: bool,
    f: bool,
    g: bool,
    dx: bool,
    du: bool,
}

fn schedule(lw: &mut Lowerer<'_>, d: &Derivatives, needs: Needs) -> Values {
    let mut roots: Vec<ExprId> = Vec::new();
    if needs.m {
        roots.extend(&d.upper);
    }
    if needs.f {
        roots.extend(&d.forcing);
    }
    if needs.g {
        roots.extend(&d.rates);
    }
    if needs.dx {
        roots.extend(&d.df_dx);
        roots.extend(&d.dm_dq);
        roots.extend(&d.dg_dx);
    }
    if needs.du {
        roots.extend(&d.df_du);
        roots.extend(&d.dg_du);
    }
    let mut it = lw.values(&roots).into_iter();
    let mut take = |k: usize| -> Vec<Expr> { it.by_ref().take(k).collect() };
    let n = d.n;
    let m = if needs.m {
        let upper = take(d.upper.len());
        (0..n)
            .map(|i| (0..n).map(|j| upper[d.upper_index(i, j)].clone()).collect())
            .collect()
    } else {
        Vec::new()
    };
    let f = if needs.f { take(n) } else { Vec::new() };
    let g = if needs.g { take(d.nz) } else { Vec::new() };
    let (df_dx, dm_dq, dg_dx) = if needs.dx {
        (
            take(d.df_dx.len()),
            take(d.dm_dq.len()),
            take(d.dg_dx.len()),
        )
    } else {
        Default::default()
    };
    let (df_du, dg_du) = if needs.du {
        (take(d.df_du.len()), take(d.dg_du.len()))
    } else {
        Default::default()
    };
    Values {
        m,
        f,
        g,
        df_dx,
        df_du,
        dm_dq,
        dg_dx,
        dg_du,
    }
}

/// Σ ±a·b over the pairs, zeros folded; `None` when nothing is left.
fn signed_products(terms: Vec<(bool, Expr, Expr)>) -> Option<Expr> {
    let mut out: Vec<(bool, Expr)> = Vec::new();
    for (neg, a, b) in terms {
        if is_zero(&a) || is_zero(&b) {
            continue;
        }
        let p = match (&a, &b) {
            (Expr::Lit(x), _) if *x == 1.0 => b,
            (_, Expr::Lit(y)) if *y == 1.0 => a,
            _ => Expr::Mul(vec![a, b]),
        };
        out.push((neg, p));
    }
    finish_sum(out)
}

/// The IR sum of signed terms (zeros already gone), its first term positive
/// when one is.
fn finish_sum(mut out: Vec<(bool, Expr)>) -> Option<Expr> {
    if let Some(k) = out.iter().position(|t| !t.0) {
        let first = out.remove(k);
        out.insert(0, first);
    }
    match out.len() {
        0 => None,
        1 => {
            let (neg, x) = out.pop().expect("one term");
            Some(negate_if(neg, x))
        }
        _ => Some(Expr::Sum(out)),
    }
}

fn negate_if(neg: bool, x: Expr) -> Expr {
    match (neg, x) {
        (false, x) => x,
        (true, Expr::Lit(v)) => Expr::Lit(-v),
        (true, Expr::Neg(x)) => *x,
        (true, x) => Expr::Neg(Box::new(x)),
    }
}

/// `a + Σ ±products` with zeros folded.
fn plus(a: &Expr, products: Vec<(bool, Expr, Expr)>) -> Expr {
    let rest = signed_products(products);
    match (is_zero(a), rest) {
        (_, None) => a.clone(),
        (true, Some(r)) => r,
        (false, Some(Expr::Sum(mut ts))) => {
            ts.insert(0, (false, a.clone()));
            finish_sum(ts).expect("terms")
        }
        (false, Some(Expr::Neg(r))) => {
            finish_sum(vec![(false, a.clone()), (true, *r)]).expect("terms")
        }
        (false, Some(r)) => finish_sum(vec![(false, a.clone()), (false, r)]).expect("terms"),
    }
}

/// Binds a non-leaf to a temporary (the solve's binding).
fn bind(lw: &mut Lowerer<'_>, value: Expr) -> Expr {
    solve::bind(&mut lw.stmts, &mut lw.n_vars, value)
}

/// Factors M with the rhs's LDLᵀ.
fn factor(lw: &mut Lowerer<'_>, m: &[Vec<Expr>]) -> Factors {
    let mut stmts = std::mem::take(&mut lw.stmts);
    let mut n_vars = lw.n_vars;
    let fa = solve::factor(&mut stmts, &mut n_vars, m, &mut |k| lw.recip_const(k));
    lw.stmts = stmts;
    lw.n_vars = n_vars;
    fa
}

fn solve_with(lw: &mut Lowerer<'_>, fa: &mut Factors, b: &[Expr]) -> Vec<Expr> {
    let mut stmts = std::mem::take(&mut lw.stmts);
    let mut n_vars = lw.n_vars;
    let x = fa.solve(&mut stmts, &mut n_vars, b, &mut |k| lw.recip_const(k));
    lw.stmts = stmts;
    lw.n_vars = n_vars;
    x
}

/// Stores `values` (slot = index) and the finiteness check; `pattern` lists
/// the structurally nonzero entries of a `rows × cols` matrix.
fn finish(
    mut lw: Lowerer<'_>,
    kind: Kind,
    values: Vec<Expr>,
    rows: usize,
    cols: usize,
    dense: bool,
) -> Function {
    let mut entries = Vec::new();
    let mut stored = Vec::new();
    for (k, v) in values.into_iter().enumerate() {
        let (i, j) = (k / cols.max(1), k % cols.max(1));
        if !is_zero(&v) {
            entries.push((i as u32, j as u32));
            stored.push((k, v));
        } else if dense {
            stored.push((k, v));
        }
    }
    for (slot, (k, v)) in stored.into_iter().enumerate() {
        let slot = if dense { k } else { slot };
        lw.stmts.push(Stmt::Store {
            slot: slot as u32,
            value: v,
        });
    }
    prune_dead(&mut lw.stmts);
    let n_out = if dense { rows * cols } else { entries.len() };
    if n_out > 0 {
        lw.stmts.push(Stmt::RequireFiniteOutputs {
            code: CODE_NON_FINITE,
        });
    }
    Function {
        kind,
        stmts: lw.stmts,
        n_out,
        n_vars: lw.n_vars,
        pattern: Some(Pattern {
            rows,
            cols,
            entries,
            dense,
        }),
    }
}

/// Drops the temporaries nothing reads (a q̈_j no column needs, a factor of
/// a structurally zero entry), so the generated code has no unused
/// variables. A sin/cos pair of which one half is dead becomes the other's
/// call alone (the kernel gives the same bits either way).
fn prune_dead(stmts: &mut Vec<Stmt>) {
    use std::collections::HashSet;
    let mut used: HashSet<u32> = HashSet::new();
    let mut keep = vec![true; stmts.len()];
    let reads = |e: &Expr, used: &mut HashSet<u32>| {
        e.any(|x| {
            if let Expr::Var(v) = x {
                used.insert(*v);
            }
            false
        });
    };
    for (k, s) in stmts.iter_mut().enumerate().rev() {
        match s {
            Stmt::Let { var, value } => {
                if used.contains(var) {
                    reads(value, &mut used);
                } else {
                    keep[k] = false;
                }
            }
            Stmt::SinCos { sin, cos, arg } => {
                let (us, uc) = (used.contains(sin), used.contains(cos));
                match (us, uc) {
                    (false, false) => keep[k] = false,
                    (true, true) => reads(arg, &mut used),
                    (true, false) | (false, true) => {
                        let (var, f) = if us {
                            (*sin, crate::expr::Func::Sin)
                        } else {
                            (*cos, crate::expr::Func::Cos)
                        };
                        reads(arg, &mut used);
                        let arg = std::mem::replace(arg, Expr::Lit(0.0));
                        *s = Stmt::Let {
                            var,
                            value: Expr::Call(f, Box::new(arg)),
                        };
                    }
                }
            }
            other => {
                for e in other.exprs() {
                    reads(e, &mut used);
                }
            }
        }
    }
    let mut k = 0;
    stmts.retain(|_| {
        k += 1;
        keep[k - 1]
    });
}

/// The five derivative functions, in the order the emitters list them.
pub(super) fn functions(
    arena: &mut Arena,
    consts: &mut super::lower::Consts,
    mass_matrix: &[ExprId],
    forcing: &[ExprId],
    rates: &[ExprId],
    nu: usize,
) -> Vec<Function> {
    let d = Derivatives::new(arena, mass_matrix, forcing, rates, nu);
    let (n, nz, nx) = (d.n, d.nz, d.nx());
    let mut out = Vec::new();

    // ∂ẋ/∂x = [0 I 0; M⁻¹(∂f/∂x − (∂M/∂x) q̈); ∂g/∂x].
    let mut lw = Lowerer::new(arena, consts, Mode::Step);
    let v = schedule(
        &mut lw,
        &d,
        Needs {
            m: true,
            f: true,
            dx: true,
            ..Needs::default()
        },
    );
    let mut fa = factor(&mut lw, &v.m);
    let qdd = solve_with(&mut lw, &mut fa, &v.f);
    let mut j = vec![Expr::Lit(0.0); nx * nx];
    for i in 0..n {
        j[i * nx + n + i] = Expr::Lit(1.0);
    }
    for k in 0..nx {
        let col: Vec<Expr> = (0..n)
            .map(|i| {
                let a = &v.df_dx[i * nx + k];
                if k >= n {
                    return a.clone();
                }
                let prods = (0..n)
                    .map(|jj| {
                        (
                            true,
                            v.dm_dq[d.upper_index(i, jj) * n + k].clone(),
                            qdd[jj].clone(),
                        )
                    })
                    .collect();
                bind(&mut lw, plus(a, prods))
            })
            .collect();
        if col.iter().all(is_zero) {
            continue;
        }
        let x = solve_with(&mut lw, &mut fa, &col);
        for i in 0..n {
            j[(n + i) * nx + k] = x[i].clone();
        }
    }
    for m in 0..nz {
        for k in 0..nx {
            j[(2 * n + m) * nx + k] = v.dg_dx[m * nx + k].clone();
        }
    }
    out.push(finish(lw, Kind::Jacobian, j, nx, nx, true));

    // ∂ẋ/∂u = [0; M⁻¹ ∂f/∂u; ∂g/∂u].
    let mut lw = Lowerer::new(arena, consts, Mode::Step);
    let mut b = vec![Expr::Lit(0.0); nx * nu];
    if nu > 0 {
        let v = schedule(
            &mut lw,
            &d,
            Needs {
                m: true,
                du: true,
                ..Needs::default()
            },
        );
        let mut fa: Option<Factors> = None;
        for k in 0..nu {
            let col: Vec<Expr> = (0..n).map(|i| v.df_du[i * nu + k].clone()).collect();
            if !col.iter().all(is_zero) {
                let fa = fa.get_or_insert_with(|| factor(&mut lw, &v.m));
                let x = solve_with(&mut lw, fa, &col);
                for i in 0..n {
                    b[(n + i) * nu + k] = x[i].clone();
                }
            }
            for m in 0..nz {
                b[(2 * n + m) * nu + k] = v.dg_du[m * nu + k].clone();
            }
        }
    }
    out.push(finish(lw, Kind::InputJacobian, b, nx, nu, true));

    // r = [q̇ − v; M v̇ − f; ż − g], with ẋ = [q̇; v̇; ż] given.
    let rate = |i: usize| Expr::Input(Input::Rate(i as u32));
    let mut lw = Lowerer::new(arena, consts, Mode::Step);
    let v = schedule(
        &mut lw,
        &d,
        Needs {
            m: true,
            f: true,
            g: true,
            ..Needs::default()
        },
    );
    let mut r = Vec::with_capacity(nx);
    for i in 0..n {
        r.push(Expr::Sum(vec![
            (false, rate(i)),
            (true, Expr::Input(Input::Speed(i as u32))),
        ]));
    }
    for i in 0..n {
        let prods = (0..n)
            .map(|jj| (false, v.m[i][jj].clone(), rate(n + jj)))
            .chain([(true, v.f[i].clone(), Expr::Lit(1.0))])
            .collect();
        r.push(plus(&Expr::Lit(0.0), prods));
    }
    for m in 0..nz {
        r.push(plus(
            &rate(2 * n + m),
            vec![(true, v.g[m].clone(), Expr::Lit(1.0))],
        ));
    }
    out.push(finish(lw, Kind::Residual, r, nx, 1, true));

    // ∂r/∂x = [0 −I 0; (∂M/∂q) v̇ − ∂f/∂x; −∂g/∂x].
    let mut lw = Lowerer::new(arena, consts, Mode::Step);
    let v = schedule(
        &mut lw,
        &d,
        Needs {
            dx: true,
            ..Needs::default()
        },
    );
    let mut rx = vec![Expr::Lit(0.0); nx * nx];
    for i in 0..n {
        rx[i * nx + n + i] = Expr::Lit(-1.0);
        for k in 0..nx {
            let mut prods = vec![(true, v.df_dx[i * nx + k].clone(), Expr::Lit(1.0))];
            if k < n {
                prods.extend((0..n).map(|jj| {
                    (
                        false,
                        v.dm_dq[d.upper_index(i, jj) * n + k].clone(),
                        rate(n + jj),
                    )
                }));
            }
            rx[(n + i) * nx + k] = plus(&Expr::Lit(0.0), prods);
        }
    }
    for m in 0..nz {
        for k in 0..nx {
            rx[(2 * n + m) * nx + k] = negate_if(true, v.dg_dx[m * nx + k].clone());
        }
    }
    out.push(finish(lw, Kind::ResidualJacobianX, rx, nx, nx, false));

    // ∂r/∂ẋ = [I 0 0; 0 M 0; 0 0 I].
    let mut lw = Lowerer::new(arena, consts, Mode::Step);
    let v = schedule(
        &mut lw,
        &d,
        Needs {
            m: true,
            ..Needs::default()
        },
    );
    let mut rxd = vec![Expr::Lit(0.0); nx * nx];
    for i in 0..n {
        rxd[i * nx + i] = Expr::Lit(1.0);
        for jj in 0..n {
            rxd[(n + i) * nx + n + jj] = v.m[i][jj].clone();
        }
    }
    for m in 0..nz {
        rxd[(2 * n + m) * nx + 2 * n + m] = Expr::Lit(1.0);
    }
    out.push(finish(lw, Kind::ResidualJacobianXdot, rxd, nx, nx, false));
    out
}
