//! The `sinew` binary: show and eval, exit codes and messages.

mod support;

use std::io::Write;
use std::process::{Command, Stdio};

fn sinew(args: &[&str], stdin: &str) -> (i32, String, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_sinew"))
        .args(args)
        .current_dir(support::root())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("sinew runs");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(stdin.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

#[test]
fn show_prints_the_seed() {
    let (code, out, _) = sinew(&["show", "examples/models/sphere_muscle.rs"], "");
    assert_eq!(code, 0);
    assert!(out.contains("  theta  initial value 1.2, initial speed 0.5"));
    assert!(out.contains("  R = 1\n"));
    // SymPy (simplified): R**2*m*(sin(theta(t))**2*Derivative(phi(t), t)**2 + Derivative(theta(t), t)**2)/2
    assert!(out.contains("T = R**2*m*Derivative(theta(t), t)**2/2 + R**2*m*sin(theta(t))**2*Derivative(phi(t), t)**2/2\n"), "{out}");
    assert!(out.contains("Derivative(theta(t), t)"));
    assert!(out.contains("  L_tot = R*acos("));
    assert!(out.contains("M[1,1] = "));
    assert!(out.contains("f[1] = "));
}

#[test]
fn show_latex() {
    let (code, out, _) = sinew(&["show", "--latex", "examples/models/sphere_muscle.rs"], "");
    assert_eq!(code, 0);
    assert!(out.contains("\\dot{\\theta}"), "{out}");
    assert!(out.contains("\\operatorname{acos}"), "{out}");
}

#[test]
fn missing_file_exits_2_with_one_line() {
    let (code, out, err) = sinew(&["show", "no/such/model.rs"], "");
    assert_eq!(code, 2);
    assert!(out.is_empty());
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("no/such/model.rs: error: "), "{err}");
}

#[test]
fn bad_model_exits_2_with_the_location() {
    let dir = std::env::temp_dir().join(format!("sinew-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("bad.rs");
    std::fs::write(
        &p,
        "fn bad() {\n    let q = coordinate(0.0, 0.0);\n    let x = q / 0;\n}\n",
    )
    .unwrap();
    let ps = p.to_str().unwrap();
    let (code, _, err) = sinew(&["eval", ps], "");
    assert_eq!(code, 2);
    assert!(
        err.starts_with(&format!("{ps}:3:17: error: division by zero")),
        "{err}"
    );
}

#[test]
fn eval_answers_each_line_and_reports_bad_ones() {
    let input = concat!(
        "{\"q\":[1.2,0.4],\"qd\":[0.5,-0.8]}\n",
        "{\"q\":[1.2],\"qd\":[0.5,-0.8]}\n",
        "not json\n",
        "{\"q\":[1.0,0.3],\"qd\":[0.0,0.0],\"params\":{\"R\":1.1,\"k\":30}}\n",
        "{\"q\":[1.0,0.3],\"qd\":[0.0,0.0],\"params\":{\"Q\":1}}\n",
        "{\"q\":[0.0,0.3],\"qd\":[0.0,0.0]}\n",
    );
    let (code, out, _) = sinew(&["eval", "examples/models/sphere_muscle.rs"], input);
    assert_eq!(code, 1);
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 6);
    assert!(lines[0]["M"][0][0].as_f64().is_some());
    assert!(lines[0]["outputs"]["L_tot"].as_f64().unwrap() > 0.0);
    assert!(
        lines[1]["error"]
            .as_str()
            .unwrap()
            .starts_with("line 2: \"q\" has 1 values")
    );
    assert!(
        lines[2]["error"]
            .as_str()
            .unwrap()
            .starts_with("line 3: invalid JSON")
    );
    assert!(lines[3]["qdd"][1].as_f64().is_some());
    assert!(
        lines[4]["error"]
            .as_str()
            .unwrap()
            .contains("unknown parameter \"Q\"")
    );
    // θ = 0 is the pole: M = diag(mR², 0) is singular.
    assert!(
        lines[5]["error"].as_str().unwrap().contains("singular"),
        "{}",
        lines[5]
    );
}

#[test]
fn eval_refuses_a_violated_constraint() {
    let (code, out, _) = sinew(
        &["eval", "examples/models/sphere_muscle.rs"],
        "{\"q\":[1.0,0.3],\"qd\":[0.0,0.0],\"params\":{\"Ax\":0.1,\"Ay\":0.1,\"Az\":0.1}}\n",
    );
    assert_eq!(code, 1);
    assert!(
        out.contains("constraint violated: Ax * Ax + Ay * Ay + Az * Az > R * R"),
        "{out}"
    );
}
