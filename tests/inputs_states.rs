//! Inputs u and first-order states z: the language, their order, the
//! evaluator, the generated code (ABI 3: x = [q; q̇; z], functions take u)
//! and their errors.

mod support;

use sinew_codegen::optimize::tape::{Registers, Tape};
use sinew_codegen::optimize::{Kind, Program};
use sinew_codegen::parse_model;

const SRC: &str = "fn act() {
    let q = coordinate(0.1, 0.2);
    let tau = input(\"tau\", 0.5);
    let e = input(\"e\", 0.2);
    let a = state(0.3);
    let s = state(1.0, -2.0 * tau + q);
    rate(a, (e - a) / 0.015);
    let k = parameter(3.0);
    let N = ReferenceFrame::inertial();
    let B = N.orient_axis(N.z, q);
    rigid_body(Point::fixed(), B, 1.0, inertia(B, 1.0, 1.0, 2.0));
    torque(B, (tau + k * a - s) * N.z);
    output(\"drive\", tau + k * a - s);
}";

#[test]
fn states_and_inputs_come_in_declaration_order_with_their_defaults() {
    let m = parse_model(SRC, "act.rs").unwrap();
    let names = |v: Vec<&str>| v.join(",");
    assert_eq!(
        names(m.states.iter().map(|z| z.name.as_str()).collect()),
        "a,s"
    );
    assert_eq!(m.initial_states(), [0.3, 1.0]);
    assert_eq!(
        names(m.inputs.iter().map(|u| u.name.as_str()).collect()),
        "tau,e"
    );
    assert_eq!(m.default_inputs(), [0.5, 0.2]);
    let ev = m.evaluator();
    let (q, qd, z, u) = ([0.4], [0.1], [0.25, 0.7], [1.5, 0.9]);
    let e = ev.evaluate_with(&[3.0], &q, &qd, &z, &u).unwrap();
    let near = |got: &[f64], want: &[f64]| {
        assert_eq!(got.len(), want.len());
        for (a, b) in got.iter().zip(want) {
            assert!(
                (a - b).abs() <= 1e-14 * b.abs().max(1.0),
                "{got:?} vs {want:?}"
            );
        }
    };
    let drive = 1.5 + 3.0 * 0.25 - 0.7;
    near(&e.forcing, &[drive]);
    near(&e.qdd, &[drive / 2.0]);
    near(&e.zdot, &[(0.9 - 0.25) / 0.015, -2.0 * 1.5 + 0.4]);
    near(&e.outputs, &[drive]);
    // Without z and u: the initial states and the input defaults.
    let d = ev.evaluate(&[3.0], &q, &qd).unwrap();
    near(&d.zdot, &[(0.2 - 0.3) / 0.015, -2.0 * 0.5 + 0.4]);
}

#[test]
fn the_generated_functions_take_the_inputs_and_extend_the_state() {
    let m = parse_model(SRC, "act.rs").unwrap();
    let program = Program::build(&m);
    assert_eq!(
        (program.nq, program.nz, program.nu, program.nx()),
        (1, 2, 2, 4)
    );
    let tape = Tape::new(&program);
    let mut regs = Registers::default();
    let mut c = vec![0.0; program.nc];
    tape.run(Kind::Prepare, &[], &[], &[], &[3.0], &mut c, &mut regs)
        .unwrap();
    let x = [0.4, 0.1, 0.25, 0.7];
    let u = [1.5, 0.9];
    let mut xd = [0.0; 4];
    tape.run_state(Kind::Rhs, &x, &u, &c, &[], &mut xd, &mut regs)
        .unwrap();
    let want = m
        .evaluator()
        .evaluate_with(&[3.0], &x[..1], &x[1..2], &x[2..], &u)
        .unwrap();
    assert_eq!(xd[0], 0.1);
    assert!((xd[1] - want.qdd[0]).abs() <= 1e-15);
    for (a, b) in xd[2..].iter().zip(&want.zdot) {
        assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{a} vs {b}");
    }
    let text = |ext: &str| {
        sinew_codegen::builder::render(&program, true, true, true)
            .into_iter()
            .find(|(e, _)| *e == ext)
            .unwrap()
            .1
    };
    let h = text("h");
    for needle in [
        "#define ACT_NZ 2",
        "#define ACT_NU 2",
        "#define ACT_NX 4",
        "#define ACT_Z_a 0",
        "#define ACT_U_e 1",
        "#define ACT_ABI_VERSION 5u",
        "int act_rhs(double t, const double *ACT_RESTRICT x, const double *ACT_RESTRICT u,",
    ] {
        assert!(h.contains(needle), "the header lacks `{needle}`:\n{h}");
    }
    let manifest: serde_json::Value = serde_json::from_str(&text("json")).unwrap();
    assert_eq!(manifest["states"][1]["name"], "s");
    assert_eq!(manifest["states"][0]["initial"], 0.3);
    assert_eq!(manifest["inputs"][0]["name"], "tau");
    assert_eq!(manifest["inputs"][0]["default"], 0.5);
    assert_eq!(manifest["sizes"]["nu"], 2);
}

fn error(body: &str) -> String {
    let src = format!(
        "fn m() {{\n    let q = coordinate(0.1, 0.0);\n    let N = ReferenceFrame::inertial();\n    let O = Point::fixed();\n{body}\n}}\n"
    );
    match parse_model(&src, "m.rs") {
        Ok(_) => panic!("expected an error for:\n{body}"),
        Err(d) => d.headline(),
    }
}

#[test]
fn misuse_of_states_and_inputs_is_a_clear_error() {
    let body =
        "    let B = N.orient_axis(N.z, q);\n    rigid_body(O, B, 1.0, inertia(B, 1.0, 1.0, 1.0));";
    for (extra, at, fragment) in [
        (
            "    let a = state(0.0);",
            "7:13",
            "the state `a` has no rate",
        ),
        (
            "    let a = state(0.0, 1.0);\n    rate(a, 2.0);",
            "8:13",
            "the state `a` already has a rate",
        ),
        ("    rate(q, 1.0);", "7:10", "expected a first-order state"),
        (
            "    let u = input(\"u\", 0.0);\n    let w = input(\"u\", 1.0);",
            "8:19",
            "the name `u` is already taken",
        ),
        (
            "    let u = input(\"q\", 0.0);",
            "7:19",
            "the name `q` is already taken",
        ),
        (
            "    let u = input(\"a b\", 0.0);",
            "7:19",
            "input name `a b` must be an identifier",
        ),
        ("    let u = input(u, 0.0);", "7:19", "a string literal"),
        (
            "    let u = input(\"u\", 0.0);\n    let P = O.locate(u * N.x);",
            "8:22",
            "a position may not depend on inputs or first-order states",
        ),
        (
            "    let u = input(\"u\", 0.0);\n    let C = N.orient_axis(N.x, u);",
            "8:32",
            "an orientation may not depend on inputs",
        ),
        (
            "    let a = state(0.0, 1.0);\n    kinetic_energy(a * q.dt().powi(2));",
            "8:20",
            "a kinetic energy may not depend",
        ),
        (
            "    let a = state(0.0, 1.0);\n    let v = (a * q).dt();",
            "8:21",
            "an expression differentiated in time may not depend",
        ),
        (
            "    let x = state(0.0, q.dt().dt());",
            "7:24",
            "a rate may not depend on accelerations",
        ),
        (
            "    let x = 1 + input(\"u\", 0.0);",
            "7:17",
            "must be the whole value of a `let`",
        ),
    ] {
        let h = error(&format!("{body}\n{extra}"));
        assert!(
            h.starts_with(&format!("m.rs:{at}: error: ")),
            "wrong location in `{h}` (expected {at}) for:\n{extra}"
        );
        assert!(h.contains(fragment), "`{h}` does not say `{fragment}`");
    }
}

#[test]
fn the_cli_simulates_with_inputs_and_writes_the_states() {
    let dir = std::env::temp_dir().join(format!("sinew-inputs-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let model = support::model_path("driven_pendulum");
    let csv = dir.join("command.csv");
    std::fs::write(&csv, "t,command\n0,0\n0.5,2\n1,2\n").unwrap();
    let run = |extra: &[&str], out: &str| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_sinew"))
            .arg("simulate")
            .arg(&model)
            .args(["--t-end", "1", "--dt-out", "0.1", "--out"])
            .arg(dir.join(out))
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(dir.join(out).join("trajectory.csv")).unwrap();
        let mut lines = text.lines();
        let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        (head, rows)
    };
    let (head, rows) = run(&["--input", "command=1.5"], "const");
    assert_eq!(head[..4], ["t", "theta", "theta_dot", "tau"]);
    // τ̇ = (u − τ)/T: τ(t) = 1.5 (1 − e^{−t/T}) exactly.
    for r in &rows {
        let want = 1.5 * (1.0 - (-r[0] / 0.05).exp());
        assert!(
            (r[3] - want).abs() <= 1e-8,
            "t = {}: τ = {} vs {want}",
            r[0],
            r[3]
        );
    }
    let (_, ramp) = run(&["--input-csv", csv.to_str().unwrap()], "table");
    // τ follows the ramp u = 4t with lag T: τ = 4(t − T(1 − e^{−t/T})) for t ≤ 0.5.
    for r in ramp.iter().filter(|r| r[0] <= 0.5) {
        let t = r[0];
        let want = 4.0 * (t - 0.05 * (1.0 - (-t / 0.05).exp()));
        assert!(
            (r[3] - want).abs() <= 1e-7,
            "t = {t}: τ = {} vs {want}",
            r[3]
        );
    }
    for (args, needle) in [
        (vec!["--input", "cmd=1"], "--input: unknown name `cmd`"),
        (
            vec!["--input-csv", "/nonexistent.csv"],
            "--input-csv /nonexistent.csv",
        ),
    ] {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_sinew"))
            .arg("simulate")
            .arg(&model)
            .args(["--t-end", "0.1", "--out"])
            .arg(dir.join("bad"))
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains(needle), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
    }
    let bad = dir.join("bad.csv");
    for (text, needle) in [
        ("command\n1\n", "no column `t`"),
        ("t,thrust\n0,1\n", "column `thrust` is not an input"),
        ("t,command\n0,1\n0,2\n", "times must increase"),
        ("t,command\n0,x\n", "`x` is not a number"),
    ] {
        std::fs::write(&bad, text).unwrap();
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_sinew"))
            .arg("simulate")
            .arg(&model)
            .args(["--t-end", "0.1", "--out"])
            .arg(dir.join("bad"))
            .arg("--input-csv")
            .arg(&bad)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains(needle), "{err}");
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn eval_reads_z_and_u_and_answers_zdot() {
    let model = support::model_path("driven_pendulum");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_sinew"))
        .arg("eval")
        .arg(&model)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    use std::io::Write;
    child
        .stdin
        .take()
        .unwrap()
        .write_all(b"{\"q\":[0.2],\"qd\":[0.0],\"z\":[0.5],\"u\":[1.0]}\n{\"q\":[0.2],\"qd\":[0.0]}\n{\"q\":[0.2],\"qd\":[0.0],\"z\":[1,2]}\n")
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines[0]["zdot"][0].as_f64().unwrap(), (1.0 - 0.5) / 0.05);
    assert_eq!(lines[1]["zdot"][0].as_f64().unwrap(), 0.0);
    assert!(
        lines[2]["error"]
            .as_str()
            .unwrap()
            .contains("\"z\" has 2 values; the model has 1 first-order states")
    );
    assert_eq!(out.status.code(), Some(1));
}
