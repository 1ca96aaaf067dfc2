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
