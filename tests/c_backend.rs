//! Every generated C file compiles warning-free as C99 (gcc, and clang when
//! present) and as C++17 (g++), links, and runs.

mod support;

use std::path::Path;
use std::process::Command;

use sinew_codegen::builder::render;
use sinew_codegen::optimize::{Expr, Kind, Program, Stmt};

use support::clang_available;

/// Declarations and calls of the derivative functions (when the program has
/// them), for the harnesses: `x`, `xd`, `u`, `c` and `rc` are in scope.
fn derivative_calls(p: &Program) -> (String, String) {
    if !p.has_derivatives() {
        return (String::new(), String::new());
    }
    let n = &p.model_name;
    let up = n.to_ascii_uppercase();
    (
        format!(
            "double jac[{up}_NX * {up}_NX], bjac[{up}_NX * {up}_NU + 1], res[{up}_NX], jx[{up}_RESIDUAL_JACOBIAN_X_NNZ], jxd[{up}_RESIDUAL_JACOBIAN_XDOT_NNZ];"
        ),
        format!(
            "rc |= {n}_jacobian(0.0, x, u, c, jac);
        rc |= {n}_input_jacobian(0.0, x, u, c, bjac);
        rc |= {n}_residual(0.0, x, xd, u, c, res);
        rc |= {n}_residual_jacobian_x(0.0, x, xd, u, c, jx);
        rc |= {n}_residual_jacobian_xdot(0.0, x, xd, u, c, jxd);
        rc |= {n}_residual_jacobian_x_row_ptr[{up}_NX] != {up}_RESIDUAL_JACOBIAN_X_NNZ;
        rc |= {n}_residual_jacobian_xdot_cols[{up}_RESIDUAL_JACOBIAN_XDOT_NNZ - 1] >= {up}_NX;"
        ),
    )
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
        .chain(p.states.iter().map(|z| format!("{:?}", z.1)))
        .collect();
    let u: String = p.inputs.iter().map(|(_, d)| format!("{d:?}, ")).collect();
    let (decls, calls) = derivative_calls(p);
    format!(
        r#"#include <stdio.h>
#include "{n}.h"
int main(void) {{
    const double p[{up}_NP + 1] = {{{defaults}0.0}};
    const double u[{up}_NU + 1] = {{{u}0.0}};
    const double x[{up}_NX] = {{{x}}};
    double c[{up}_NC + 1], m[{up}_NQ * {up}_NQ], f[{up}_NQ], xd[{up}_NX], y[{up}_NY + 1], e;
    {decls}
    int i, rc = 0;
    {n}_prepare(p, c);
    rc |= {n}_mass_matrix(x, c, m);
    rc |= {n}_forcing(x, u, c, f);
    rc |= {n}_rhs(0.0, x, u, c, xd);
    {calls}
    rc |= {n}_outputs(x, u, c, y);
    rc |= {n}_energy(x, c, &e);
    for (i = 0; i < {up}_NX; ++i) printf("%.17g\n", xd[i]);
    printf("%.17g\n", e);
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

/// Builds and runs the harness at -O2, or at the -O level `flags` give.
fn build_and_run(compiler: &str, flags: &[&str], dir: &Path, model: &str, exe: &str) -> Vec<f64> {
    let flags: Vec<&str> = ["-O2"].iter().chain(flags).copied().collect();
    support::compile_and_run(compiler, &flags, dir, model, exe)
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
    if clang_available() {
        let cl = build_and_run("clang", &["-std=c99", "-Wpedantic"], &dir, model, "clang");
        assert_eq!(cl.len(), c99.len(), "{name}: clang output length");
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
        "elbow_wrap",
        "sphere_muscle_wrapped",
        "driven_pendulum",
        "elbow_muscles",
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

/// Arguments spread over every branch of the kernel: tiny, reduced, near
/// multiples of π/2, beyond the reduction limit, and not finite.
fn kernel_arguments() -> Vec<f64> {
    let mut xs = vec![0.0, -0.0, 1e-300, 2e-8, -2e-8, 823549.0, 823549.5, -3e7];
    xs.extend([f64::NAN, f64::INFINITY, f64::NEG_INFINITY]);
    let mut s = 7u64;
    for i in 0..6000 {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let u = (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
        let range = [1.0, 4.0, 50.0, 1e4, 8e5, 1e7][i % 6];
        xs.push(u * range);
    }
    for k in 1..500 {
        let x = k as f64 * std::f64::consts::FRAC_PI_2;
        xs.extend([x, f64::from_bits(x.to_bits() + 1), -x]);
    }
    xs
}

#[test]
fn the_c_sincos_kernel_gives_the_bits_of_the_rust_kernel() {
    let dir = std::env::temp_dir().join(format!("sinew-c-kernel-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = std::fs::read_to_string(support::model_path("sphere_muscle")).unwrap();
    write_model("sphere_muscle", &src, &dir);
    let xs = kernel_arguments();
    let list: Vec<String> = xs
        .iter()
        .map(|x| format!("0x{:016x}u", x.to_bits()))
        .collect();
    // The kernel is static to the model's source, so the harness includes it.
    let main = format!(
        r#"#include <stdio.h>
#include <string.h>
#include "sphere_muscle.c"
static const uint64_t X[] = {{{}}};
int main(void) {{
    for (size_t i = 0; i < sizeof X / sizeof X[0]; ++i) {{
        double x, s, c;
        uint64_t sb, cb;
        memcpy(&x, &X[i], sizeof x);
        double x2, s2, c2, s1, c1;
        sphere_muscle_sincos(x, &s, &c);
        memcpy(&sb, &s, sizeof sb);
        memcpy(&cb, &c, sizeof cb);
        printf("%016llx %016llx\n", (unsigned long long)sb, (unsigned long long)cb);
        /* The two-lane kernel, with this angle in either lane. */
        memcpy(&x2, &X[(i + 1) % (sizeof X / sizeof X[0])], sizeof x2);
        sphere_muscle_sincos2(x, x2, &s1, &c1, &s2, &c2);
        if (memcmp(&s1, &s, 8) != 0 || memcmp(&c1, &c, 8) != 0) return 3;
        sphere_muscle_sincos2(x2, x, &s2, &c2, &s1, &c1);
        if (memcmp(&s1, &s, 8) != 0 || memcmp(&c1, &c, 8) != 0) return 4;
    }}
    return 0;
}}
"#,
        list.join(", ")
    );
    std::fs::write(dir.join("kernel.c"), main).unwrap();
    let exe = dir.join("kernel");
    let o = Command::new("gcc")
        .args([
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Wpedantic",
            "-Werror",
            "-O2",
            "-I",
        ])
        .arg(&dir)
        .arg(dir.join("kernel.c"))
        .args(["-lm", "-o"])
        .arg(&exe)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run = Command::new(&exe).output().unwrap();
    // NaN lanes compare by bits too; a NaN argument gives libm's NaN in both.
    assert!(
        run.status.success(),
        "the two-lane kernel disagrees with the one-lane kernel ({:?})",
        run.status
    );
    let out = String::from_utf8(run.stdout).unwrap();
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), xs.len());
    for (x, line) in xs.iter().zip(lines) {
        let (s, c) = sinew_codegen::trig::sin_cos(*x);
        let want = if s.is_nan() {
            // NaN payloads are libm's business; only NaN-ness must agree.
            let (a, b) = line.split_once(' ').unwrap();
            let bits = |h: &str| f64::from_bits(u64::from_str_radix(h, 16).unwrap());
            assert!(bits(a).is_nan() && bits(b).is_nan(), "x = {x:e}");
            continue;
        } else {
            format!("{:016x} {:016x}", s.to_bits(), c.to_bits())
        };
        assert_eq!(line, want, "x = {x:e}");
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// (y, x) pairs over every octant, ratio and magnitude, the kernel's
/// reduction points, and its libm cases (zeros, subnormal pairs, beyond
/// 2^1000, infinities, NaN).
fn atan2_arguments() -> Vec<(f64, f64)> {
    let special = [
        0.0,
        -0.0,
        5e-324,
        3e-310,
        1.0,
        -1.0,
        2e301,
        f64::INFINITY,
        f64::NAN,
    ];
    let mut xy: Vec<(f64, f64)> = special
        .iter()
        .flat_map(|&y| special.iter().map(move |&x| (y, -x)))
        .collect();
    for t in [0.25f64, 0.75, 1.0] {
        for t in [
            t,
            f64::from_bits(t.to_bits() - 1),
            f64::from_bits(t.to_bits() + 1),
        ] {
            xy.extend([(t, 1.0), (1.0, -t), (-t, -1.0), (t * 1e-300, 1e-300)]);
        }
    }
    let mut s = 11u64;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for i in 0..6000 {
        let spread = 10f64.powf(8.0 * next());
        let size = [1.0, 1e-3, 1e5, 1e-290, 1e290][i % 5];
        xy.push((next() * spread * size, next() * size));
    }
    xy
}

#[test]
fn the_c_atan2_kernel_gives_the_bits_of_the_rust_kernel() {
    let dir = std::env::temp_dir().join(format!("sinew-c-atan2-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A wrapping pathway: its geodesic angles are atan2s.
    let src = std::fs::read_to_string(support::model_path("sphere_muscle_wrapped")).unwrap();
    write_model("sphere_muscle_wrapped", &src, &dir);
    let xy = atan2_arguments();
    let list: Vec<String> = xy
        .iter()
        .map(|(y, x)| format!("0x{:016x}u, 0x{:016x}u", y.to_bits(), x.to_bits()))
        .collect();
    let main = format!(
        r#"#include <stdio.h>
#include <string.h>
#include "sphere_muscle_wrapped.c"
static const uint64_t YX[] = {{{}}};
int main(void) {{
    for (size_t i = 0; i + 1 < sizeof YX / sizeof YX[0]; i += 2) {{
        double y, x, a;
        uint64_t b;
        memcpy(&y, &YX[i], sizeof y);
        memcpy(&x, &YX[i + 1], sizeof x);
        a = sphere_muscle_wrapped_atan2(y, x);
        memcpy(&b, &a, sizeof b);
        printf("%016llx\n", (unsigned long long)b);
    }}
    return 0;
}}
"#,
        list.join(", ")
    );
    std::fs::write(dir.join("atan2.c"), main).unwrap();
    let mut compilers = vec!["gcc"];
    if std::env::var_os("SINEW_NO_CLANG").is_none() {
        compilers.push("clang");
    }
    for cc in compilers {
        for opt in ["-O0", "-O3"] {
            let exe = dir.join(format!("atan2-{cc}{opt}"));
            let o = Command::new(cc)
                .args([
                    "-std=c99",
                    "-Wall",
                    "-Wextra",
                    "-Wpedantic",
                    "-Werror",
                    opt,
                    "-I",
                ])
                .arg(&dir)
                .arg(dir.join("atan2.c"))
                .args(["-lm", "-o"])
                .arg(&exe)
                .output()
                .unwrap();
            assert!(
                o.status.success(),
                "{cc} {opt}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            let run = Command::new(&exe).output().unwrap();
            assert!(run.status.success());
            let out = String::from_utf8(run.stdout).unwrap();
            let lines: Vec<&str> = out.lines().collect();
            assert_eq!(lines.len(), xy.len());
            for (&(y, x), line) in xy.iter().zip(lines) {
                let want = sinew_codegen::trig::atan2(y, x);
                let got = f64::from_bits(u64::from_str_radix(line, 16).unwrap());
                if want.is_nan() {
                    assert!(got.is_nan(), "{cc} {opt}: atan2({y:e}, {x:e})");
                } else {
                    assert_eq!(
                        got.to_bits(),
                        want.to_bits(),
                        "{cc} {opt}: atan2({y:e}, {x:e})"
                    );
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_guards_fallback_atan2_runs_only_when_its_branch_is_taken() {
    // The wrap angles' sums go through one atan2 behind `r > 0`; the
    // fallback's two atan2s are shared between the two pathways. A statement
    // of their own would run on every prepare.
    let src = std::fs::read_to_string(support::model_path("sphere_muscle_wrapped")).unwrap();
    let model = sinew_codegen::parse_model(&src, "sphere_muscle_wrapped.rs").unwrap();
    let program = Program::build(&model);
    let prepare = program.function(Kind::Prepare);
    let eager: Vec<&Stmt> = prepare
        .stmts
        .iter()
        .filter(|s| {
            matches!(
                s,
                Stmt::Let {
                    value: Expr::Atan2(..),
                    ..
                }
            )
        })
        .collect();
    assert!(eager.is_empty(), "{eager:?}");
    let calls = prepare
        .stmts
        .iter()
        .flat_map(Stmt::exprs)
        .map(count_atan2)
        .sum::<usize>();
    assert!(
        calls >= 2,
        "the two merged angles and their fallbacks: {calls}"
    );
}

fn count_atan2(e: &Expr) -> usize {
    let mut n = 0;
    e.any(|x| {
        n += usize::from(matches!(x, Expr::Atan2(..)));
        false
    });
    n
}

#[test]
fn libm_trig_leaves_the_kernel_out_of_the_c() {
    let src = std::fs::read_to_string(support::model_path("sphere_muscle")).unwrap();
    let model = sinew_codegen::parse_model(&src, "sphere_muscle.rs").unwrap();
    let mut program = Program::build(&model);
    program.trig = sinew_codegen::trig::Trig::Libm;
    let files = render(&program, true, true, true);
    let text = |ext: &str| &files.iter().find(|f| f.0 == ext).unwrap().1;
    assert!(!text("c").contains("sphere_muscle_sincos") && text("c").contains("sin(x[0])"));
    assert!(!text("rs").contains("fn sincos") && text("rs").contains(".sin_cos()"));
    assert!(text("json").contains("\"trig\": \"libm\""));
    let dir = std::env::temp_dir().join(format!("sinew-c-libm-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (ext, t) in &files {
        std::fs::write(dir.join(format!("sphere_muscle.{ext}")), t).unwrap();
    }
    std::fs::write(dir.join("main.c"), harness(&program)).unwrap();
    let libm = build_and_run(
        "gcc",
        &["-std=c99", "-Wpedantic"],
        &dir,
        "sphere_muscle",
        "libm",
    );
    let kernel_dir = dir.join("kernel");
    std::fs::create_dir_all(&kernel_dir).unwrap();
    write_model("sphere_muscle", &src, &kernel_dir);
    let kernel = build_and_run(
        "gcc",
        &["-std=c99", "-Wpedantic"],
        &kernel_dir,
        "sphere_muscle",
        "kernel",
    );
    assert_eq!(libm.len(), kernel.len());
    for (a, b) in libm.iter().zip(&kernel) {
        assert!((a - b).abs() <= 1e-14 * b.abs().max(1.0), "{a} vs {b}");
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_non_finite_energy_is_error_2_in_c_and_an_error_in_rust() {
    // Regression: energy never checked finiteness and returned NaN or inf,
    // against "generated functions never return a NaN". At q̇ = 1e200 the
    // spring's T overflows while its M and f stay finite.
    let src = "fn spring() {\n    let x = coordinate(1.0, 0.0);\n    kinetic_energy(x.dt().powi(2) / 2);\n    potential_energy(2 * x.powi(2));\n}\n";
    let dir = std::env::temp_dir().join(format!("sinew-c-energy-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let program = write_model("spring", src, &dir);
    let main = r#"#include <stdio.h>
#include "spring.h"
int main(void) {
    double c[SPRING_NC + 1], e = 0.0, xd[2];
    const double finite[2] = {1.0, 3.0}, huge[2] = {1.0, 1e200};
    spring_prepare(NULL, c);
    printf("%d\n", spring_energy(finite, c, &e));
    printf("%.17g\n", e);
    printf("%d\n", spring_energy(huge, c, &e));
    printf("%d\n", spring_rhs(0.0, huge, NULL, c, xd));
    return 0;
}
"#;
    std::fs::write(dir.join("main.c"), main).unwrap();
    let got = build_and_run("gcc", &["-std=c99", "-Wpedantic"], &dir, "spring", "energy");
    assert_eq!(
        got,
        vec![0.0, 6.5, 2.0, 0.0],
        "finite code, T + V, overflow code, rhs code"
    );
    // The tape, which simulate runs, keeps the same contract.
    use sinew_codegen::optimize::Kind;
    use sinew_codegen::optimize::tape::{Registers, Tape};
    let tape = Tape::new(&program);
    let mut regs = Registers::default();
    let mut c = vec![0.0; program.nc];
    tape.run(Kind::Prepare, &[], &[], &[], &[], &mut c, &mut regs)
        .unwrap();
    let mut e = [0.0];
    assert_eq!(
        tape.run(Kind::Energy, &[1.0], &[1e200], &c, &[], &mut e, &mut regs),
        Err(2)
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// The rhs and energy the tape computes at the model's initial state.
fn tape_values(program: &Program) -> Vec<f64> {
    use sinew_codegen::optimize::Kind;
    use sinew_codegen::optimize::tape::{Registers, Tape};
    let tape = Tape::new(program);
    let mut regs = Registers::default();
    let p: Vec<f64> = program.parameters.iter().map(|p| p.1).collect();
    let mut c = vec![0.0; program.nc];
    tape.run(Kind::Prepare, &[], &[], &[], &p, &mut c, &mut regs)
        .unwrap();
    let x: Vec<f64> = program
        .coordinates
        .iter()
        .map(|c| c.1)
        .chain(program.coordinates.iter().map(|c| c.2))
        .chain(program.states.iter().map(|z| z.1))
        .collect();
    let u: Vec<f64> = program.inputs.iter().map(|u| u.1).collect();
    let mut xd = vec![0.0; program.nx()];
    tape.run_state(Kind::Rhs, &x, &u, &c, &[], &mut xd, &mut regs)
        .unwrap();
    let mut e = [0.0];
    tape.run_state(Kind::Energy, &x, &u, &c, &[], &mut e, &mut regs)
        .unwrap();
    xd.push(e[0]);
    xd
}

#[test]
fn the_c_equals_the_tape_bit_for_bit_without_contraction_and_to_1e_12_with_it() {
    // The README's claim, exactly: with FP contraction off (gcc's default
    // in ISO C mode, what `--backend c` passes) the C rounds as the tape
    // does; with fused multiply-adds (-march=native -ffp-contract=fast, as
    // clang and gcc's GNU modes contract) it agrees to 1e-12.
    for name in [
        "sphere_muscle",
        "double_pendulum",
        "rigid_body_3d",
        "kitchen_sink",
        "driven_pendulum",
    ] {
        let dir = std::env::temp_dir().join(format!("sinew-c-fma-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let src = std::fs::read_to_string(support::model_path(name)).unwrap();
        let program = write_model(name, &src, &dir);
        let want = tape_values(&program);
        let model = &program.model_name;
        let off = build_and_run(
            "gcc",
            &["-std=c99", "-ffp-contract=off", "-O3"],
            &dir,
            model,
            "off",
        );
        assert_eq!(
            off.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            want.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            "{name}: without contraction"
        );
        let fused = build_and_run(
            "gcc",
            &["-std=gnu99", "-O3", "-march=native", "-ffp-contract=fast"],
            &dir,
            model,
            "fused",
        );
        assert_eq!(fused.len(), want.len(), "{name}: fused output length");
        for (a, b) in fused.iter().zip(&want) {
            assert!(
                (a - b).abs() <= 1e-12 * b.abs().max(1.0),
                "{name}: {a} vs {b} with FMA"
            );
        }
        let _ = std::fs::remove_dir_all(dir);
    }
}

#[test]
fn a_kernel_function_no_statement_calls_is_not_emitted() {
    // Regression: clang -Wall -Werror rejected files whose angles all go
    // through the two-lane kernel (an unused static one-lane function),
    // and the tests never noticed without clang installed.
    let src =
        std::fs::read_to_string(support::root().join("tests/reference/trees/branched_tree.rs"))
            .unwrap();
    let model = sinew_codegen::parse_model(&src, "branched_tree.rs").unwrap();
    let program = Program::build(&model);
    let files = render(&program, false, true, false);
    let c = &files.iter().find(|(ext, _)| *ext == "c").unwrap().1;
    assert!(
        c.contains("branched_tree_sincos2("),
        "the pairs use the two-lane kernel"
    );
    assert!(
        !c.contains("branched_tree_sincos("),
        "an unused one-lane kernel is emitted"
    );
    // And where a lone angle needs it, it is there.
    let src = std::fs::read_to_string(support::model_path("cylinder_muscle")).unwrap();
    let program = Program::build(&sinew_codegen::parse_model(&src, "c.rs").unwrap());
    let files = render(&program, false, true, false);
    let c = &files.iter().find(|(ext, _)| *ext == "c").unwrap().1;
    assert!(c.contains("cylinder_muscle_sincos("));
    check(
        "branched_tree",
        &std::fs::read_to_string(support::root().join("tests/reference/trees/branched_tree.rs"))
            .unwrap(),
    );
}

#[test]
fn a_lone_sin_is_libms_and_leaves_the_kernel_out() {
    // The kernel computes sin and cos together; for one of them alone it
    // cost 3 ns more than glibc's sin (zoo_bench, driven_pendulum: 10.1 ns
    // with the kernel, 7.4 with libm), so only sin/cos pairs take it.
    let src = std::fs::read_to_string(support::model_path("driven_pendulum")).unwrap();
    let program = Program::build(&sinew_codegen::parse_model(&src, "d.rs").unwrap());
    assert!(program.calls(sinew_codegen::expr::Func::Sin));
    assert!(!program.uses_sin_cos(), "the pendulum needs no cos");
    let files = render(&program, true, true, false);
    for (ext, text) in &files {
        if *ext == "c" || *ext == "rs" {
            assert!(!text.contains("sincos"), "{ext}: the kernel is emitted");
        }
    }
    let c = &files.iter().find(|(ext, _)| *ext == "c").unwrap().1;
    assert!(c.contains("sin(x[0])"));
    check("driven_pendulum", &src);
}

/// A harness that sweeps the coordinates over a quasi-random set of states
/// (and q = 0 exactly) with FP traps on: invalid operations, division by
/// zero and overflow kill the process with SIGFPE.
fn trap_harness(p: &Program, samples: usize) -> String {
    let n = &p.model_name;
    let up = n.to_ascii_uppercase();
    let defaults: String = p
        .parameters
        .iter()
        .map(|(_, d)| format!("{d:?}, "))
        .collect();
    let inputs: String = p.inputs.iter().map(|(_, d)| format!("{d:?}, ")).collect();
    // The exact Jacobian too: the derivatives of guarded branches must be
    // as total as the branches.
    let jacobian = if p.has_derivatives() {
        format!(
            "double jac[{up}_NX * {up}_NX];\n        if ({n}_jacobian(0.0, x, u, c, jac) != 0) --ok;"
        )
    } else {
        String::new()
    };
    format!(
        r#"#define _GNU_SOURCE
#include <fenv.h>
#include <math.h>
#include <stdio.h>
#include "{n}.h"
int main(void) {{
    const double p[{up}_NP + 1] = {{{defaults}0.0}};
    const double u[{up}_NU + 1] = {{{inputs}0.0}};
    double x[{up}_NX + 1], c[{up}_NC + 1], xd[{up}_NX + 1], y[{up}_NY + 1];
    long k, ok = 0;
    int i;
    feenableexcept(FE_INVALID | FE_DIVBYZERO | FE_OVERFLOW);
    {n}_prepare(p, c);
    for (k = 0; k <= {samples}; ++k) {{
        for (i = 0; i < {up}_NQ; ++i) {{
            double w = k == 0 ? 0.5 : fmod(k * (0.6180339887498949 + 0.41421356 * i), 1.0);
            x[i] = -3.141592653589793 + 6.283185307179586 * w;
            x[{up}_NQ + i] = 0.3 - 0.2 * i;
        }}
        for (i = 2 * {up}_NQ; i < {up}_NX; ++i) x[i] = fmod(k * 0.7548776662466927, 1.0);
        if ({n}_rhs(0.0, x, u, c, xd) == 0 && {n}_outputs(x, u, c, y) == 0) ++ok;
        {jacobian}
    }}
    printf("%ld\n", ok);
    return 0;
}}
"#
    )
}

#[test]
fn wrapping_models_raise_no_fp_exception_with_traps_enabled() {
    // Both sides of every contact switch are computed (straight-line code);
    // the untaken side's arguments are guarded, so no operation is invalid.
    let tie = "fn tie() {
        let q = coordinate(0.0, 1.0);
        let N = ReferenceFrame::inertial();
        let O = Point::fixed();
        let B = N.orient_axis(N.z, q);
        rigid_body(O, B, 1.0, inertia(B, 1.0, 1.0, 1.0));
        let A = O.locate(-0.15 * N.x + 0.02 * N.z);
        let P = O.locate(0.15 * B.x - 0.02 * B.z);
        let Q = O.locate(0.1 * B.x);
        let s = WrappingSphere::new(0.04, O);
        let c = WrappingCylinder::new(0.03, O.locate(0.1 * N.x), N.z);
        let through = s.wrap(A, P);
        let inside = c.wrap(A, Q);
        let sided = c.side(N.y).wrap(A, P);
        path_force(through, 10.0);
        path_force(inside, 10.0);
        let (T1, T2) = sided.tangent_points();
        output(\"t\", T1.pos_from(T2).magnitude() + sided.arc_length() + through.lengthening_speed() + inside.moment_arm(q));
    }";
    let mut cases: Vec<(String, String)> = ["elbow_wrap", "sphere_muscle_wrapped"]
        .iter()
        .map(|n| {
            (
                n.to_string(),
                std::fs::read_to_string(support::model_path(n)).unwrap(),
            )
        })
        .collect();
    cases.push(("tie".into(), tie.into()));
    for (name, src) in cases {
        let dir = std::env::temp_dir().join(format!("sinew-c-traps-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let program = write_model(&name, &src, &dir);
        let samples = 20_000;
        std::fs::write(dir.join("main.c"), trap_harness(&program, samples)).unwrap();
        let ok = build_and_run("gcc", &["-std=c99"], &dir, &program.model_name, "traps");
        assert!(
            ok[0] > 0.9 * samples as f64,
            "{name}: {} of {samples} states evaluated",
            ok[0]
        );
        let _ = std::fs::remove_dir_all(dir);
    }
}

#[test]
fn a_long_chain_checks_its_pivots_last_and_a_failing_one_raises_no_fp_exception() {
    // A 3-D chain of point masses keeps far more values live than the
    // registers hold, so its rhs checks its pivots after its outputs
    // (optimize/checks.rs). Straight (every q = 0, the harness's first
    // state) the first joint turns nothing, its pivot is 0, and the
    // division by it must divide by its guard instead: no SIGFPE. (Nine
    // joints: the last turns about y, so only straight chains are singular.)
    let n = 9;
    let mut src = String::from(
        "fn point_chain() {\n    let N = ReferenceFrame::inertial();\n    let O = Point::fixed();\n",
    );
    let (mut frame, mut joint) = ("N".to_string(), "O".to_string());
    for i in 1..=n {
        let axis = ["x", "y", "z"][(i - 1) % 3];
        src.push_str(&format!(
            "    let q{i} = coordinate(0.1, 0.0);\n    let A{i} = {frame}.orient_axis({frame}.{axis}, q{i});\n    let P{i} = {joint}.locate(A{i}.x);\n    particle(P{i}, 1.0);\n"
        ));
        frame = format!("A{i}");
        joint = format!("P{i}");
    }
    src.push_str("    gravity(-9.81 * N.z);\n}\n");
    let dir = std::env::temp_dir().join(format!("sinew-c-traps-chain-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let program = write_model("point_chain", &src, &dir);
    let rhs = program.function(Kind::Rhs);
    let last_store = rhs
        .stmts
        .iter()
        .rposition(|s| matches!(s, Stmt::Store { .. }))
        .unwrap();
    let pivots: Vec<usize> = (0..rhs.stmts.len())
        .filter(|&i| matches!(rhs.stmts[i], Stmt::RequirePivot { .. }))
        .collect();
    assert!(!pivots.is_empty() && pivots.iter().all(|&i| i > last_store));
    let samples = 2_000;
    std::fs::write(dir.join("main.c"), trap_harness(&program, samples)).unwrap();
    let ok = build_and_run("gcc", &["-std=c99"], &dir, &program.model_name, "traps");
    // Every state but the straight one is regular.
    assert_eq!(ok[0], samples as f64);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn piecewise_branches_raise_no_fp_exception_with_traps_enabled() {
    // Both branches are straight-line code; each partial function's argument
    // is guarded where its branch is not taken (expr/subst.rs guard_branch).
    // Every branch is finite where it is taken over the harness's sweep
    // (coordinates in [−π, π], q = 0 included); untaken, each would raise
    // an exception: log(0), 1/0, sqrt(−1), asin(2), acos(−3), exp(942).
    // Traps are on from prepare: `parameters` is never taken, and at b = 0
    // its ln(b) and 1/b would trap there if they were left in prepare;
    // `on_parameters` switches on b alone (never taken at b = 0), and its
    // ln(q) would trap at q ≤ 0 if a parameter condition left it unguarded.
    let src = "fn branches() {
        let q = coordinate(0.5, 0.3);
        let p = coordinate(-0.2, 0.1);
        let a = parameter(2.0);
        let b = parameter(0.0);
        kinetic_energy(q.dt().powi(2) + p.dt().powi(2));
        output(\"parameters\", piecewise(q > 10, q * ln(b) + 1 / b, q));
        output(\"on_parameters\", piecewise(b > 0, ln(q) + ln(b), q) + piecewise(b > 0, 2 * ln(q), 1));
        let s = sqrt(q);
        output(\"shared\", piecewise(q > 0, s, 0) + piecewise(q > 0, 2 * s + 1, 1));
        output(\"logs\", piecewise(q > 0, ln(q) + 1 / q + q.powf(p), exp(q)));
        output(\"inverse\", piecewise(0.25 > p * p, asin(2 * p) + acos(p) + tan(p), sqrt(p * p - 0.25)));
        output(\"nested\", piecewise(q > 0, piecewise(p > 0, ln(p * q), sqrt(-p) / q), cosh(q) + sinh(q)));
        output(\"growth\", piecewise(q < 0.5, exp(300 * q), 0));
        potential_energy(a * piecewise(q > 0, q * ln(q), q * q));
    }";
    let dir = std::env::temp_dir().join(format!("sinew-c-traps-pw-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let program = write_model("branches", src, &dir);
    let samples = 20_000;
    std::fs::write(dir.join("main.c"), trap_harness(&program, samples)).unwrap();
    let ok = build_and_run("gcc", &["-std=c99"], &dir, "branches", "traps");
    assert!(
        ok[0] > 0.5 * samples as f64,
        "{} of {samples} states",
        ok[0]
    );
    let _ = std::fs::remove_dir_all(dir);
    // Where a branch is taken, its value is the unguarded one.
    let m = sinew_codegen::parse_model(src, "branches.rs").unwrap();
    let e = m.evaluate(&[2.0, 0.0], &[0.7, 0.3], &[0.0, 0.0]).unwrap();
    let want_logs = 0.7f64.ln() + 1.0 / 0.7 + 0.7f64.powf(0.3);
    let want_inverse = 0.6f64.asin() + 0.3f64.acos() + 0.3f64.tan();
    let want_nested = (0.3f64 * 0.7).ln();
    let e2 = m.evaluate(&[2.0, 0.0], &[0.2, -0.4], &[0.0, 0.0]).unwrap();
    assert!((e2.outputs[6] - 60f64.exp()).abs() <= 1e-14 * 60f64.exp());
    assert!((e2.outputs[5] - (0.4f64.sqrt() / 0.2)).abs() <= 1e-14);
    // Taken, the guarded parameter branch is the unguarded value.
    let e3 = m.evaluate(&[2.0, 3.0], &[11.0, 0.3], &[0.0, 0.0]).unwrap();
    assert!((e3.outputs[0] - (11.0 * 3f64.ln() + 1.0 / 3.0)).abs() <= 1e-13);
    let want_on = 11f64.ln() + 3f64.ln() + 2.0 * 11f64.ln();
    assert!((e3.outputs[1] - want_on).abs() <= 1e-13 * want_on);
    for (got, want) in [
        (e.outputs[3], want_logs),
        (e.outputs[4], want_inverse),
        (e.outputs[5], want_nested),
    ] {
        assert!(
            (got - want).abs() <= 1e-14 * want.abs().max(1.0),
            "{got} vs {want}"
        );
    }
}

#[test]
fn the_trap_harness_catches_an_unguarded_branch() {
    // Proof that the harness above can fail: a square root outside any
    // `piecewise` is nobody's branch, so nothing guards it, and at q < 0 it
    // traps.
    let src = "fn unguarded() {
        let q = coordinate(0.5, 0.0);
        kinetic_energy(q.dt().powi(2));
        output(\"y\", sqrt(q));
    }";
    let dir = std::env::temp_dir().join(format!("sinew-c-traps-self-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let program = write_model("unguarded", src, &dir);
    std::fs::write(dir.join("main.c"), trap_harness(&program, 100)).unwrap();
    let exe = dir.join("traps");
    let o = Command::new("gcc")
        .args(["-std=c99", "-O2", "-I"])
        .arg(&dir)
        .arg(dir.join("unguarded.c"))
        .arg(dir.join("main.c"))
        .args(["-lm", "-o"])
        .arg(&exe)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run = Command::new(&exe).output().unwrap();
    assert!(
        !run.status.success(),
        "the unguarded sqrt(q < 0) did not trap"
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// Every example model's generated C, compiled once per flag set in `dir`.
fn example_sources() -> Vec<(String, String)> {
    [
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
    ]
    .iter()
    .map(|n| {
        (
            n.to_string(),
            std::fs::read_to_string(support::model_path(n)).unwrap(),
        )
    })
    .collect()
}

/// Calls all six functions at ordinary, NaN, infinite and huge states and
/// inputs, and with NaN parameters; return codes are allowed, crashes and
/// undefined behaviour are not.
fn hostile_harness(p: &Program) -> String {
    let n = &p.model_name;
    let up = n.to_ascii_uppercase();
    let defaults: String = p
        .parameters
        .iter()
        .map(|(_, d)| format!("{d:?}, "))
        .collect();
    let (decls, calls) = derivative_calls(p);
    format!(
        r#"#include <math.h>
#include <stdio.h>
#include "{n}.h"
int main(void) {{
    double p[{up}_NP + 1] = {{{defaults}0.0}};
    double u[{up}_NU + 1], x[{up}_NX + 1], c[{up}_NC + 1], m[{up}_NQ * {up}_NQ + 1], f[{up}_NQ + 1], xd[{up}_NX + 1], y[{up}_NY + 1], e;
    {decls}
    const double specials[6] = {{NAN, INFINITY, -INFINITY, 1e300, -1e-300, 0.0}};
    int k, i, rc = 0, violated = 0;
    for (k = 0; k < 400; ++k) {{
        for (i = 0; i < {up}_NX; ++i) x[i] = (k % 7 == 0) ? specials[(k / 7 + i) % 6] : fmod(k * 0.7548776662466927 + i * 0.5698402909980532, 1.0) * 6.0 - 3.0;
        for (i = 0; i < {up}_NU; ++i) u[i] = (k % 11 == 0) ? specials[(k + i) % 6] : 0.5;
        if (k == 399) for (i = 0; i < {up}_NP; ++i) p[i] = NAN;
        rc |= {n}_check_parameters(p, &violated);
        {n}_prepare(p, c);
        rc |= {n}_mass_matrix(x, c, m);
        rc |= {n}_forcing(x, u, c, f);
        rc |= {n}_rhs(0.0, x, u, c, xd);
        {calls}
        rc |= {n}_energy(x, c, &e);
        rc |= {n}_outputs(x, u, c, y);
    }}
    printf("%d\n", rc);
    return 0;
}}
"#
    )
}

#[test]
fn example_models_run_clean_under_address_and_undefined_sanitizers() {
    for (name, src) in example_sources() {
        let dir = std::env::temp_dir().join(format!("sinew-c-asan-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let program = write_model(&name, &src, &dir);
        std::fs::write(dir.join("main.c"), hostile_harness(&program)).unwrap();
        let out = build_and_run(
            "gcc",
            &[
                "-std=c99",
                "-g",
                "-fsanitize=address,undefined",
                "-fno-sanitize-recover=all",
            ],
            &dir,
            &program.model_name,
            "asan",
        );
        // Some states fail with a code (NaN in, singular M): they must.
        assert!(
            out[0] != 0.0,
            "{name}: the hostile states returned no error code"
        );
        let _ = std::fs::remove_dir_all(dir);
    }
}

#[test]
fn the_generated_c_has_no_mutable_global_state_and_threads_agree() {
    for (name, src) in example_sources() {
        let model = sinew_codegen::parse_model(&src, &format!("{name}.rs")).unwrap();
        let program = Program::build(&model);
        let (_, c) = sinew_codegen::emit::c::emit(&program);
        for line in c.lines().filter(|l| l.trim_start().starts_with("static ")) {
            // Constant tables and functions (a definition's line ends in
            // its opening brace); nothing else may be static.
            let function = line.contains('(') && line.trim_end().ends_with(") {");
            assert!(
                line.contains("static const ") || function,
                "{name}: mutable static state: {line}"
            );
        }
    }
    // Four threads evaluating the seed's rhs over the same states get the
    // single-threaded answers bit for bit.
    let name = "sphere_muscle";
    let dir = std::env::temp_dir().join(format!("sinew-c-threads-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = std::fs::read_to_string(support::model_path(name)).unwrap();
    let program = write_model(name, &src, &dir);
    let defaults: String = program
        .parameters
        .iter()
        .map(|(_, d)| format!("{d:?}, "))
        .collect();
    std::fs::write(
        dir.join("main.c"),
        format!(
            r#"#include <pthread.h>
#include <stdio.h>
#include <math.h>
#include "sphere_muscle.h"
#define N 20000
static double want[N][4];
static double cst[SPHERE_MUSCLE_NC];
static void state(int k, double *x) {{ int i; for (i = 0; i < 4; ++i) x[i] = 0.3 + fmod(k * 0.618 + i * 0.414, 1.0) * 2.0; }}
static void *work(void *arg) {{
    long bad = 0; int k, i; double x[4], xd[4];
    (void)arg;
    for (k = 0; k < N; ++k) {{
        state(k, x);
        sphere_muscle_rhs(0.0, x, NULL, cst, xd);
        for (i = 0; i < 4; ++i) bad += xd[i] != want[k][i];
    }}
    return (void *)bad;
}}
int main(void) {{
    const double p[SPHERE_MUSCLE_NP] = {{{defaults}}};
    pthread_t th[4]; int k, t; long bad = 0; double x[4];
    sphere_muscle_prepare(p, cst);
    for (k = 0; k < N; ++k) {{ state(k, x); sphere_muscle_rhs(0.0, x, NULL, cst, want[k]); }}
    for (t = 0; t < 4; ++t) pthread_create(&th[t], NULL, work, NULL);
    for (t = 0; t < 4; ++t) {{ void *r; pthread_join(th[t], &r); bad += (long)r; }}
    printf("%ld\n", bad);
    return 0;
}}
"#
        ),
    )
    .unwrap();
    let out = build_and_run("gcc", &["-std=gnu99", "-pthread"], &dir, name, "threads");
    assert_eq!(
        out,
        [0.0],
        "threads disagree with the single-threaded answers"
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn example_models_agree_at_o0_and_under_fast_math_with_gcc_and_clang() {
    // An embedder's flags: -O0 computes what -O2 does (1e-14), -O3
    // -ffast-math (reassociation, no NaN/inf guarantees) stays within 1e-9.
    let clang = clang_available();
    for (name, src) in example_sources() {
        let dir = std::env::temp_dir().join(format!("sinew-c-flags-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let program = write_model(&name, &src, &dir);
        let model = &program.model_name;
        let want = build_and_run("gcc", &["-std=c99"], &dir, model, "ref");
        let mut runs = vec![
            (
                "gcc -O0",
                build_and_run("gcc", &["-std=c99", "-O0"], &dir, model, "o0"),
                1e-14,
            ),
            (
                "gcc -O3 -ffast-math",
                build_and_run(
                    "gcc",
                    &["-std=c99", "-O3", "-ffast-math"],
                    &dir,
                    model,
                    "fast",
                ),
                1e-9,
            ),
        ];
        if clang {
            runs.push((
                "clang -O0",
                build_and_run("clang", &["-std=c99", "-O0"], &dir, model, "clang0"),
                1e-14,
            ));
            runs.push((
                "clang -O3 -ffast-math",
                build_and_run(
                    "clang",
                    &["-std=c99", "-O3", "-ffast-math"],
                    &dir,
                    model,
                    "clangfast",
                ),
                1e-9,
            ));
        }
        for (flags, got, tol) in runs {
            assert_eq!(got.len(), want.len());
            for (a, b) in got.iter().zip(&want) {
                assert!(
                    (a - b).abs() <= tol * b.abs().max(1.0),
                    "{name} with {flags}: {a} vs {b}"
                );
            }
        }
        let _ = std::fs::remove_dir_all(dir);
    }
}

/// Whether gcc can build 32-bit x86 programs (gcc-multilib); a missing
/// multilib fails the test unless SINEW_NO_M32=1 says to skip it visibly.
fn m32_available() -> bool {
    let dir = std::env::temp_dir().join(format!("sinew-m32-probe-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("probe.c"),
        "#include <math.h>\nint main(void) { return (int)sqrt(0.0); }\n",
    )
    .unwrap();
    let ok = Command::new("gcc")
        .args(["-m32", "-o"])
        .arg(dir.join("probe"))
        .arg(dir.join("probe.c"))
        .arg("-lm")
        .output()
        .is_ok_and(|o| o.status.success());
    let _ = std::fs::remove_dir_all(dir);
    if ok {
        return true;
    }
    if std::env::var_os("SINEW_NO_M32").is_some_and(|v| v == "1") {
        eprintln!(
            "warning: gcc cannot build -m32 (gcc-multilib); its builds are skipped (SINEW_NO_M32=1)"
        );
        return false;
    }
    panic!(
        "gcc cannot build -m32: install Debian's `gcc-multilib`, or set SINEW_NO_M32=1 to skip visibly"
    );
}

#[test]
fn example_models_agree_on_32_bit_x87_and_sse() {
    // -m32 evaluates in x87's 80-bit registers (FLT_EVAL_METHOD = 2): the
    // kernel's rounding trick cannot work there, so the C takes libm's sin
    // and cos; results stay within 1e-12 of the 64-bit build (1e-9 with
    // -ffast-math).
    if !m32_available() {
        return;
    }
    for (name, src) in example_sources() {
        let dir = std::env::temp_dir().join(format!("sinew-c-m32-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let program = write_model(&name, &src, &dir);
        let model = &program.model_name;
        let want = build_and_run("gcc", &["-std=c99"], &dir, model, "ref");
        for (flags, tol) in [
            (vec!["-std=c99", "-m32"], 1e-12),
            (vec!["-std=c99", "-m32", "-msse2", "-mfpmath=sse"], 1e-12),
            (vec!["-std=c99", "-m32", "-O3", "-ffast-math"], 1e-9),
        ] {
            let got = build_and_run("gcc", &flags, &dir, model, "m32");
            assert_eq!(got.len(), want.len());
            for (a, b) in got.iter().zip(&want) {
                assert!(
                    (a - b).abs() <= tol * b.abs().max(1.0),
                    "{name} with {flags:?}: {a} vs {b}"
                );
            }
        }
        let _ = std::fs::remove_dir_all(dir);
    }
}

#[test]
fn the_error_codes_survive_finite_math_only_and_fast_math() {
    // Under -ffinite-math-only (implied by -ffast-math and -Ofast) the
    // compiler folds isfinite() to true; the generated checks test the bits.
    let dir = std::env::temp_dir().join(format!("sinew-c-finite-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = std::fs::read_to_string(support::model_path("sphere_muscle")).unwrap();
    let program = write_model("sphere_muscle", &src, &dir);
    let main = r#"#include <math.h>
#include <stdio.h>
#include <string.h>
#include "sphere_muscle.h"
static double from_bits(unsigned long long b) { double d; memcpy(&d, &b, sizeof d); return d; }
int main(void) {
    double p[SPHERE_MUSCLE_NP] = {0}, c[SPHERE_MUSCLE_NC], xd[SPHERE_MUSCLE_NX], jac[SPHERE_MUSCLE_NX * SPHERE_MUSCLE_NX], e;
    double x[SPHERE_MUSCLE_NX] = {1.2, 0.1, 0.5, 0.2};
    int violated = -1;
    const double defaults[SPHERE_MUSCLE_NP] = {DEFAULTS};
    memcpy(p, defaults, sizeof p);
    sphere_muscle_prepare(p, c);
    printf("%d\n", sphere_muscle_rhs(0.0, x, NULL, c, xd));
    x[0] = 0.0; /* a pole: M is singular */
    printf("%d\n", sphere_muscle_rhs(0.0, x, NULL, c, xd));
    printf("%d\n", sphere_muscle_jacobian(0.0, x, NULL, c, jac));
    x[0] = 1.2; x[3] = 1e200; /* the speeds' squares overflow */
    printf("%d\n", sphere_muscle_rhs(0.0, x, NULL, c, xd));
    printf("%d\n", sphere_muscle_energy(x, c, &e));
    x[3] = 0.2; x[1] = from_bits(0x7ff8000000000000ULL); /* NaN */
    printf("%d\n", sphere_muscle_rhs(0.0, x, NULL, c, xd));
    p[0] = -1.0; /* R > 0 broken */
    printf("%d\n", sphere_muscle_check_parameters(p, &violated));
    printf("%d\n", violated);
    return 0;
}
"#;
    let defaults: Vec<String> = program
        .parameters
        .iter()
        .map(|(_, d)| format!("{d:?}"))
        .collect();
    std::fs::write(
        dir.join("main.c"),
        main.replace("DEFAULTS", &defaults.join(", ")),
    )
    .unwrap();
    assert_eq!(program.parameters[0].0, "R");
    let want: Vec<f64> = vec![0.0, 1.0, 1.0, 2.0, 2.0, 2.0, 3.0, 0.0];
    let mut builds = vec![
        ("gcc", vec!["-std=c99", "-ffinite-math-only"]),
        ("gcc", vec!["-std=c99", "-O3", "-ffast-math"]),
        ("gcc", vec!["-std=gnu99", "-Ofast"]),
    ];
    if clang_available() {
        builds.push(("clang", vec!["-std=c99", "-ffinite-math-only"]));
        builds.push(("clang", vec!["-std=c99", "-Ofast", "-Wno-deprecated"]));
    }
    for (k, (cc, flags)) in builds.iter().enumerate() {
        let got = build_and_run(cc, flags, &dir, "sphere_muscle", &format!("fm{k}"));
        assert_eq!(got, want, "{cc} {flags:?}");
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_product_the_solve_reuses_carries_its_sign_in_its_constant() {
    // −4·x as (−4)·x, −c·t for a negated temporary t as c'·t with c' = −c:
    // no `t1 = −t0` before the solve reads the value. Session 11's sign
    // handling had left one in these three rhs.
    for name in ["spring", "sphere_muscle", "elbow_muscles"] {
        let src = std::fs::read_to_string(support::model_path(name)).unwrap();
        let program = Program::build(&sinew_codegen::parse_model(&src, "m.rs").unwrap());
        let negations: Vec<&Stmt> = program
            .function(Kind::Rhs)
            .stmts
            .iter()
            .filter(|s| matches!(s, Stmt::Let { value: Expr::Neg(x), .. } if matches!(**x, Expr::Var(_))))
            .collect();
        assert!(negations.is_empty(), "{name}: {negations:?}");
    }
}

#[test]
fn a_constant_and_its_negation_share_one_entry_of_c() {
    // The sign of a parameter-only factor goes to its term: c·x and −c·x
    // read one entry of c. (A value the solve reuses keeps its sign in its
    // constant instead, where it costs no negation: the seed's −p₀ is such
    // an entry, 21 rather than 20.) Before, these models' prepare filled 37,
    // 31 and 23 entries, among them p₃ and −p₃.
    for (name, most) in [
        ("double_pendulum", 28),
        ("rigid_body_3d", 20),
        ("sphere_muscle", 21),
    ] {
        let src = std::fs::read_to_string(support::model_path(name)).unwrap();
        let program = Program::build(&sinew_codegen::parse_model(&src, "m.rs").unwrap());
        assert!(program.nc <= most, "{name}: {} entries of c", program.nc);
    }
}
