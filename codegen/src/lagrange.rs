//! Lagrange's method: M(q) q̈ = f(q, q̇) from L = T − V and generalized forces,
//! in SymPy's `LagrangesMethod` convention (`mass_matrix · q̈ = forcing`).
//!
//! With p_i = ∂L/∂q̇_i, the equations d/dt p_i − ∂L/∂q_i = Q_i split into
//! M_ij = ∂p_i/∂q̇_j and f_i = Q_i + ∂L/∂q_i − Σ_j (∂p_i/∂q_j) q̇_j.
//! Nothing is solved symbolically: M and f stay separate.

use crate::expr::{Arena, ExprId, Symbol};

/// The mass matrix (row-major, n×n, symmetric) and the forcing vector.
pub struct Equations {
    pub mass_matrix: Vec<ExprId>,
    pub forcing: Vec<ExprId>,
}

pub fn lagranges_equations(
    a: &mut Arena,
    lagrangian: ExprId,
    generalized_forces: &[ExprId],
) -> Equations {
    let n = generalized_forces.len();
    let z = a.zero();
    let mut m = vec![z; n * n];
    let mut f = vec![z; n];
    for i in 0..n {
        let p = a.diff(lagrangian, Symbol::Speed(i as u32));
        for j in i..n {
            let mij = a.diff(p, Symbol::Speed(j as u32));
            m[i * n + j] = mij;
            // ∂²L/∂q̇_i∂q̇_j = ∂²L/∂q̇_j∂q̇_i: the matrix is symmetric by construction.
            m[j * n + i] = mij;
        }
        let mut terms = vec![
            generalized_forces[i],
            a.diff(lagrangian, Symbol::Coord(i as u32)),
        ];
        for j in 0..n {
            let dpq = a.diff(p, Symbol::Coord(j as u32));
            if !a.is_zero(dpq) {
                let qd = a.sym(Symbol::Speed(j as u32));
                let t = a.mul2(dpq, qd);
                terms.push(a.neg(t));
            }
        }
        f[i] = a.add(&terms);
    }
    Equations {
        mass_matrix: m,
        forcing: f,
    }
}

/// Rewrites a kinetic energy as ½ q̇ᵀ M q̇ + bᵀ q̇ + T₀ with
/// M_ij = ∂²T/∂q̇_i∂q̇_j, b = ∂T/∂q̇ at q̇ = 0 and T₀ = T at q̇ = 0.
///
/// Velocities are linear in q̇, so T is quadratic in q̇ and the rewrite is
/// exact; it matters because M comes out of the canonical forms simplified
/// (sin² + cos² collected), while T as built from v·v is a sum of squares of
/// sums. Every derivative Lagrange's method takes is then of the short form.
/// Returns T unchanged if it is not quadratic in q̇.
pub fn quadratic_form(a: &mut Arena, t: ExprId, n: usize) -> ExprId {
    let zero = a.zero();
    let speeds_to_zero: std::collections::HashMap<Symbol, ExprId> =
        (0..n as u32).map(|i| (Symbol::Speed(i), zero)).collect();
    let mut terms = Vec::new();
    let half = a.rational(crate::expr::Rational::HALF);
    for i in 0..n {
        let si = Symbol::Speed(i as u32);
        let p = a.diff(t, si);
        for j in i..n {
            let mij = a.diff(p, Symbol::Speed(j as u32));
            if (0..n as u32).any(|k| a.may_contain(mij, Symbol::Speed(k))) {
                return t;
            }
            let (qi, qj) = (a.sym(si), a.sym(Symbol::Speed(j as u32)));
            // Off-diagonal pairs appear twice in ½ q̇ᵀ M q̇.
            let c = if i == j { half } else { a.one() };
            terms.push(a.mul(&[c, mij, qi, qj]));
        }
        let b = a.substitute(p, &speeds_to_zero);
        let qi = a.sym(si);
        terms.push(a.mul2(b, qi));
    }
    terms.push(a.substitute(t, &speeds_to_zero));
    a.add(&terms)
}
