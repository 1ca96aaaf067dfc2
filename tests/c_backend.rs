//! Every generated C file compiles warning-free as C99 (gcc, and clang when
//! present) and as C++17 (g++), links, and runs.

mod support;

use std::path::{Path, PathBuf};
use std::process::Command;

use sinew_codegen::builder::render;
use sinew_codegen::optimize::Program;

fn have(tool: &str) -> bool {
    Command::new(tool)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// A harness that evaluates every function at the initial state and prints.
fn harness(p: &Program) -> String {
    let n = &p.model_name;
    let up = n.to_ascii_uppercase();
    let defaults: Vec<String> = p.parameters.iter().map(|(_, d)| format!("{d:?}")).collect();
    let x: Vec<String> = p
        .coordinates
        .iter()
        .map(|c| format!("{:?}", c.1))
        .chain(p.coordinates.iter().map(|c| format!("{:?}", c.2)))
        .collect();
    format!(
        r#"#include <stdio.h>
#include "{n}.h"
int main(void) {{
    const double p[{up}_NP + 1] = {{{defaults}0.0}};
    const double x[{up}_NX] = {{{x}}};
    double c[{up}_NC + 1], m[{up}_NQ * {up}_NQ], f[{up}_NQ], xd[{up}_NX], y[{up}_NY + 1];
    int i, rc = 0;
    {n}_prepare(p, c);
    rc |= {n}_mass_matrix(x, c, m);
    rc |= {n}_forcing(x, x + {up}_NQ, c, f);
    rc |= {n}_rhs(0.0, x, c, xd);
    rc |= {n}_outputs(x, c, y);
    for (i = 0; i < {up}_NX; ++i) printf("%.17g\n", xd[i]);
    printf("%.17g\n", {n}_energy(x, c));
    return rc != 0 || {n}_abi_version() != {up}_ABI_VERSION;
}}
"#,
        defaults = defaults
            .iter()
            .map(|d| format!("{d}, "))
            .collect::<String>(),
        x = x.join(", ")
    )
}

fn write_model(name: &str, src: &str, dir: &Path) -> Program {
    let model = sinew_codegen::parse_model(src, &format!("{name}.rs")).unwrap();
    let program = Program::build(&model);
    for (ext, text) in render(&program, false, true, false) {
        std::fs::write(dir.join(format!("{}.{ext}", program.model_name)), text).unwrap();
    }
    std::fs::write(dir.join("main.c"), harness(&program)).unwrap();
    program
}

fn build_and_run(compiler: &str, flags: &[&str], dir: &Path, model: &str, exe: &str) -> Vec<f64> {
    let out: PathBuf = dir.join(exe);
    let o = Command::new(compiler)
        .args(flags)
        .args(["-Wall", "-Wextra", "-Werror", "-O2", "-I"])
        .arg(dir)
        .arg(dir.join(format!("{model}.c")))
        .arg(dir.join("main.c"))
        .args(["-lm", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{compiler} {flags:?} failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let run = Command::new(&out).output().unwrap();
    assert!(run.status.success(), "{exe} failed");
    String::from_utf8(run.stdout)
        .unwrap()
        .lines()
        .map(|l| l.parse().unwrap())
        .collect()
}

fn check(name: &str, src: &str) {
    let dir = std::env::temp_dir().join(format!("sinew-c-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let program = write_model(name, src, &dir);
    let model = &program.model_name;
    let c99 = build_and_run("gcc", &["-std=c99", "-Wpedantic"], &dir, model, "c99");
    // As C++: the header's extern "C" and restrict macro must hold up.
    let cxx = build_and_run("g++", &["-std=c++17", "-x", "c++"], &dir, model, "cxx");
    assert_eq!(c99, cxx, "{name}: C and C++ builds disagree");
    if have("clang") {
        let cl = build_and_run("clang", &["-std=c99", "-Wpedantic"], &dir, model, "clang");
        for (a, b) in cl.iter().zip(&c99) {
            assert!((a - b).abs() <= 1e-14 * b.abs().max(1.0));
        }
    }
    assert!(c99.iter().all(|v| v.is_finite()));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn example_models_compile_as_strict_c99_and_cpp17() {
    for name in [
        "sphere_muscle",
        "double_pendulum",
        "cylinder_muscle",
        "rigid_body_3d",
    ] {
        check(
            name,
            &std::fs::read_to_string(support::model_path(name)).unwrap(),
        );
    }
}

#[test]
fn a_chain_of_five_links_compiles_and_runs() {
    check("n_link_chain", &sinew_codegen::samples::n_link_chain(5));
}

#[test]
fn a_model_without_outputs_or_constants_compiles() {
    // NY = 0 and a constant mass matrix: the corner cases of array sizes.
    check(
        "bare",
        "fn bare() {\n    let x = coordinate(1.0, 0.0);\n    kinetic_energy(x.dt().powi(2) / 2);\n    potential_energy(2 * x.powi(2));\n}\n",
    );
}
