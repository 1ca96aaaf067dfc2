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

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("sinew-sim-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn simulate_writes_the_trajectory_and_a_summary() {
    let dir = temp_dir("default");
    let (code, out, err) = sinew(
        &[
            "simulate",
            "examples/models/sphere_muscle.rs",
            "--out",
            dir.to_str().unwrap(),
        ],
        "",
    );
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("sphere_muscle: t = 0..10 s, "), "{out}");
    assert!(
        out.contains("rhs evaluations, max relative energy drift"),
        "{out}"
    );
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("t,theta,phi,theta_dot,phi_dot,L_tot,energy")
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 1001);
    assert_eq!(rows[0][..5], [0.0, 1.2, 0.4, 0.5, -0.8]);
    assert_eq!(rows[1000][0], 10.0);
    for plot in ["coordinates", "energy_drift", "output_L_tot"] {
        let svg = std::fs::read_to_string(dir.join(format!("{plot}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("<polyline"),
            "{plot}"
        );
        // A PNG of the same chart: the signature, then a 900×450 header.
        let png = std::fs::read(dir.join(format!("{plot}.png"))).unwrap();
        assert_eq!(png[..8], *b"\x89PNG\r\n\x1a\n", "{plot}");
        assert_eq!(png[16..24], [0, 0, 3, 132, 0, 0, 1, 194], "{plot}");
    }
    // The picture of the sphere, the points and the measured path.
    let svg = std::fs::read_to_string(dir.join("picture.svg")).unwrap();
    for label in [
        ">\nA\n<",
        ">\nB\n<",
        ">\nP\n<",
        ">\nTA\n<",
        ">\nTB\n<",
        "t = 10.000 s",
    ] {
        assert!(svg.contains(label), "picture lacks {label}");
    }
    assert!(
        std::fs::read(dir.join("picture.png"))
            .unwrap()
            .starts_with(b"\x89PNG")
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn seed_energy_drift_is_below_1e_9_at_tight_tolerances() {
    let dir = temp_dir("drift");
    let (code, _, err) = sinew(
        &[
            "simulate",
            "examples/models/sphere_muscle.rs",
            "--rtol",
            "1e-12",
            "--atol",
            "1e-12",
            "--out",
            dir.to_str().unwrap(),
        ],
        "",
    );
    assert_eq!(code, 0, "{err}");
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let energy: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.rsplit(',').next().unwrap().parse().unwrap())
        .collect();
    let drift = energy
        .iter()
        .map(|e| (e - energy[0]).abs() / energy[0].abs())
        .fold(0.0, f64::max);
    assert!(drift <= 1e-9, "drift {drift}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn simulate_reports_bad_input_in_one_line() {
    let dir = temp_dir("bad");
    let d = dir.to_str().unwrap();
    for (args, says) in [
        (vec!["--init", "theta=0"], "singular"),
        (vec!["--set", "Ax=0.1,Ay=0.1,Az=0.1"], "constraint violated"),
        (vec!["--set", "R=nan"], "not finite"),
        (vec!["--set", "Q=1"], "unknown name `Q`"),
        (vec!["--method", "euler"], "--method must be"),
        (vec!["--t-end=-1"], "--t-end must be positive"),
        // Regressions: an overflowing grid panicked ("capacity overflow"),
        // a fine one tried to allocate 240 TB.
        (vec!["--t-end", "1e300", "--dt-out", "1e-300"], "--dt-out"),
        (vec!["--t-end", "1e6", "--dt-out", "1e-7"], "samples"),
        (
            vec!["--t-end", "1e9", "--method", "rk4", "--dt-out", "1e-9"],
            "samples",
        ),
        // Streamed, a long run is bounded by the disk and --max-csv-gb.
        (
            vec!["--t-end", "1e3", "--dt-out", "1e-3", "--max-csv-gb", "0.01"],
            "more than --max-csv-gb 0.01",
        ),
        (vec!["--max-csv-gb=-1"], "--max-csv-gb must be positive"),
        (
            vec!["--t-end", "1e5", "--dt-out", "1e-6"],
            "more than --max-csv-gb",
        ),
        (vec!["--rtol", "0"], "--rtol must be positive"),
        (vec!["--rtol", "nan"], "--rtol must be positive"),
        (vec!["--atol=-1"], "--atol must be zero or positive"),
        // A fixed 1,000,000 steps stopped long runs with no way round.
        (vec!["--max-steps", "0"], "--max-steps must be at least 1"),
        (vec!["--max-steps", "20"], "too many steps (20)"),
        (
            vec!["--method", "rk4", "--max-steps", "100"],
            "more than --max-steps 100",
        ),
    ] {
        let mut all = vec!["simulate", "examples/models/sphere_muscle.rs", "--out", d];
        all.extend(args.iter().copied());
        let (code, _, err) = sinew(&all, "");
        assert_eq!(code, 1, "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(
            err.starts_with("sinew: error: ") && err.contains(says),
            "{args:?}: {err}"
        );
        // Refused before the run (its output folder not even made), or
        // failed in it: either way nothing is left in the folder.
        let left: Vec<_> = std::fs::read_dir(&dir)
            .map(|d| d.map(|e| e.unwrap().file_name()).collect())
            .unwrap_or_default();
        assert!(left.is_empty(), "{args:?} left {left:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }
    // The output's size is checked before its folder is made.
    let (code, _, _) = sinew(
        &[
            "simulate",
            "examples/models/sphere_muscle.rs",
            "--out",
            d,
            "--t-end",
            "1e5",
            "--dt-out",
            "1e-6",
        ],
        "",
    );
    assert_eq!(code, 1);
    assert!(!dir.exists(), "a refused run created {}", dir.display());
}

/// Runs `sinew` with output to files and returns (exit code, peak resident
/// set in kB) from the kernel's own accounting of that child.
#[cfg(unix)]
#[allow(clippy::zombie_processes)] // reaped by wait4, which also gives its rusage
fn sinew_peak_rss(args: &[&str]) -> (i32, i64) {
    let child = Command::new(env!("CARGO_BIN_EXE_sinew"))
        .args(args)
        .current_dir(support::root())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("sinew runs");
    let mut status = 0;
    // SAFETY: wait4 on our own child, writing into locals; the Child is
    // never waited on again (dropping it does not wait).
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = unsafe { libc::wait4(child.id() as i32, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as i32);
    let code = if libc::WIFEXITED(status) {
        libc::WEXITSTATUS(status)
    } else {
        -1
    };
    (code, usage.ru_maxrss)
}

/// Long runs stream their samples to the CSV: a run of 300,001 samples
/// (a 50 MB CSV, which the old in-memory trajectory held twice over)
/// peaks within a few MB of a run of 3,001, and writes every line.
#[cfg(unix)]
#[test]
fn simulate_streams_long_runs_in_bounded_memory() {
    let mut peaks = Vec::new();
    for (t_end, lines) in [("3", 3_002), ("300", 300_002)] {
        let dir = temp_dir(&format!("stream-{t_end}"));
        let (code, peak) = sinew_peak_rss(&[
            "simulate",
            "examples/models/sphere_muscle.rs",
            "--t-end",
            t_end,
            "--dt-out",
            "1e-3",
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert_eq!(code, 0);
        let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
        assert_eq!(csv.lines().count(), lines);
        let last = csv.lines().last().unwrap();
        assert!(last.starts_with(&format!("{t_end}.0,")), "{last}");
        for plot in ["coordinates", "energy_drift", "output_L_tot"] {
            assert!(dir.join(format!("{plot}.svg")).exists());
        }
        peaks.push(peak);
        let _ = std::fs::remove_dir_all(dir);
    }
    assert!(
        peaks[1] < peaks[0] + 12 * 1024,
        "peak RSS {} kB for 300,001 samples against {} kB for 3,001",
        peaks[1],
        peaks[0]
    );
}

/// A run that fails leaves no trajectory.csv (nor its temporary file)
/// behind as if it were complete.
#[test]
fn a_failed_simulation_leaves_no_partial_csv() {
    let dir = temp_dir("failed");
    let d = dir.to_str().unwrap();
    let (code, _, err) = sinew(
        &[
            "simulate",
            "examples/models/sphere_muscle.rs",
            "--out",
            d,
            "--max-steps",
            "50",
        ],
        "",
    );
    assert_eq!(code, 1, "{err}");
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(left.is_empty(), "{left:?}");
    let _ = std::fs::remove_dir_all(dir);
}

fn trajectory(dir: &std::path::Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(dir.join("trajectory.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

#[test]
fn the_c_backend_equals_the_tape_bit_for_bit() {
    // The backend compiles with -ffp-contract=off, so gcc and clang both
    // compute what the tape computes, bit for bit: the CSVs (shortest
    // round-trip text of every f64) are identical byte for byte.
    let mut compilers = vec!["cc"];
    if std::env::var_os("SINEW_NO_CLANG").is_some() {
        eprintln!("warning: SINEW_NO_CLANG is set: the C backend is not checked with clang");
    } else {
        compilers.push("clang");
    }
    for model in ["sphere_muscle", "double_pendulum", "kitchen_sink"] {
        let path = format!("examples/models/{model}.rs");
        let mut runs = Vec::new();
        for (backend, cc) in [("tape", "cc")]
            .into_iter()
            .chain(compilers.iter().map(|cc| ("c", *cc)))
        {
            let dir = temp_dir(&format!("{model}-{backend}-{cc}"));
            let out = Command::new(env!("CARGO_BIN_EXE_sinew"))
                .args([
                    "simulate",
                    &path,
                    "--t-end",
                    "2",
                    "--backend",
                    backend,
                    "--out",
                    dir.to_str().unwrap(),
                ])
                .current_dir(support::root())
                .env("CC", cc)
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(out.status.success(), "{model} {backend} {cc}: {err}");
            let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
            runs.push((format!("{backend} ({cc})"), csv));
            let _ = std::fs::remove_dir_all(dir);
        }
        let (tape_name, tape) = &runs[0];
        assert!(tape.lines().count() > 100);
        for (name, csv) in &runs[1..] {
            assert_eq!(tape.lines().count(), csv.lines().count(), "{model}: {name}");
            for (k, (a, b)) in tape.lines().zip(csv.lines()).enumerate() {
                assert_eq!(
                    a, b,
                    "{model}: line {k} differs between {tape_name} and {name}"
                );
            }
        }
    }
}

#[test]
fn the_c_backend_without_a_compiler_is_one_line() {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_sinew"));
    let out = cmd
        .args(["simulate", "examples/models/spring.rs", "--backend", "c"])
        .current_dir(support::root())
        .env("CC", "/nonexistent/cc")
        .output()
        .unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("sinew: error: --backend c needs a C compiler"),
        "{err}"
    );
    let (code, _, err) = sinew(
        &[
            "simulate",
            "examples/models/spring.rs",
            "--backend",
            "python",
        ],
        "",
    );
    assert_eq!(
        (code, err.as_str()),
        (
            1,
            "sinew: error: --backend must be tape or c, not `python`\n"
        )
    );
}

#[test]
fn eval_prints_the_numbers_of_the_sympy_fixtures() {
    // What eval prints, not only its shape: M, f, q̈, T, V and the outputs at
    // fixture points, against SymPy to 1e-11·max(1, |ref|).
    for name in ["sphere_muscle", "double_pendulum", "rigid_body_3d"] {
        let path = support::root().join(format!("tests/reference/{name}.json"));
        let fx: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let points: Vec<&serde_json::Value> =
            fx["points"].as_array().unwrap().iter().take(20).collect();
        let input: String = points
            .iter()
            .map(|p| {
                let line = serde_json::json!({"q": p["q"], "qd": p["qd"], "params": p["params"]});
                format!("{line}\n")
            })
            .collect();
        let model = format!("examples/models/{name}.rs");
        let (code, out, err) = sinew(&["eval", &model], &input);
        assert_eq!(code, 0, "{name}: {err}");
        let answers: Vec<serde_json::Value> = out
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(answers.len(), points.len(), "{name}: one answer per line");
        let flat = flat_f64;
        for (k, (a, p)) in answers.iter().zip(&points).enumerate() {
            for key in ["M", "f", "qdd", "T", "V"] {
                let (got, want) = (flat(&a[key]), flat(&p[key]));
                assert_eq!(got.len(), want.len(), "{name} point {k}: {key} length");
                for (g, w) in got.iter().zip(&want) {
                    assert!(
                        (g - w).abs() <= 1e-11 * w.abs().max(1.0),
                        "{name} point {k}: {key} {g} vs SymPy {w}"
                    );
                }
            }
            for (o, w) in p["outputs"].as_object().unwrap() {
                let g = a["outputs"][o].as_f64().unwrap();
                let w = w.as_f64().unwrap();
                assert!(
                    (g - w).abs() <= 1e-11 * w.abs().max(1.0),
                    "{name} point {k}: {o}"
                );
            }
        }
    }
}

fn flat_f64(v: &serde_json::Value) -> Vec<f64> {
    match v {
        serde_json::Value::Array(xs) => xs.iter().flat_map(flat_f64).collect(),
        x => vec![x.as_f64().unwrap()],
    }
}

#[test]
fn sweep_writes_outputs_over_a_coordinate_and_their_plots() {
    let dir = temp_dir("sweep");
    let model = support::model_path("elbow_wrap");
    let (code, out, err) = sinew(
        &[
            "sweep",
            model.to_str().unwrap(),
            "--coordinate",
            "elbow",
            "--from",
            "-0.2",
            "--to",
            "2.5",
            "--steps",
            "100",
            "--out",
            dir.to_str().unwrap(),
        ],
        "",
    );
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("elbow from -0.2 to 2.5 in 100 steps"), "{out}");
    let text = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "elbow");
    assert!(header.contains(&"flexor_arm_elbow"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 101);
    assert_eq!((rows[0][0], rows[100][0]), (-0.2, 2.5));
    // The numbers are the model's: the evaluator at the same states.
    let m = sinew_codegen::parse_model_file(&model).unwrap();
    let p = m.default_params();
    for row in rows.iter().step_by(10) {
        let q = [m.coordinates[0].initial_value, row[0]];
        let qd = [
            m.coordinates[0].initial_speed,
            m.coordinates[1].initial_speed,
        ];
        let y = m.evaluate(&p, &q, &qd).unwrap().outputs;
        assert_eq!(&row[1..], &y[..]);
    }
    for o in &m.outputs {
        for ext in ["svg", "png"] {
            assert!(dir.join(format!("sweep_{}.{ext}", o.name)).exists());
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn sweep_reports_bad_input_in_one_line() {
    let model = support::model_path("elbow_wrap");
    let m = model.to_str().unwrap();
    for (args, needle) in [
        (
            vec!["--coordinate", "elbw", "--from", "0", "--to", "1"],
            "unknown coordinate `elbw`",
        ),
        (
            vec!["--coordinate", "elbow", "--from", "1", "--to", "1"],
            "--from and --to",
        ),
        (
            vec![
                "--coordinate",
                "elbow",
                "--from",
                "0",
                "--to",
                "1",
                "--steps",
                "0",
            ],
            "--steps",
        ),
        (
            vec![
                "--coordinate",
                "elbow",
                "--from",
                "0",
                "--to",
                "1",
                "--set",
                "zz=1",
            ],
            "--set",
        ),
    ] {
        let mut all = vec!["sweep", m];
        all.extend(args);
        let (code, out, err) = sinew(&all, "");
        assert_eq!(code, 1, "{all:?}: {out}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{err}");
    }
}

/// The "N switches located" of a simulate summary.
fn switches_located(out: &str) -> usize {
    out.split(", ")
        .find_map(|s| s.strip_suffix(" switches located"))
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no switches reported: {out}"))
}

#[test]
fn simulate_locates_where_an_angle_reduced_by_whole_turns_jumps() {
    // The cylinder's wrap angle is α − 2π⌊α/2π⌋ (no atan2): it jumps where
    // the particle passes the fixed end, so those times must be events too.
    let model = support::model_path("cylinder_muscle");
    let dir = temp_dir("switch-floor");
    let (code, out, err) = sinew(
        &[
            "simulate",
            model.to_str().unwrap(),
            "--t-end",
            "10",
            "--out",
            dir.to_str().unwrap(),
        ],
        "",
    );
    let _ = std::fs::remove_dir_all(dir);
    assert_eq!(code, 0, "{err}");
    let located = switches_located(&out);
    assert!(located >= 50, "{out}");
}

#[test]
fn simulate_locates_contact_switches_and_keeps_the_tolerance_across_them() {
    // The wrapped seed's strands touch and leave the bone about twice a
    // second: each change of formula is located and the run restarts there.
    // At rtol 1e-10 the trajectory stays within 1e-7 of one at rtol 1e-13,
    // and the energy (the path is C¹, so the spring is conservative) within 1e-9.
    let model = support::model_path("sphere_muscle_wrapped");
    let run = |tol: &str, tag: &str| {
        let dir = temp_dir(tag);
        let (code, out, err) = sinew(
            &[
                "simulate",
                model.to_str().unwrap(),
                "--t-end",
                "10",
                "--rtol",
                tol,
                "--atol",
                tol,
                "--out",
                dir.to_str().unwrap(),
            ],
            "",
        );
        assert_eq!(code, 0, "{err}");
        let rows = trajectory(&dir);
        let _ = std::fs::remove_dir_all(dir);
        (out, rows)
    };
    let (out, coarse) = run("1e-10", "switch-coarse");
    let (_, fine) = run("1e-13", "switch-fine");
    let located = switches_located(&out);
    assert!(located >= 10, "{out}");
    let drift: f64 = out
        .split("max relative energy drift ")
        .nth(1)
        .and_then(|s| s.split(',').next())
        .and_then(|s| s.parse().ok())
        .unwrap();
    assert!(drift <= 1e-9, "{out}");
    assert_eq!(coarse.len(), fine.len());
    let worst = coarse
        .iter()
        .zip(&fine)
        .flat_map(|(a, b)| a[1..5].iter().zip(&b[1..5]).map(|(x, y)| (x - y).abs()))
        .fold(0.0f64, f64::max);
    assert!(worst <= 1e-7, "state error {worst:e} at rtol 1e-10");
}

#[test]
fn the_state_at_a_switch_comes_from_steps_on_one_side_of_it_and_counts_once() {
    // Regression: the state at a located switch came from the dense output
    // of the step that crossed it, whose stages saw both formulas; the
    // energy jumped by up to 8e-9 there (t = 12 s at rtol 1e-10: max drift
    // 8.1e-9, now 1.0e-10). Integrated again up to the switch, the state
    // could lie a hair before it, and the switch was counted twice
    // (27 located for 21 contact changes over 10 s).
    let dir = temp_dir("switch-once");
    let model = support::model_path("sphere_muscle_wrapped");
    let (code, out, err) = sinew(
        &[
            "simulate",
            model.to_str().unwrap(),
            "--t-end",
            "12",
            "--rtol",
            "1e-10",
            "--atol",
            "1e-10",
            "--out",
            dir.to_str().unwrap(),
        ],
        "",
    );
    assert_eq!(code, 0, "{err}");
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let touching = header.iter().position(|h| *h == "touching").unwrap();
    let rows = trajectory(&dir);
    let _ = std::fs::remove_dir_all(dir);
    let changes = rows
        .windows(2)
        .filter(|w| w[0][touching] != w[1][touching])
        .count();
    assert!(changes >= 20, "{changes} contact changes");
    assert_eq!(switches_located(&out), changes, "{out}");
    let drift: f64 = out
        .split("max relative energy drift ")
        .nth(1)
        .and_then(|s| s.split(',').next())
        .and_then(|s| s.parse().ok())
        .unwrap();
    assert!(drift <= 5e-10, "{out}");
}

#[cfg(feature = "bdf")]
#[test]
fn bdf_integrates_the_stiff_muscle_model_with_fewer_rhs_evaluations() {
    // elbow_muscles: activation time constants of 15 ms and an elastic
    // tendon against a limb swinging over a second.
    let model = support::model_path("elbow_muscles");
    let run = |method: &str| {
        let dir = temp_dir(&format!("bdf-{method}"));
        let (code, out, err) = sinew(
            &[
                "simulate",
                model.to_str().unwrap(),
                "--t-end",
                "2",
                "--rtol",
                "1e-8",
                "--atol",
                "1e-8",
                "--input",
                "e_flexor=1",
                "--method",
                method,
                "--out",
                dir.to_str().unwrap(),
            ],
            "",
        );
        assert_eq!(code, 0, "{err}");
        let rows = trajectory(&dir);
        let _ = std::fs::remove_dir_all(dir);
        let evals: usize = out
            .split(", ")
            .find_map(|s| s.strip_suffix(" rhs evaluations"))
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("{out}"));
        (rows, evals)
    };
    let (b, nb) = run("bdf");
    let (d, nd) = run("dop853");
    assert!(nb * 3 < nd, "bdf {nb} rhs evaluations, dop853 {nd}");
    let (lb, ld) = (b.last().unwrap(), d.last().unwrap());
    assert!(
        (lb[1] - ld[1]).abs() <= 1e-5,
        "final angle {} vs {}",
        lb[1],
        ld[1]
    );
    // The forearm is lifted: from 0.3 rad to above 1.
    assert!(ld[1] > 1.0);
}

#[cfg(not(feature = "bdf"))]
#[test]
fn bdf_without_its_feature_is_a_one_line_error() {
    let model = support::model_path("elbow_muscles");
    let (code, _, err) = sinew(
        &[
            "simulate",
            model.to_str().unwrap(),
            "--method",
            "bdf",
            "--t-end",
            "0.1",
        ],
        "",
    );
    assert_eq!(code, 1);
    assert!(
        err.contains("needs sinew built with the `bdf` feature"),
        "{err}"
    );
}

#[test]
fn eval_answers_a_non_utf8_line_and_goes_on() {
    // Regression: one line that was not UTF-8 ended the run ("cannot read
    // stdin") and the valid lines after it were never answered.
    let mut child = Command::new(env!("CARGO_BIN_EXE_sinew"))
        .args(["eval", "examples/models/sphere_muscle.rs"])
        .current_dir(support::root())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let ok = b"{\"q\":[1.2,0.4],\"qd\":[0,0]}\n";
    let mut input = ok.to_vec();
    input.extend_from_slice(b"\xff\xfe{\"q\"\n");
    input.extend_from_slice(b"{\"q\":[1.2,0.4],\"qd\":[0,0]}\r\n");
    child.stdin.take().unwrap().write_all(&input).unwrap();
    let out = child.wait_with_output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3, "{text}");
    assert!(lines[0].starts_with("{\"M\""), "{}", lines[0]);
    assert!(
        lines[1].contains("line 2: the line is not valid UTF-8"),
        "{}",
        lines[1]
    );
    assert!(
        lines[2].starts_with("{\"M\""),
        "a CRLF line is answered too: {}",
        lines[2]
    );
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn eval_jacobian_answers_the_exact_derivatives() {
    // driven_pendulum: θ̈ = (−m g l sin θ + τ − c θ̇)/(m l²), τ̇ = (u − τ)/T_m.
    let model = support::model_path("driven_pendulum");
    let line = "{\"q\":[0.3],\"qd\":[0.1],\"z\":[0.2],\"u\":[0.5]}\n";
    let (code, out, err) = sinew(&["eval", "--jacobian", model.to_str().unwrap()], line);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    let a: Vec<Vec<f64>> = serde_json::from_value(v["dxdot_dx"].clone()).unwrap();
    let b: Vec<Vec<f64>> = serde_json::from_value(v["dxdot_du"].clone()).unwrap();
    let (m, l, g, c, t_m) = (1.5, 0.4, 9.81, 0.02, 0.05);
    let ml2 = m * l * l;
    let want_a = [
        [0.0, 1.0, 0.0],
        [-g / l * 0.3f64.cos(), -c / ml2, 1.0 / ml2],
        [0.0, 0.0, -1.0 / t_m],
    ];
    for (row, want) in a.iter().zip(&want_a) {
        for (x, y) in row.iter().zip(want) {
            assert!(support::close(*x, *y, 1e-13), "{a:?}");
        }
    }
    assert_eq!(b.len(), 3);
    assert!(support::close(b[2][0], 1.0 / t_m, 1e-13) && b[0][0] == 0.0 && b[1][0] == 0.0);
    // Without the flag, no Jacobians; a model without inputs has no dxdot_du.
    let (_, out, _) = sinew(&["eval", model.to_str().unwrap()], line);
    assert!(!out.contains("dxdot_dx"));
    let seed = support::model_path("sphere_muscle");
    let (code, out, _) = sinew(
        &["eval", "--jacobian", seed.to_str().unwrap()],
        "{\"q\":[1.2,0.1],\"qd\":[0.5,0.2]}\n{\"q\":[1.2,0.1],\"qd\":[0.5,0.2],\"params\":{\"R\":-1}}\n",
    );
    assert_eq!(code, 1);
    let lines: Vec<&str> = out.lines().collect();
    assert!(lines[0].contains("\"dxdot_dx\":[[") && !lines[0].contains("dxdot_du"));
    assert!(lines[1].contains("\"error\""), "{}", lines[1]);
}

#[test]
fn linearize_finds_the_pendulums_equilibrium_and_its_modes() {
    let model = support::model_path("driven_pendulum");
    let dir = temp_dir("linearize");
    let json = dir.join("lin.json");
    let (code, out, err) = sinew(
        &[
            "linearize",
            model.to_str().unwrap(),
            "--at",
            "theta=0.6",
            "--speeds",
            "theta=1",
            "--equilibrium",
            "--out",
            json.to_str().unwrap(),
        ],
        "",
    );
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("static equilibrium") && out.contains("ζ = "),
        "{out}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let x = flat_f64(&v["x"]);
    assert!(x.iter().all(|v| v.abs() < 1e-12), "equilibrium {x:?}");
    // s² + (c/ml²) s + g/l around the hanging pendulum, and −1/T_m.
    let (m, l, g, c, t_m) = (1.5, 0.4, 9.81, 0.02, 0.05);
    let wn = f64::sqrt(g / l);
    let zeta = c / (m * l * l) / (2.0 * wn);
    let modes = v["eigenvalues"].as_array().unwrap();
    assert_eq!(modes.len(), 3);
    let real: Vec<_> = modes.iter().filter(|m| m["kind"] == "real").collect();
    assert_eq!(real.len(), 1);
    assert!(support::close(
        real[0]["re"].as_f64().unwrap(),
        -1.0 / t_m,
        1e-12
    ));
    for osc in modes.iter().filter(|m| m["kind"] == "oscillatory") {
        let w = osc["natural_frequency_rad_s"].as_f64().unwrap();
        let z = osc["damping_ratio"].as_f64().unwrap();
        assert!(
            support::close(w, wn, 1e-12) && support::close(z, zeta, 1e-10),
            "{osc}"
        );
    }
    assert_eq!(v["B"][2][0].as_f64().unwrap(), 1.0 / t_m);
}

#[test]
fn linearize_reports_bad_input_in_one_line() {
    let model = support::model_path("driven_pendulum");
    let seed = support::model_path("sphere_muscle");
    // A falling mass has no static equilibrium.
    let dir = temp_dir("linearize-bad");
    std::fs::create_dir_all(&dir).unwrap();
    let falling = dir.join("falling.rs");
    std::fs::write(
        &falling,
        "fn falling() {
            let y = coordinate(1.0, 0.0);
            let N = ReferenceFrame::inertial();
            particle(Point::fixed().locate(y * N.y), 2.0);
            gravity(-9.81 * N.y);
        }",
    )
    .unwrap();
    for (m, args, needle) in [
        (&model, vec!["--at", "phi=1"], "--at: unknown name `phi`"),
        (&model, vec!["--input", "command=x"], "is not a number"),
        (&seed, vec!["--input", "u=1"], "has no inputs"),
        (&seed, vec!["--set", "R=-1"], "violate"),
        (&seed, vec!["--states", "a=1"], "has no first-order states"),
        (
            &model,
            vec!["--states", "torque=1"],
            "--states: unknown name `torque`",
        ),
        (
            &seed,
            vec!["--at", "theta=0"],
            "the mass matrix is singular",
        ),
        (
            &falling,
            vec!["--equilibrium"],
            "no static equilibrium found",
        ),
    ] {
        let mut all = vec!["linearize", m.to_str().unwrap()];
        all.extend(args);
        all.extend(["--out", "/dev/null/x.json"]);
        let (code, _, err) = sinew(&all, "");
        assert_eq!(code, 1, "{all:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{all:?}: {err}");
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// Runs `sinew` with raw bytes on stdin.
fn sinew_bytes(args: &[&str], stdin: &[u8]) -> (i32, String, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_sinew"))
        .args(args)
        .current_dir(support::root())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("sinew runs");
    let mut input = child.stdin.take().unwrap();
    let bytes = stdin.to_vec();
    // A writer thread: a long input must not deadlock against the output.
    let writer = std::thread::spawn(move || {
        let _ = input.write_all(&bytes);
    });
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

mod eval_fuzz {
    use super::*;
    use proptest::prelude::*;

    /// Lines as a user (or a broken pipe) might send them.
    fn line() -> impl Strategy<Value = Vec<u8>> {
        let number = prop_oneof![
            Just("0.3".to_string()),
            Just("-1.5".to_string()),
            Just("1e400".to_string()),
            Just("NaN".to_string()),
            Just("Infinity".to_string()),
            Just("-0".to_string()),
            Just("\"x\"".to_string()),
            Just("null".to_string()),
            (-1e3f64..1e3).prop_map(|v| format!("{v}")),
        ];
        let array =
            prop::collection::vec(number.clone(), 0..4).prop_map(|v| format!("[{}]", v.join(",")));
        let key = prop_oneof![
            Just("q"),
            Just("qd"),
            Just("z"),
            Just("u"),
            Just("params"),
            Just("bogus")
        ];
        let params = prop::collection::vec(
            (
                prop_oneof![Just("R"), Just("k"), Just("nope"), Just("")],
                number.clone(),
            ),
            0..3,
        )
        .prop_map(|v| {
            let kv: Vec<String> = v.iter().map(|(k, n)| format!("\"{k}\":{n}")).collect();
            format!("{{{}}}", kv.join(","))
        });
        let object = prop::collection::vec((key, prop_oneof![array, params]), 0..5).prop_map(|v| {
            let kv: Vec<String> = v.iter().map(|(k, x)| format!("\"{k}\":{x}")).collect();
            format!("{{{}}}", kv.join(","))
        });
        prop_oneof![
            4 => Just("{\"q\":[1.2,0.1],\"qd\":[0.5,0.2]}".to_string()).prop_map(String::into_bytes),
            6 => object.prop_map(String::into_bytes),
            1 => Just(b"\xff\xfe not utf-8".to_vec()),
            1 => Just(b"{\"q\":[1.2,".to_vec()),
            1 => Just(b"   \r".to_vec()),
            1 => Just(b"[1,2]".to_vec()),
            1 => Just(format!("{{\"q\":[{}]}}", "1,".repeat(20000) + "1").into_bytes()),
            1 => prop::collection::vec(any::<u8>(), 0..40)
                .prop_map(|v| v.into_iter().filter(|b| *b != b'\n').collect()),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]
        #[test]
        fn eval_answers_every_line_in_order_and_never_panics(
            lines in prop::collection::vec(line(), 1..30),
            jacobian in any::<bool>(),
        ) {
            let mut input = Vec::new();
            for l in &lines {
                input.extend_from_slice(l);
                input.push(b'\n');
            }
            let model = support::model_path("sphere_muscle");
            let mut args = vec!["eval", model.to_str().unwrap()];
            if jacobian {
                args.insert(1, "--jacobian");
            }
            let (code, out, err) = sinew_bytes(&args, &input);
            prop_assert!(!err.contains("panicked"), "{}", err);
            let answered: Vec<&Vec<u8>> = lines
                .iter()
                .filter(|l| std::str::from_utf8(l).map_or(true, |s| !s.trim().is_empty()))
                .collect();
            let replies: Vec<&str> = out.lines().collect();
            prop_assert_eq!(replies.len(), answered.len());
            let mut failed = false;
            for r in &replies {
                let v: serde_json::Value = serde_json::from_str(r).expect("each answer is JSON");
                if v.get("error").is_some() {
                    failed = true;
                } else {
                    prop_assert!(v["qdd"].is_array());
                    prop_assert_eq!(v.get("dxdot_dx").is_some(), jacobian);
                }
            }
            prop_assert_eq!(code, i32::from(failed));
        }
    }
}

/// A wrapping point on the surface at the default parameters but not at all
/// of them (A = l·N.x on a sphere of radius R: only where l = R) becomes a
/// constraint checked whenever the model is evaluated; a point on it by
/// construction (R·N.y) adds none.
#[test]
fn a_point_on_the_surface_only_at_the_defaults_is_checked_at_run_time() {
    let src = "fn on_surface() {
    let q = coordinate(0.1, 0.0);
    let R = parameter(1.0);
    let l = parameter(1.0);
    let N = ReferenceFrame::inertial();
    let O = Point::fixed();
    let B = N.orient_axis(N.z, q);
    particle(O.locate(B.x), 1.0);
    let s = WrappingSphere::new(R, O);
    let A = O.locate(l * N.x);
    let P = O.locate(R * N.y);
    output(\"L\", s.geodesic_length(A, P));
}
";
    let model = sinew_codegen::parse_model(src, "on_surface.rs").unwrap();
    let surface: Vec<&str> = model
        .constraints
        .iter()
        .map(|c| c.description.as_str())
        .filter(|d| d.contains("surface"))
        .collect();
    assert_eq!(
        surface,
        ["point `A` of the WrappingSphere must lie on the surface"]
    );

    let dir = temp_dir("on-surface");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("on_surface.rs");
    std::fs::write(&file, src).unwrap();
    let f = file.to_str().unwrap();
    let (code, out, _) = sinew(
        &["eval", f],
        "{\"q\":[0.1],\"qd\":[0],\"params\":{\"l\":2}}\n\
         {\"q\":[0.1],\"qd\":[0],\"params\":{\"l\":2,\"R\":2}}\n",
    );
    assert_eq!(code, 1);
    let lines: Vec<&str> = out.lines().collect();
    assert!(lines[0].contains("must lie on the surface"), "{out}");
    assert!(lines[1].contains("\"L\":3.14159265358979"), "{out}");
    let o = dir.join("out");
    let (code, _, err) = sinew(
        &["simulate", f, "--set", "l=2", "--out", o.to_str().unwrap()],
        "",
    );
    assert_eq!(code, 1);
    assert!(
        err.starts_with("sinew: error: at the initial state: constraint violated: point `A`"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// A run longer than a second shows a progress bar on a terminal (run
/// here under a pseudo-terminal by util-linux's `script`), and none when
/// stderr is not a terminal.
#[test]
fn simulate_shows_a_progress_bar_only_on_a_terminal() {
    let dir = temp_dir("progress");
    let d = dir.to_str().unwrap();
    let args = [
        "simulate",
        "examples/models/sphere_muscle.rs",
        // Over a second of work even with the faster tape (5000 s took 0.96 s).
        "--t-end",
        "20000",
        "--dt-out",
        "4",
        "--out",
        d,
    ];
    let (code, out, err) = sinew(&args, "");
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("20000 s"), "{out}");
    assert_eq!(err, "", "no bar when stderr is piped");

    if Command::new("script").arg("--version").output().is_err() {
        panic!("util-linux `script` is needed to run sinew under a terminal");
    }
    let line = std::iter::once(env!("CARGO_BIN_EXE_sinew"))
        .chain(args)
        .collect::<Vec<_>>()
        .join(" ");
    let pty = Command::new("script")
        .args(["-qec", &line, "/dev/null"])
        .current_dir(support::root())
        .output()
        .unwrap();
    assert!(pty.status.success());
    let screen = String::from_utf8_lossy(&pty.stdout);
    assert!(screen.contains('█'), "no bar drawn: {screen:?}");
    assert!(
        screen
            .split(['\r', '\n'])
            .any(|l| l.contains("t = ") && l.contains(" s  ") && !l.contains("..")),
        "no `t = … s` in the bar: {screen:?}"
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn emit_to_an_unwritable_directory_is_one_line_naming_out() {
    let (code, out, err) = sinew(
        &[
            "emit",
            "examples/models/spring.rs",
            "--out",
            "/proc/sinew-cannot-be-here",
        ],
        "",
    );
    assert_eq!(code, 1, "{out}{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("sinew: error: --out /proc/sinew-cannot-be-here: "),
        "{err}"
    );
}

/// `simulate --init` starts a muscle in equilibrium at the given angle
/// (its fiber state solved again there), not at the defaults' equilibrium.
#[test]
fn simulate_starts_a_muscle_in_equilibrium_where_it_is_told_to_start() {
    let dir = temp_dir("equilibrium");
    let model = "examples/models/elbow_muscles.rs";
    let (code, _, err) = sinew(
        &[
            "simulate",
            model,
            "--t-end",
            "0.01",
            "--init",
            "elbow=0.8",
            "--out",
            dir.to_str().unwrap(),
        ],
        "",
    );
    assert_eq!(code, 0, "{err}");
    let first = &trajectory(&dir)[0];
    let line = format!(
        "{{\"q\":[0.8],\"qd\":[0],\"z\":[{:?},{:?},{:?}]}}\n",
        first[3], first[4], first[5]
    );
    let (code, out, err) = sinew(&["eval", model], &line);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    let rate = v["zdot"][0].as_f64().unwrap();
    assert!(rate.abs() < 1e-6, "fiber rate {rate} at the start");
    let _ = std::fs::remove_dir_all(dir);
}

/// SIGTERM (as SIGINT) stops a run at its next step: a one-line error, exit
/// 1, and no CSV, temporary or final, left behind (before, the temporary
/// file of a killed run stayed, 88 MB in the reviewer's probe).
#[cfg(unix)]
#[test]
fn an_interrupted_simulation_leaves_nothing_behind() {
    let dir = temp_dir("interrupted");
    let mut child = Command::new(env!("CARGO_BIN_EXE_sinew"))
        .args([
            "simulate",
            "examples/models/sphere_muscle.rs",
            "--t-end",
            "1e5",
            "--dt-out",
            "0.01",
            "--max-steps",
            "100000000",
            "--out",
            dir.to_str().unwrap(),
        ])
        .current_dir(support::root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Until the run is under way (its temporary CSV exists).
    let started = std::time::Instant::now();
    while std::fs::read_dir(&dir).map_or(true, |mut d| d.next().is_none()) {
        assert!(started.elapsed().as_secs() < 60, "the run never started");
        assert!(child.try_wait().unwrap().is_none(), "sinew ended early");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    // SAFETY: a signal to our own child.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGTERM) }, 0);
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.starts_with("sinew: error: interrupted"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(left.is_empty(), "{left:?}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_repeated_assignment_option_adds_to_the_list() {
    // `--input a=1 --input b=2` is `--input a=1,b=2` (clap refused the
    // second one before), for every name=value option.
    let model = support::model_path("elbow_muscles");
    let run = |args: &[&str], tag: &str| {
        let dir = temp_dir(tag);
        let mut all = vec!["simulate", model.to_str().unwrap(), "--t-end", "0.2"];
        all.extend(args);
        all.extend(["--out", dir.to_str().unwrap()]);
        let (code, _, err) = sinew(&all, "");
        assert_eq!(code, 0, "{all:?}: {err}");
        let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
        let _ = std::fs::remove_dir_all(dir);
        csv
    };
    let repeated = run(
        &[
            "--input",
            "e_flexor=1",
            "--input",
            "e_extensor=0.2",
            "--set",
            "m_fore=1.4",
            "--set",
            "c_joint=0.1",
        ],
        "repeat-a",
    );
    let listed = run(
        &[
            "--input",
            "e_flexor=1,e_extensor=0.2",
            "--set",
            "m_fore=1.4,c_joint=0.1",
        ],
        "repeat-b",
    );
    let only_flexor = run(
        &["--input", "e_flexor=1", "--set", "m_fore=1.4,c_joint=0.1"],
        "repeat-c",
    );
    assert_eq!(repeated, listed);
    assert_ne!(repeated, only_flexor, "the second --input was dropped");
}
