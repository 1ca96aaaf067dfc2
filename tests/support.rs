//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;

/// The repository root (tests live in the top-level tests/ folder).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

pub fn model_path(name: &str) -> PathBuf {
    root().join("examples/models").join(format!("{name}.rs"))
}

pub fn load_model(name: &str) -> sinew_codegen::Model {
    sinew_codegen::parse_model_file(model_path(name)).unwrap_or_else(|e| panic!("{e}"))
}

pub fn fixture(name: &str) -> serde_json::Value {
    let p = root().join("tests/reference").join(format!("{name}.json"));
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).expect("fixture is JSON")
}

/// |got − want| ≤ tol·max(1, |want|).
pub fn close(got: f64, want: f64, tol: f64) -> bool {
    (got - want).abs() <= tol * want.abs().max(1.0)
}

/// A small xorshift generator, so random tests are reproducible.
pub struct Rng(pub u64);
impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// A random tree model: revolute joints about random (also oblique) axes of
/// the parent frame, sliders along random directions, a point on a sphere
/// (two coordinates in one location), particles and rigid bodies with full
/// inertias at offsets mixing the parent's and the child's frames, gravity,
/// a spring, a damper, a force and a torque.
pub fn random_tree(seed: u64) -> String {
    let mut rng = Rng(seed.wrapping_mul(0x2545_f491_4f6c_dd1d) | 1);
    let mut pick = |n: usize| (rng.next() * n as f64) as usize % n;
    let mut s = String::from("fn random_tree() {\n");
    let mut body =
        String::from("    let N = ReferenceFrame::inertial();\n    let O = Point::fixed();\n");
    // (frame, point) of each link; link 0 is the ground.
    let mut links: Vec<(String, String)> = vec![("N".into(), "O".into())];
    let mut nq = 0;
    let n_links = 2 + pick(3);
    let axes = ["x", "y", "z"];
    for k in 1..=n_links {
        let (pf, pp) = links[pick(links.len())].clone();
        let (f, p) = (format!("F{k}"), format!("P{k}"));
        match pick(5) {
            0 => {
                // A slider: the point moves along a direction of the parent frame.
                nq += 1;
                s += &format!(
                    "    let q{nq} = coordinate(0.{}, 0.{});\n",
                    1 + pick(8),
                    pick(9)
                );
                let ax = axes[pick(3)];
                body += &format!("    let {f} = {pf}.orient_axis({pf}.z, 0.3);\n");
                body += &format!("    let {p} = {pp}.locate(q{nq} * {pf}.{ax} + 0.2 * {pf}.y);\n");
            }
            1 => {
                // A point on a sphere about the parent point: two coordinates.
                nq += 2;
                let (a, b) = (nq - 1, nq);
                s += &format!("    let q{a} = coordinate(0.{}, 0.2);\n", 3 + pick(5));
                s += &format!("    let q{b} = coordinate(0.{}, -0.1);\n", 1 + pick(8));
                body += &format!("    let {f} = {pf}.orient_axis({pf}.x, 0.0);\n");
                body += &format!(
                    "    let {p} = {pp}.locate(0.5 * sin(q{a}) * cos(q{b}) * {pf}.x + 0.5 * sin(q{a}) * sin(q{b}) * {pf}.y + 0.5 * cos(q{a}) * {pf}.z);\n"
                );
            }
            kind => {
                // A revolute joint; the child's point in both frames.
                nq += 1;
                s += &format!(
                    "    let q{nq} = coordinate(0.{}, 0.{});\n",
                    1 + pick(8),
                    pick(9)
                );
                let axis = if kind == 2 {
                    format!("{pf}.x + 2 * {pf}.z")
                } else {
                    format!("{pf}.{}", axes[pick(3)])
                };
                body += &format!("    let {f} = {pf}.orient_axis({axis}, q{nq});\n");
                body += &format!(
                    "    let {p} = {pp}.locate(0.1 * {pf}.{} + 0.6 * {f}.{} + 0.1 * {f}.{});\n",
                    axes[pick(3)],
                    axes[pick(3)],
                    axes[pick(3)]
                );
            }
        }
        if pick(2) == 0 {
            body += &format!("    particle({p}, {}.5);\n", 1 + pick(3));
        } else {
            body += &format!(
                "    rigid_body({p}.locate(0.2 * {f}.x), {f}, 1.5, inertia({f}, 0.3, 0.4, 0.5, 0.05, -0.03, 0.02));\n"
            );
        }
        links.push((f, p));
    }
    s += &body;
    s += "    gravity(-9.81 * N.z);\n";
    let (a, b) = (&links[1].1, &links[links.len() - 1].1);
    s += &format!(
        "    let L = {a}.pos_from(O.locate(N.x + N.y)).magnitude() + {b}.pos_from(O).magnitude();\n"
    );
    s += "    linear_spring(10, L, 1);\n    linear_damper(0.2, L);\n";
    s += &format!("    force({b}, 0.5 * N.y);\n");
    s += &format!("    torque({}, -0.1 * N.z);\n", links[1].0);
    s += "    output(L);\n}\n";
    s
}

/// Whether `tool --version` runs.
pub fn have(tool: &str) -> bool {
    Command::new(tool)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Whether to build with clang too. Missing clang is a failure unless
/// `SINEW_NO_CLANG=1` says it could not be installed (.ci/run installs it
/// and sets that, with a message, only when the install fails).
pub fn clang_available() -> bool {
    if have("clang") {
        return true;
    }
    if std::env::var_os("SINEW_NO_CLANG").is_some_and(|v| v == "1") {
        eprintln!("warning: clang is not installed; its builds are skipped (SINEW_NO_CLANG=1)");
        return false;
    }
    panic!(
        "clang is not installed: install Debian's `clang`, or set SINEW_NO_CLANG=1 to skip its builds visibly"
    );
}

/// Compiles `dir/<model>.c` and `dir/main.c` with `compiler`, warnings as
/// errors, and `flags` (the last -O among them wins), runs the program and
/// returns what it printed.
pub fn compile_and_run(
    compiler: &str,
    flags: &[&str],
    dir: &std::path::Path,
    model: &str,
    exe: &str,
) -> String {
    let out = dir.join(exe);
    let o = Command::new(compiler)
        .args(["-Wall", "-Wextra", "-Werror"])
        .args(flags)
        .arg("-I")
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
    assert!(
        run.status.success(),
        "{model} {compiler} {flags:?}: {exe} failed"
    );
    String::from_utf8(run.stdout).unwrap()
}
