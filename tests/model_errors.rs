//! Every kind of model mistake gives `file:line:col: error: …` at the
//! offending token, with what was expected.

use sinew_codegen::parse_model;

const HEAD: &str = "fn m() {
    let q = coordinate(0.1, 0.0);
    let l = parameter(1.0);
    let N = ReferenceFrame::inertial();
    let O = Point::fixed();
";

/// Parses HEAD + `body` + "}" and returns the error's headline.
fn error(body: &str) -> String {
    let src = format!("{HEAD}{body}\n}}\n");
    match parse_model(&src, "m.rs") {
        Ok(_) => panic!("expected an error for:\n{body}"),
        Err(d) => d.headline(),
    }
}

fn assert_error(body: &str, at: &str, fragment: &str) {
    let h = error(body);
    assert!(
        h.starts_with(&format!("m.rs:{at}: error: ")),
        "wrong location in `{h}` (expected {at})"
    );
    assert!(h.contains(fragment), "`{h}` does not say `{fragment}`");
}

#[test]
fn unknown_name_suggests_the_closest() {
    assert_error(
        "    let x = qq + 1;",
        "6:13",
        "unknown name `qq`; did you mean `q`?",
    );
}

#[test]
fn unknown_function_suggests_the_closest() {
    assert_error(
        "    let x = sinn(q);",
        "6:13",
        "unknown function `sinn`; did you mean `sin`?",
    );
}

#[test]
fn wrong_argument_count() {
    assert_error(
        "    let P = O.locate(l * N.x);\n    particle(P);",
        "7:5",
        "`particle` takes (point, mass), got 1 argument",
    );
}

#[test]
fn wrong_argument_kind() {
    assert_error(
        "    let P = O.locate(l * N.x);\n    particle(l, P);",
        "7:14",
        "expected a point, found a scalar `l`",
    );
}

#[test]
fn vector_where_a_scalar_belongs() {
    assert_error(
        "    potential_energy(l * N.x);",
        "6:22",
        "expected a scalar, found a vector",
    );
    assert_error(
        "    let x = sin(N.x);",
        "6:17",
        "expected a scalar, found a vector",
    );
    assert_error(
        "    let x = N.x + 1;",
        "6:17",
        "a vector cannot stand where a scalar belongs",
    );
}

#[test]
fn point_with_no_path_to_the_origin() {
    assert_error(
        "    let P = Point::new();\n    let d = P.pos_from(O);",
        "7:15",
        "no path of locations joins `P` and `O`",
    );
    assert_error(
        "    let P = Point::new();\n    particle(P, l);",
        "7:5",
        "has no path to a fixed point",
    );
}

#[test]
fn literal_division_by_zero() {
    assert_error("    let x = q / 0;", "6:17", "division by zero");
    assert_error("    let x = q / (l - l);", "6:17", "division by zero");
}

#[test]
fn functions_outside_their_domain_on_constants() {
    assert_error("    let x = sqrt(-1) * q;", "6:13", "no real value");
    assert_error("    let x = acos(2) * q;", "6:13", "no real value");
}

#[test]
fn syntax_error_points_at_the_token() {
    let h = error("    let x = ;");
    assert!(h.starts_with("m.rs:6:13: error: syntax error"), "{h}");
}

#[test]
fn coordinate_declared_twice() {
    assert_error(
        "    let q = coordinate(0.0, 0.0);",
        "6:9",
        "`q` is already declared as a coordinate (at 2:9)",
    );
}

#[test]
fn output_of_an_undefined_name() {
    assert_error("    output(L_tot);", "6:12", "unknown name `L_tot`");
}

#[test]
fn output_needs_a_name() {
    assert_error("    output(q + l);", "6:12", "an output needs a name");
}

#[test]
fn loops_and_closures_are_refused() {
    assert_error(
        "    for i in 0..3 { }",
        "6:5",
        "loops are not part of the model language",
    );
    assert_error(
        "    let f = |x| x;",
        "6:13",
        "closures are not part of the model language",
    );
    assert_error(
        "    println!(\"hi\");",
        "6:5",
        "macros are not part of the model language",
    );
}

#[test]
fn unknown_method_lists_the_known_ones() {
    assert_error(
        "    let x = N.x.magnitud();",
        "6:17",
        "no method `magnitud` on a vector; did you mean `magnitude`?",
    );
}

#[test]
fn wrapping_point_off_the_surface() {
    assert_error(
        "    let s = WrappingSphere::new(l, O);\n    let A = O.locate(2 * N.x);\n    let B = O.locate(l * N.y);\n    let L = s.geodesic_length(A, B);",
        "9:31",
        "is not on the surface",
    );
}

#[test]
fn a_second_inertial_frame() {
    assert_error(
        "    let M = ReferenceFrame::inertial();",
        "6:13",
        "already has an inertial frame",
    );
}

#[test]
fn parameters_need_a_let() {
    assert_error(
        "    potential_energy(parameter(1.0));",
        "6:22",
        "must be the whole value of a `let`",
    );
}

#[test]
fn default_values_must_be_numbers() {
    assert_error(
        "    let k = parameter(l);",
        "6:23",
        "the default value must be a number",
    );
}

#[test]
fn a_model_without_coordinates() {
    let h = parse_model("fn empty() { let N = ReferenceFrame::inertial(); }", "e.rs")
        .unwrap_err()
        .headline();
    assert!(
        h.starts_with("e.rs:1:4: error: a model needs at least one generalized coordinate"),
        "{h}"
    );
}

#[test]
fn a_file_without_a_function() {
    let h = parse_model("struct S;", "e.rs").unwrap_err().headline();
    assert!(h.starts_with("e.rs:1:1: error: expected a model"), "{h}");
}

#[test]
fn deep_nesting_is_an_error_not_a_crash() {
    let src = format!(
        "fn m() {{ let q = coordinate(0.0, 0.0); let x = {}q{}; }}",
        "(".repeat(5000),
        ")".repeat(5000)
    );
    let h = parse_model(&src, "d.rs").unwrap_err().headline();
    assert!(h.contains("nested more than"), "{h}");
    let long = format!(
        "fn m() {{ let q = coordinate(0.0, 0.0); let x = q{}; }}",
        " + q".repeat(20000)
    );
    let h = parse_model(&long, "d.rs").unwrap_err().headline();
    assert!(h.contains("nested more than"), "{h}");
}

#[test]
fn diagnostics_show_the_line_and_a_marker() {
    let src = format!("{HEAD}    let x = qq + 1;\n}}\n");
    let full = parse_model(&src, "m.rs").unwrap_err().to_string();
    assert!(
        full.contains("    |     let x = qq + 1;\n    |             ^^"),
        "{full}"
    );
}

#[test]
fn every_independent_mistake_is_reported_once() {
    let src = format!(
        "{HEAD}    let x = qq + 1;\n    let y = sinn(q);\n    potential_energy(x * y);\n    let z = N.x + 1;\n}}\n"
    );
    let d = parse_model(&src, "m.rs").unwrap_err();
    assert!(
        d.headline()
            .starts_with("m.rs:6:13: error: unknown name `qq`"),
        "{}",
        d.headline()
    );
    let rest: Vec<String> = d.related.iter().map(|r| r.headline()).collect();
    // `potential_energy(x * y)` uses the two failed bindings: no new error.
    assert_eq!(rest.len(), 2, "{rest:?}");
    assert!(
        rest[0].starts_with("m.rs:7:13: error: unknown function `sinn`"),
        "{rest:?}"
    );
    assert!(rest[1].starts_with("m.rs:9:17: error: "), "{rest:?}");
    assert!(d.to_string().contains("unknown function `sinn`"));
}

#[test]
fn a_coordinate_with_no_inertia_is_refused_at_its_declaration() {
    // Regression: M had a literal zero pivot, the C got `t1 * inf` and the
    // Rust emitter panicked. `s` moves nothing with a mass.
    let src = "fn m() {
    let q = coordinate(0.1, 0.0);
    let s = coordinate(0.2, 0.0);
    let N = ReferenceFrame::inertial();
    let O = Point::fixed();
    let A = N.orient_axis(N.z, q);
    particle(O.locate(A.x), 1);
    potential_energy(s.powi(2));
}
";
    let h = match parse_model(src, "m.rs") {
        Ok(_) => panic!("expected an error"),
        Err(d) => d.headline(),
    };
    assert!(h.starts_with("m.rs:3:13: error: "), "{h}");
    assert!(h.contains("`s` has no inertia"), "{h}");
}

#[test]
fn model_names_that_cannot_name_generated_code_are_refused() {
    // Regression: `fn r#match()` panicked in format_ident! (and would have
    // made invalid C).
    for (src, fragment) in [
        ("fn r#match() {\n}\n", "raw identifier"),
        ("fn __model() {\n}\n", "underscore"),
        ("fn self_() {\n}\n", "`Self`"),
        // Regression: `fn result()` made `pub struct Result;` whose own
        // methods return `Result<…>` (E0107).
        ("fn result() {\n}\n", "`Result`"),
        ("fn ok() {\n}\n", "`Ok`"),
        ("fn to_string() {\n}\n", "`ToString`"),
    ] {
        let h = match parse_model(src, "m.rs") {
            Ok(_) => panic!("expected an error for {src}"),
            Err(d) => d.headline(),
        };
        assert!(h.starts_with("m.rs:1:4: error: "), "{h}");
        assert!(h.contains(fragment), "{h}");
    }
}

#[test]
fn formulation_takes_one_known_name_once() {
    assert_error(
        "    formulation(\"newton\");",
        "6:17",
        "unknown formulation `newton`; use \"recursive\", \"lagrange\" or \"auto\"",
    );
    assert_error("    formulation(3);", "6:17", "a string");
    assert_error(
        "    formulation(\"auto\");\n    formulation(\"lagrange\");",
        "7:5",
        "the formulation is already chosen",
    );
}

const PATH_HEAD: &str = "    let B = N.orient_axis(N.z, q);
    let A = O.locate(l * N.x);
    let P = O.locate(l * B.y);
    let V = O.locate(l * N.y);
    let s = WrappingSphere::new(0.1, O);
";

#[test]
fn two_obstacles_without_a_via_point_are_refused_at_the_second() {
    assert_error(
        &format!("{PATH_HEAD}    let p = Pathway::new(A).around(s).around(s).to(P);"),
        "11:46",
        "two obstacles with no via point between them are not supported yet",
    );
}

#[test]
fn tangent_points_need_exactly_one_obstacle() {
    assert_error(
        &format!(
            "{PATH_HEAD}    let p = Pathway::new(A).around(s).via(V).around(s).to(P);\n    let (T1, T2) = p.tangent_points();"
        ),
        "12:22",
        "`tangent_points` is for a path around one obstacle; this path has 2",
    );
    assert_error(
        &format!("{PATH_HEAD}    let (T1, T2) = LinearPathway::new(A, P).tangent_points();"),
        "11:45",
        "this path has 0",
    );
}

#[test]
fn path_misuse_says_what_was_expected() {
    assert_error(
        &format!("{PATH_HEAD}    path_force(A, 10.0);"),
        "11:16",
        "expected a path, found a point `A`",
    );
    assert_error(
        &format!("{PATH_HEAD}    let x = s.wrap(A, P).lenght();"),
        "11:26",
        "no method `lenght` on a path; did you mean `length`?",
    );
    assert_error(
        &format!("{PATH_HEAD}    let p = Pathway::new(A).around(q).to(P);"),
        "11:36",
        "expected an obstacle (a WrappingSphere or WrappingCylinder)",
    );
    assert_error(
        &format!("{PATH_HEAD}    let x = Pathway::new(A).via(V).length();"),
        "11:36",
        "no method `length` on a pathway",
    );
    assert_error(
        &format!("{PATH_HEAD}    let t = s.side(0 * N.x);"),
        "11:20",
        "the side vector is zero",
    );
    assert_error(
        &format!("{PATH_HEAD}    let x = s.wrap(A, P).moment_arm(l);"),
        "11:37",
        "expected a generalized coordinate",
    );
}
