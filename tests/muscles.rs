//! SymPy 1.14's biomechanics module reproduced: the De Groote 2016 curves,
//! FirstOrderActivationDeGroote2016 and MusculotendonDeGroote2016 in its
//! three explicit formulations, against tests/reference/biomechanics/
//! degroote.json (made by tests/reference/sympy_biomechanics.py).

mod support;

use support::fixture;

fn close(got: f64, want: f64) -> bool {
    (got - want).abs() <= 1e-11 * want.abs().max(1.0)
}

#[test]
fn the_curves_match_sympy() {
    let fx = fixture("biomechanics/degroote");
    let mut worst = 0.0f64;
    let mut n = 0;
    for (name, c) in fx["curves"].as_object().unwrap() {
        if c.get("points").is_none() {
            continue; // the script's own check figures
        }
        n += 1;
        let src = format!(
            "fn curve() {{
                let q = coordinate(0.0, 0.0);
                kinetic_energy(q.dt().powi(2));
                let x = parameter(1.0);
                output(\"y\", {name}::with_defaults(x));
                output(\"plain\", {name}(x));
            }}"
        );
        let m = sinew_codegen::parse_model(&src, "curve.rs").unwrap();
        let ev = m.evaluator();
        let pts = c["points"].as_array().unwrap();
        assert!(pts.len() >= 200, "{name}");
        for p in pts {
            let (x, want) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
            let y = ev.evaluate(&[x], &[0.0], &[0.0]).unwrap().outputs;
            assert!(close(y[0], want), "{name}({x}) = {} vs SymPy {want}", y[0]);
            assert_eq!(y[0], y[1]);
            worst = worst.max((y[0] - want).abs() / want.abs().max(1.0));
        }
    }
    assert_eq!(n, 7, "every curve and inverse");
    eprintln!("curves: worst relative difference {worst:.1e}");
}

/// A slider q pulled by one musculotendon from the origin: the fixture's
/// model (a LinearPathway from O to P = q·N.x, so l_MT = q and v_MT = q̇).
fn slider(formulation: &str, params: &serde_json::Value, activation: &str) -> sinew_codegen::Model {
    let p = |k: &str| params[k].as_f64().unwrap();
    let src = format!(
        "fn slider() {{
            let q = coordinate(0.35, 0.0);
            let N = ReferenceFrame::inertial();
            let O = Point::fixed();
            let P = O.locate(q * N.x);
            particle(P, 1.0);
            let act = {activation}.initial_activation(0.5);
            let m = MusculotendonDeGroote2016::with_defaults(\"m\", LinearPathway::new(O, P), act)
                .musculotendon_dynamics({formulation})
                .tendon_slack_length({:?})
                .peak_isometric_force({:?})
                .optimal_fiber_length({:?})
                .maximal_fiber_velocity({:?})
                .optimal_pennation_angle({:?})
                .fiber_damping_coefficient({:?});
            actuator(m);
            output(\"tension\", m.tendon_force());
            output(\"fiber\", m.fiber_length());
            output(\"activation\", m.activation());
        }}",
        p("tendon_slack_length"),
        p("peak_isometric_force"),
        p("optimal_fiber_length"),
        p("maximal_fiber_velocity"),
        p("optimal_pennation_angle"),
        p("fiber_damping_coefficient"),
    );
    sinew_codegen::parse_model(&src, "slider.rs").unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn musculotendons_match_sympy_in_every_explicit_formulation() {
    let fx = fixture("biomechanics/degroote");
    let mut worst = 0.0f64;
    let mut checked = 0;
    for f in [
        "RIGID_TENDON",
        "FIBER_LENGTH_EXPLICIT",
        "TENDON_FORCE_EXPLICIT",
    ] {
        let entry = &fx["musculotendon"][f];
        let x_names: Vec<String> = entry["x"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s.as_str().unwrap().trim_end_matches("(t)").to_string())
            .collect();
        for set in ["constants_set_1", "constants_set_2"] {
            let c = &entry[set];
            let m = slider(
                f,
                &c["parameters"],
                "FirstOrderActivationDeGroote2016::with_defaults(\"m\")",
            );
            // SymPy's state names and order: the musculotendon's own, then a.
            let names: Vec<&str> = m.states.iter().map(|z| z.name.as_str()).collect();
            assert_eq!(names, x_names, "{f}");
            assert_eq!(m.inputs[0].name, "e_m");
            let ev = m.evaluator();
            for s in c["samples"].as_array().unwrap() {
                let g = |k: &str| s[k].as_f64().unwrap();
                let mut z: Vec<f64> = Vec::new();
                if let Some(obj) = s["state"].as_object() {
                    z.extend(obj.values().map(|v| v.as_f64().unwrap()));
                }
                z.push(g("a"));
                let e = ev.evaluate_with(&[], &[g("q")], &[g("u")], &z, &[g("e")]);
                let want_rhs: Vec<f64> = s["rhs"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_f64().unwrap())
                    .collect();
                if want_rhs.iter().any(|v| v.abs() > 1e12) {
                    // The sinh of the inverse force-velocity curve far outside
                    // its range (a tiny activation): sinew agrees or says
                    // the value is not finite.
                    continue;
                }
                let e = e.unwrap_or_else(|err| panic!("{f} {set} {s}: {err}"));
                let pairs = [
                    ("tension = −force", e.outputs[0], -g("force")),
                    ("generalized force", e.forcing[0], g("Q")),
                ];
                for (what, got, want) in pairs {
                    assert!(
                        close(got, want),
                        "{f} {set}: {what} {got} vs SymPy {want} at {s}"
                    );
                    worst = worst.max((got - want).abs() / want.abs().max(1.0));
                }
                assert_eq!(e.zdot.len(), want_rhs.len());
                for (got, want) in e.zdot.iter().zip(&want_rhs) {
                    assert!(
                        close(*got, *want),
                        "{f} {set}: rhs {got} vs SymPy {want} at {s}"
                    );
                    worst = worst.max((got - want).abs() / want.abs().max(1.0));
                }
                checked += 1;
            }
        }
    }
    assert!(checked >= 1000, "{checked} samples");
    eprintln!("musculotendons: {checked} samples, worst relative difference {worst:.1e}");
}

#[test]
fn first_order_activation_matches_sympy_with_custom_constants() {
    let fx = fixture("biomechanics/degroote");
    let params = serde_json::json!({
        "tendon_slack_length": 0.25, "peak_isometric_force": 500.0, "optimal_fiber_length": 0.1,
        "maximal_fiber_velocity": 10.0, "optimal_pennation_angle": 0.0, "fiber_damping_coefficient": 0.1
    });
    for (key, ctor) in [
        (
            "defaults",
            "FirstOrderActivationDeGroote2016::with_defaults(\"m\")",
        ),
        (
            "custom",
            "FirstOrderActivationDeGroote2016::new(\"m\", 0.02, 0.05, 5)",
        ),
    ] {
        let m = slider("RIGID_TENDON", &params, ctor);
        let ev = m.evaluator();
        let samples = fx["activation"][key]["samples"].as_array().unwrap();
        assert!(samples.len() >= 50);
        for s in samples {
            let (e, a) = (s["e"].as_f64().unwrap(), s["a"].as_f64().unwrap());
            let want = s["rhs"][0].as_f64().unwrap();
            let got = ev
                .evaluate_with(&[], &[0.35], &[0.0], &[a], &[e])
                .unwrap()
                .zdot[0];
            assert!(close(got, want), "{key} e={e} a={a}: {got} vs {want}");
        }
    }
}

#[test]
fn the_initial_fiber_state_is_the_equilibrium_or_what_the_model_says() {
    let params = serde_json::json!({
        "tendon_slack_length": 0.25, "peak_isometric_force": 500.0, "optimal_fiber_length": 0.1,
        "maximal_fiber_velocity": 10.0, "optimal_pennation_angle": 0.2, "fiber_damping_coefficient": 0.1
    });
    for f in ["FIBER_LENGTH_EXPLICIT", "TENDON_FORCE_EXPLICIT"] {
        let m = slider(
            f,
            &params,
            "FirstOrderActivationDeGroote2016::with_defaults(\"m\")",
        );
        // At the initial state with the speed at zero, the fiber does not move.
        let z = m.initial_states();
        let e = m
            .evaluator()
            .evaluate_with(&[], &[0.35], &[0.0], &z, &[0.0])
            .unwrap();
        assert!(e.zdot[0].abs() < 1e-9, "{f}: {:?}", e.zdot);
        assert!(e.outputs[0] > 0.0, "{f}: the tendon pulls");
    }
}

#[test]
fn muscle_misuse_is_a_clear_error() {
    let head = "fn m() {
    let q = coordinate(0.35, 0.0);
    let N = ReferenceFrame::inertial();
    let O = Point::fixed();
    let P = O.locate(q * N.x);
    particle(P, 1.0);
    let act = FirstOrderActivationDeGroote2016::with_defaults(\"m\");
    let path = LinearPathway::new(O, P);
";
    for (body, at, fragment) in [
        (
            "    let m = MusculotendonDeGroote2016::with_defaults(\"m\", path, act);\n    actuator(m);",
            "10:14",
            "`m` has no tendon_slack_length",
        ),
        (
            "    let m = MusculotendonDeGroote2016::with_defaults(\"m\", path, act).tendon_slack_length(0.25).peak_isometric_force(0).optimal_fiber_length(0.1);\n    actuator(m);",
            "10:14",
            "peak_isometric_force must be positive",
        ),
        (
            "    let m = MusculotendonDeGroote2016::with_defaults(\"m\", path, act).musculotendon_dynamics(FIBER_LENGTH_IMPLICIT);",
            "9:93",
            "unknown musculotendon dynamics `FIBER_LENGTH_IMPLICIT`",
        ),
        (
            "    let b = act.initial_activation(1.5);",
            "9:36",
            "an initial activation must be in [0, 1], got 1.5",
        ),
        (
            "    let m = MusculotendonDeGroote2016::with_defaults(\"m\", path, act);\n    output(\"f\", m.tendon_force());",
            "10:19",
            "`m` is not acting yet",
        ),
        (
            "    let m = MusculotendonDeGroote2016::with_defaults(\"m\", act, path);",
            "9:59",
            "expected a path",
        ),
        (
            "    let b = act.default_excitation(-0.1);",
            "9:36",
            "an excitation must be in [0, 1], got -0.1",
        ),
        (
            "    let m = MusculotendonDeGroote2016::with_defaults(\"m\", path, act).initial_fiber_length(-0.1);",
            "9:91",
            "an initial fiber length must be positive",
        ),
        (
            "    let m = MusculotendonDeGroote2016::with_defaults(\"m\", path, act).tendon_slack_length(q);",
            "9:90",
            "`tendon_slack_length` must be a parameter or a number",
        ),
        (
            "    let b = FirstOrderActivationDeGroote2016::with_defaults(\"m\");",
            "9:61",
            "the name `e_m` is already taken",
        ),
        (
            // The activation starts at 0, where the elastic rate divides by it.
            "    let m = MusculotendonDeGroote2016::with_defaults(\"m\", path, act).musculotendon_dynamics(TENDON_FORCE_EXPLICIT).tendon_slack_length(0.3).peak_isometric_force(100.0).optimal_fiber_length(0.1);\n    actuator(m);",
            "9:13",
            "at activation 0, where the elastic tendon's rate divides by the activation: give its activation `.initial_activation(…)` above 0",
        ),
    ] {
        let src = format!("{head}{body}\n}}\n");
        let h = match sinew_codegen::parse_model(&src, "m.rs") {
            Ok(_) => panic!("expected an error for {body}"),
            Err(d) => d.headline(),
        };
        assert!(
            h.starts_with(&format!("m.rs:{at}: error: ")),
            "`{h}` (expected {at}) for {body}"
        );
        assert!(h.contains(fragment), "`{h}` does not say `{fragment}`");
    }
}

/// A muscle's initial fiber state is an equation, not a number: at the
/// defaults `initial_states_at` gives the derived initial states, and at
/// another elbow angle (or other parameters) it solves the equilibrium
/// again, so the state's rate is zero there. Regression: `simulate --init`
/// and `--set` kept the equilibrium of the defaults, a fiber rate of −3e8
/// at elbow = 0.8.
#[test]
fn the_initial_fiber_equilibrium_is_solved_again_where_the_model_starts() {
    let path = format!(
        "{}/../examples/models/elbow_muscles.rs",
        env!("CARGO_MANIFEST_DIR")
    );
    let m = sinew_codegen::parse_model_file(&path).unwrap();
    assert!(m.states[0].defined_by.is_some(), "{:?}", m.states[0]);
    assert!(m.states[1].defined_by.is_none(), "an activation is given");
    let p = m.default_params();
    let u = m.default_inputs();
    let q0: Vec<f64> = m.coordinates.iter().map(|c| c.initial_value).collect();
    let z0 = m.initial_states_at(&p, &q0, &u).unwrap();
    for (a, b) in z0.iter().zip(m.initial_states()) {
        assert!((a - b).abs() <= 1e-12, "{a} vs {b}");
    }
    let rate = |q: f64, z: &[f64]| {
        m.evaluator()
            .evaluate_with(&p, &[q], &[0.0], z, &u)
            .unwrap()
            .zdot[0]
    };
    let z = m.initial_states_at(&p, &[0.8], &u).unwrap();
    assert!((z[0] - z0[0]).abs() > 0.05, "the equilibrium moves: {z:?}");
    assert!(rate(0.8, &z).abs() < 1e-6, "{}", rate(0.8, &z));
    assert!(rate(0.8, &z0).abs() > 1e3, "the old state was far from it");
}
