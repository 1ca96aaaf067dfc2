//! The batched rhs: `<model>_rhs_batch` in C and `rhs_batch` in Rust give
//! every state the bits the one-state rhs gives it, under every compiler and
//! flag set an embedder may use (except -ffast-math, which reassociates),
//! and report the first failing state as the one-state function would.

mod support;

use std::path::Path;

use sinew_codegen::builder::render;
use sinew_codegen::optimize::Program;

const MODELS: [&str; 10] = [
    "sphere_muscle",
    "double_pendulum",
    "cylinder_muscle",
    "rigid_body_3d",
    "kitchen_sink",
    "spring",
    "elbow_wrap",
    "sphere_muscle_wrapped",
    "driven_pendulum",
    "elbow_muscles",
];

/// 37 states near the initial one (not a multiple of any lane count, so
/// the last states go one at a time), evaluated by the batch and one by
/// one; then state 29 made NaN. Prints, per run: the batch's code, the
/// one-state code of the first failing state, the two failing indices and
/// the number of results whose bits differ.
fn harness(p: &Program) -> String {
    let n = &p.model_name;
    let up = n.to_ascii_uppercase();
    let defaults: String = p
        .parameters
        .iter()
        .map(|(_, d)| format!("{d:?}, "))
        .collect();
    let x: Vec<String> = p
        .coordinates
        .iter()
        .map(|c| format!("{:?}", c.1))
        .chain(p.coordinates.iter().map(|c| format!("{:?}", c.2)))
        .chain(p.states.iter().map(|z| format!("{:?}", z.1)))
        .collect();
    let u: String = p.inputs.iter().map(|(_, d)| format!("{d:?}, ")).collect();
    let inputs = if p.nu > 0 { "U" } else { "NULL" };
    format!(
        r#"#include <math.h>
#include <stdio.h>
#include <string.h>
#include "{n}.h"
enum {{ N = 37 }};
static double X[{up}_NX * N], U[{up}_NU * N + 1], XD[{up}_NX * N];
static void run(const double *c) {{
    size_t failed = 999, want_failed = 999, k, i;
    int j, mismatches = 0, want = 0;
    const int rc = {n}_rhs_batch(N, 0.0, X, {inputs}, c, XD, &failed);
    for (k = 0; k < N; ++k) {{
        double x[{up}_NX], u[{up}_NU + 1], xd[{up}_NX];
        for (i = 0; i < {up}_NX; ++i) x[i] = X[i * N + k];
        for (j = 0; j < {up}_NU; ++j) u[j] = U[(size_t)j * N + k];
        want = {n}_rhs(0.0, x, u, c, xd);
        if (want != 0) {{
            want_failed = k;
            break;
        }}
        for (i = 0; i < {up}_NX; ++i) mismatches += memcmp(&xd[i], &XD[i * N + k], sizeof xd[i]) != 0;
    }}
    printf("%d %d %zu %zu %d\n", rc, want, failed, want_failed, mismatches);
}}
int main(void) {{
    const double p[{up}_NP + 1] = {{{defaults}0.0}};
    const double x0[{up}_NX] = {{{x}}};
    const double u0[{up}_NU + 1] = {{{u}0.0}};
    double c[{up}_NC + 1];
    size_t k, i;
    int j;
    {n}_prepare(p, c);
    for (k = 0; k < N; ++k) {{
        for (i = 0; i < {up}_NX; ++i) X[i * N + k] = x0[i] + 0.02 * sin(1.3 * (double)k + 0.7 * (double)i);
        for (j = 0; j < {up}_NU; ++j) U[(size_t)j * N + k] = u0[j] + 0.1 * cos(0.9 * (double)k + (double)j);
    }}
    run(c);
    X[({up}_NX - 1) * N + 29] = NAN;
    run(c);
    return 0;
}}
"#,
        x = x.join(", ")
    )
}

/// Builds the model and the harness with `compiler` and `flags`, runs it,
/// and returns its two lines.
fn build_and_run(
    compiler: &str,
    flags: &[&str],
    dir: &Path,
    model: &str,
    exe: &str,
) -> Vec<Vec<u64>> {
    let flags: Vec<&str> = ["-Wpedantic"].iter().chain(flags).copied().collect();
    support::compile_and_run(compiler, &flags, dir, model, exe)
        .lines()
        .map(|l| l.split(' ').map(|v| v.parse().unwrap()).collect())
        .collect()
}

#[test]
fn the_c_batch_gives_every_state_the_bits_of_the_one_state_rhs() {
    let clang = support::clang_available();
    let mut flag_sets: Vec<(&str, Vec<&str>)> = vec![
        ("gcc", vec!["-std=c99", "-O0"]),
        ("gcc", vec!["-std=c99", "-O2", "-Wconversion"]),
        ("gcc", vec!["-std=c99", "-O3", "-march=native"]),
        // GNU C: gcc would contract a * b + c into FMAs but for the pragma.
        ("gcc", vec!["-O3", "-march=native"]),
        ("g++", vec!["-x", "c++", "-O3", "-march=native"]),
        (
            "gcc",
            vec!["-std=c99", "-O3", "-march=native", "-fno-math-errno"],
        ),
        ("gcc", vec!["-std=c99", "-O2", "-DLANES=8"]),
        ("gcc", vec!["-std=c99", "-O2", "-DLANES=2"]),
        ("g++", vec!["-std=c++17", "-x", "c++", "-O3"]),
        // Without the lane copy (as simulate --backend c builds it).
        ("gcc", vec!["-std=c99", "-O2", "-DNO_BATCH_LANES"]),
    ];
    if clang {
        flag_sets.push(("clang", vec!["-std=c99", "-O2"]));
        flag_sets.push(("clang", vec!["-std=c99", "-O2", "-DNO_BATCH_LANES"]));
        flag_sets.push((
            "clang",
            vec!["-std=c99", "-O3", "-march=native", "-fno-math-errno"],
        ));
    }
    for name in MODELS
        .iter()
        .copied()
        .map(String::from)
        .chain(["n_link_chain".to_string()])
    {
        let src = if name == "n_link_chain" {
            sinew_codegen::samples::n_link_chain(4)
        } else {
            std::fs::read_to_string(support::model_path(&name)).unwrap()
        };
        let dir = std::env::temp_dir().join(format!("sinew-batch-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let model = sinew_codegen::parse_model(&src, &format!("{name}.rs")).unwrap();
        let program = Program::build(&model);
        for (ext, text) in render(&program, false, true, false) {
            std::fs::write(dir.join(format!("{}.{ext}", program.model_name)), text).unwrap();
        }
        std::fs::write(dir.join("main.c"), harness(&program)).unwrap();
        let up = program.model_name.to_ascii_uppercase();
        let c = std::fs::read_to_string(dir.join(format!("{}.c", program.model_name))).unwrap();
        assert!(
            c.contains("_rhs_lanes("),
            "{name}: no lane copy, the test would not test it"
        );
        for (i, (cc, flags)) in flag_sets.iter().enumerate() {
            // Eight lanes without AVX-512, and two, and no lane copy: the
            // .c's choices alone. The flags name the model's macros.
            let flags: Vec<String> = flags
                .iter()
                .map(|f| match f.strip_prefix("-D") {
                    Some(m) if m.starts_with("LANES") || m == "NO_BATCH_LANES" => {
                        format!("-D{up}_{m}")
                    }
                    _ => f.to_string(),
                })
                .collect();
            let flags: Vec<&str> = flags.iter().map(String::as_str).collect();
            let lines = build_and_run(cc, &flags, &dir, &program.model_name, &format!("h{i}"));
            let what = format!("{name} with {cc} {flags:?}");
            // All states evaluate; every result has the one-state bits.
            assert_eq!(lines[0], [0, 0, 999, 999, 0], "{what}: clean batch");
            // State 29 fails as rhs says, and the states before it agree.
            let [rc, want, failed, want_failed, mismatches] = lines[1][..] else {
                panic!("{what}: {:?}", lines[1]);
            };
            assert!(
                want != 0 && want_failed == 29,
                "{what}: NaN state {:?}",
                lines[1]
            );
            assert_eq!(
                (rc, failed, mismatches),
                (want, 29, 0),
                "{what}: failing batch"
            );
        }
        let _ = std::fs::remove_dir_all(dir);
    }
}

#[test]
fn an_rhs_over_the_lane_budget_is_batched_one_state_after_another() {
    // The 20-link chain's rhs is over BATCH_LANES_BUDGET: the batch keeps
    // its signature and bits, without a second copy of the rhs.
    let model =
        sinew_codegen::parse_model(&sinew_codegen::samples::n_link_chain(20), "n_link_chain.rs")
            .unwrap();
    let program = Program::build(&model);
    let rhs = program
        .functions
        .iter()
        .find(|f| f.kind == sinew_codegen::optimize::Kind::Rhs)
        .unwrap();
    assert!(rhs.op_counts().total() > sinew_codegen::optimize::BATCH_LANES_BUDGET);
    let dir = std::env::temp_dir().join(format!("sinew-batch-big-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (ext, text) in render(&program, false, true, false) {
        if ext == "c" {
            assert!(!text.contains("_rhs_lanes"), "a lane copy of a big rhs");
            assert!(text.contains("int n_link_chain_rhs_batch("));
        }
        std::fs::write(dir.join(format!("{}.{ext}", program.model_name)), text).unwrap();
    }
    let rust = sinew_codegen::emit::rust::emit(&program);
    assert!(rust.contains("pub fn rhs_batch(") && !rust.contains("fn rhs_lanes"));
    std::fs::write(dir.join("main.c"), harness(&program)).unwrap();
    let lines = build_and_run(
        "gcc",
        &["-std=c99", "-O1"],
        &dir,
        &program.model_name,
        "big",
    );
    assert_eq!(lines[0], [0, 0, 999, 999, 0], "clean batch");
    let [rc, want, failed, want_failed, mismatches] = lines[1][..] else {
        panic!("{:?}", lines[1]);
    };
    assert!(want != 0 && want_failed == 29);
    assert_eq!((rc, failed, mismatches), (want, 29, 0));
    let _ = std::fs::remove_dir_all(dir);
}
