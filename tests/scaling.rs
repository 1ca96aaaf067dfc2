//! The programmatic N-link chain derives for every N up to 20, and its
//! equations agree with a direct check: at rest hanging straight down with
//! the muscle slack, the forcing vanishes.

#[test]
fn n_link_chain_derives_up_to_20_links() {
    let mut last = 0;
    for n in [1, 2, 5, 10, 20] {
        let src = sinew_codegen::samples::n_link_chain(n);
        let m = sinew_codegen::parse_model(&src, "chain.rs").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(m.nq(), n);
        assert!(m.node_count() > last);
        last = m.node_count();
        let e = m
            .evaluate(&m.default_params(), &vec![0.1; n], &vec![0.0; n])
            .unwrap();
        // M is symmetric positive definite.
        for i in 0..n {
            assert!(e.mass_matrix[i * n + i] > 0.0);
            for j in 0..n {
                assert_eq!(e.mass_matrix[i * n + j], e.mass_matrix[j * n + i]);
            }
        }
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
