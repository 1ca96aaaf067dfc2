//! The programmatic N-link chain derives for every N up to 20, with
//! q̇ᵀ M q̇ = 2T and M positive definite; one link matches the pendulum
//! formula; the recursive chains stay within their operation bounds.

#[test]
fn n_link_chain_derives_up_to_20_links() {
    let mut last = 0;
    for n in [1, 2, 5, 10, 20] {
        let src = sinew_codegen::samples::n_link_chain(n);
        let m = sinew_codegen::parse_model(&src, "chain.rs").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(m.nq(), n);
        assert!(m.node_count() > last);
        last = m.node_count();
        // 2T = q̇ᵀ M q̇ at a generic state: T is summed from the bodies'
        // velocities, M from composite inertias (or Lagrange's second
        // derivatives), so the two are independent computations; and M is
        // positive definite (its Cholesky factorization succeeds).
        let q: Vec<f64> = (0..n).map(|i| 0.3 + 0.17 * i as f64).collect();
        let qd: Vec<f64> = (0..n).map(|i| 0.5 - 0.11 * i as f64).collect();
        let e = m.evaluate(&m.default_params(), &q, &qd).unwrap();
        let mm = nalgebra::DMatrix::from_row_slice(n, n, &e.mass_matrix);
        let v = nalgebra::DVector::from_column_slice(&qd);
        let quad = (v.transpose() * &mm * &v)[(0, 0)];
        let t2 = 2.0 * e.kinetic_energy;
        assert!(
            (quad - t2).abs() <= 1e-12 * t2.abs().max(1.0),
            "N = {n}: {quad} vs 2T = {t2}"
        );
        assert!(
            mm.cholesky().is_some(),
            "N = {n}: M is not positive definite"
        );
    }
}

#[test]
fn single_link_matches_the_pendulum_formula() {
    // One link: M = m l²/4 + I, f = −m g (l/2) cos q − k (L − L0) ∂L/∂q.
    let m =
        sinew_codegen::parse_model(&sinew_codegen::samples::n_link_chain(1), "chain.rs").unwrap();
    let q: f64 = 0.7;
    let e = m.evaluate(&m.default_params(), &[q], &[0.3]).unwrap();
    assert!((e.mass_matrix[0] - (0.25 + 0.08)).abs() < 1e-14);
    let (px, py) = (q.cos(), q.sin());
    let (dx, dy) = (px - 0.5, py - 0.5);
    let l = (dx * dx + dy * dy).sqrt();
    let dl = (dx * -q.sin() + dy * q.cos()) / l;
    let f = -9.81 * 0.5 * q.cos() - 100.0 * (l - 1.0) * dl;
    assert!(
        (e.forcing[0] - f).abs() < 1e-12 * f.abs().max(1.0),
        "{} vs {f}",
        e.forcing[0]
    );
}

/// rhs operations of a sample chain (it must take the recursive path).
fn rhs_ops(src: &str) -> usize {
    use sinew_codegen::optimize::{Kind, Program};
    let m = sinew_codegen::parse_model(src, "chain.rs").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(m.formulation, sinew_codegen::Formulation::Recursive);
    Program::build(&m).function(Kind::Rhs).op_counts().total()
}

#[test]
fn recursive_chains_stay_within_their_operation_bounds() {
    // Lagrange's method gives 33,861 rhs operations at N = 12 and 200,075
    // at N = 20 for the planar chain, 77,406 for the 3-D one at N = 12
    // (`cargo bench -p sinew-codegen --bench derive -- derive/`).
    use sinew_codegen::samples::{n_link_chain, spatial_chain};
    let planar12 = rhs_ops(&n_link_chain(12));
    let planar20 = rhs_ops(&n_link_chain(20));
    let spatial12 = rhs_ops(&spatial_chain(12));
    assert!(planar12 <= 4_000, "planar N = 12: {planar12}");
    assert!(planar20 <= 8_000, "planar N = 20: {planar20}");
    assert!(spatial12 <= 8_000, "3-D N = 12: {spatial12}");
    // The dense LDLᵀ is cubic; the derivation itself is at most quadratic.
    let planar10 = rhs_ops(&n_link_chain(10));
    assert!(
        planar20 < 8 * planar10,
        "N = 10: {planar10}, N = 20: {planar20}"
    );
}

/// Big models stay small in generated code: the 20-link planar and 3-D
/// chains and a 30-coordinate chain (the derivatives are left out by
/// `Derivatives::Auto` there). The bounds are about 30 % above what they
/// measure (174, 446 and 354 kB); the README's "Big models" gives their
/// compile times.
#[test]
fn big_models_have_bounded_generated_code() {
    use sinew_codegen::optimize::{DerivativeStatus, Program};
    // (model, bound on the C's bytes, bound on the arena's peak heap):
    // about 30 % over what they measured when set (README, "Big models").
    for (name, src, bound, arena_bound) in [
        (
            "planar 20",
            sinew_codegen::samples::n_link_chain(20),
            230_000,
            1_300_000,
        ),
        (
            "spatial 20",
            sinew_codegen::samples::spatial_chain(20),
            580_000,
            5_000_000,
        ),
        (
            "planar 30",
            sinew_codegen::samples::n_link_chain(30),
            460_000,
            2_300_000,
        ),
    ] {
        let m = sinew_codegen::parse_model(&src, "chain.rs").unwrap();
        let p = Program::build(&m);
        assert!(
            matches!(p.derivatives, DerivativeStatus::OverBudget { .. }),
            "{name}: {:?}",
            p.derivatives
        );
        let (h, c) = sinew_codegen::emit::c::emit(&p);
        let size = h.len() + c.len();
        println!(
            "{name}: {} nodes, arena {} bytes, generated C {size} bytes",
            p.nodes, p.arena_bytes
        );
        assert!(size <= bound, "{name}: {size} bytes of C, over {bound}");
        assert!(
            p.arena_bytes >= p.nodes * 16 && p.arena_bytes <= arena_bound,
            "{name}: arena {} bytes for {} nodes, bound {arena_bound}",
            p.arena_bytes,
            p.nodes
        );
    }
}
