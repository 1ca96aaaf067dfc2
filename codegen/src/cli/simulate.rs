//! `sinew simulate`: run a model from its file, evaluated by the compiled
//! tape (no compiler needed), and write the trajectory as CSV.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use sinew_codegen::Model;
use sinew_codegen::optimize::tape::{Registers, Tape};
use sinew_codegen::optimize::{Kind, Program};
use sinew_integrate::{self as integrate, IntegrateError, Options};

pub struct Args {
    pub set: Option<String>,
    pub init: Option<String>,
    pub speeds: Option<String>,
    pub t_end: f64,
    pub dt_out: f64,
    pub rtol: f64,
    pub atol: f64,
    pub method: String,
    pub out: Option<String>,
}

/// `name=value,name=value` into (index, value) pairs of `names`.
fn assignments(
    text: &Option<String>,
    names: &[String],
    what: &str,
) -> Result<Vec<(usize, f64)>, String> {
    let Some(text) = text else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for part in text.split(',').filter(|s| !s.trim().is_empty()) {
        let (name, value) = part
            .split_once('=')
            .ok_or_else(|| format!("--{what}: expected name=value, found `{part}`"))?;
        let (name, value) = (name.trim(), value.trim());
        let i = names.iter().position(|n| n == name).ok_or_else(|| {
            format!(
                "--{what}: unknown name `{name}` (the model has {})",
                names.join(", ")
            )
        })?;
        let v: f64 = value
            .parse()
            .map_err(|_| format!("--{what}: `{value}` is not a number"))?;
        if !v.is_finite() {
            return Err(format!("--{what}: {name} = {value} is not finite"));
        }
        out.push((i, v));
    }
    Ok(out)
}

pub fn run(model: &Model, args: &Args) -> i32 {
    match simulate(model, args) {
        Ok(()) => 0,
        Err(msg) => {
            eprintln!("sinew: error: {msg}");
            1
        }
    }
}

fn simulate(model: &Model, a: &Args) -> Result<(), String> {
    if !(a.t_end > 0.0 && a.t_end.is_finite()) {
        return Err(format!("--t-end must be positive, got {}", a.t_end));
    }
    if !(a.dt_out > 0.0 && a.dt_out <= a.t_end) {
        return Err(format!("--dt-out must be in (0, t-end], got {}", a.dt_out));
    }
    let n = model.nq();
    let pnames: Vec<String> = model.parameters.iter().map(|p| p.name.clone()).collect();
    let qnames: Vec<String> = model.coordinates.iter().map(|c| c.name.clone()).collect();
    let mut params = model.default_params();
    for (i, v) in assignments(&a.set, &pnames, "set")? {
        params[i] = v;
    }
    let mut x0: Vec<f64> = model
        .coordinates
        .iter()
        .map(|c| c.initial_value)
        .chain(model.coordinates.iter().map(|c| c.initial_speed))
        .collect();
    for (i, v) in assignments(&a.init, &qnames, "init")? {
        x0[i] = v;
    }
    for (i, v) in assignments(&a.speeds, &qnames, "speeds")? {
        x0[n + i] = v;
    }
    // Declared constraints and a first evaluation, with the model's own words.
    model
        .evaluate(&params, &x0[..n], &x0[n..])
        .map_err(|e| format!("at the initial state: {e}"))?;

    let program = Program::build(model);
    let tape = Tape::new(&program);
    let mut c = vec![0.0; program.nc];
    let mut regs = Registers::default();
    tape.run(Kind::Prepare, &[], &[], &[], &params, &mut c, &mut regs)
        .map_err(|_| "prepare failed".to_string())?;

    let mut rhs_regs = Registers::default();
    let rhs = |_t: f64, x: &[f64], out: &mut [f64]| -> Result<(), RhsError> {
        tape.run(Kind::Rhs, &x[..n], &x[n..], &c, &[], out, &mut rhs_regs)
            .map_err(RhsError)
    };

    // Samples on the output grid: t, then x.
    let n_out = (a.t_end / a.dt_out).round() as usize;
    let grid = |k: usize| {
        if k == n_out {
            a.t_end
        } else {
            k as f64 * a.dt_out
        }
    };
    let mut samples: Vec<(f64, Vec<f64>)> = vec![(0.0, x0.clone())];
    let started = Instant::now();
    let mut progress = Progress::new(a.t_end, started);
    let stats = match a.method.as_str() {
        "dop853" | "dopri5" => {
            let opts = Options {
                rtol: a.rtol,
                atol: a.atol,
                ..Options::default()
            };
            let mut next = 1;
            let mut buf = vec![0.0; 2 * n];
            let sample = |step: &integrate::DenseStep, _: &[f64]| {
                progress.update(step.t1());
                while next <= n_out && grid(next) <= step.t1() + 1e-12 * a.t_end {
                    step.eval(grid(next), &mut buf);
                    samples.push((grid(next), buf.clone()));
                    next += 1;
                }
            };
            if a.method == "dop853" {
                integrate::dop853(rhs, 0.0, &x0, a.t_end, &opts, sample)
            } else {
                integrate::dopri5(rhs, 0.0, &x0, a.t_end, &opts, sample)
            }
        }
        "rk4" => {
            let m = (a.dt_out / 1e-3).round().max(1.0);
            let h = a.dt_out / m;
            let mut count = 0usize;
            integrate::rk4(rhs, 0.0, &x0, a.t_end, h, |t, x| {
                progress.update(t);
                if count > 0 && (count % m as usize == 0 || t == a.t_end) {
                    samples.push((t, x.to_vec()));
                }
                count += 1;
            })
        }
        other => {
            return Err(format!(
                "--method must be dop853, dopri5 or rk4, not `{other}`"
            ));
        }
    }
    .map_err(|e| match e {
        IntegrateError::Rhs { t, state, error } => {
            format!(
                "{error} at t = {t:.6} (state {})",
                state
                    .iter()
                    .map(|v| format!("{v:.6}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        }
        other => other.to_string(),
    })?;
    let wall = started.elapsed();
    progress.finish();

    // Outputs and energy at every sample.
    let mut y = vec![0.0; program.ny];
    let mut e = [0.0];
    let mut rows = Vec::with_capacity(samples.len());
    let mut e0 = None;
    let mut drift: f64 = 0.0;
    for (t, x) in &samples {
        tape.run(Kind::Outputs, &x[..n], &x[n..], &c, &[], &mut y, &mut regs)
            .map_err(|_| format!("an output is not finite at t = {t}"))?;
        tape.run(Kind::Energy, &x[..n], &x[n..], &c, &[], &mut e, &mut regs)
            .map_err(|_| "energy failed".to_string())?;
        let e0v = *e0.get_or_insert(e[0]);
        drift = drift.max((e[0] - e0v).abs() / e0v.abs().max(f64::MIN_POSITIVE));
        rows.push((*t, x.clone(), y.clone(), e[0]));
    }

    let dir = a
        .out
        .as_ref()
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("sinew-out").join(&model.name));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let path = dir.join("trajectory.csv");
    let mut csv = String::new();
    let mut header = vec!["t".to_string()];
    header.extend(qnames.iter().cloned());
    header.extend(qnames.iter().map(|q| format!("{q}_dot")));
    header.extend(model.outputs.iter().map(|o| o.name.clone()));
    header.push("energy".into());
    csv.push_str(&header.join(","));
    csv.push('\n');
    for (t, x, y, e) in &rows {
        let mut line = vec![format!("{t:?}")];
        line.extend(x.iter().map(|v| format!("{v:?}")));
        line.extend(y.iter().map(|v| format!("{v:?}")));
        line.push(format!("{e:?}"));
        csv.push_str(&line.join(","));
        csv.push('\n');
    }
    std::fs::write(&path, csv).map_err(|e| format!("{}: {e}", path.display()))?;
    let times: Vec<f64> = rows.iter().map(|r| r.0).collect();
    let coords: Vec<super::plots::Curve<'_>> = qnames
        .iter()
        .enumerate()
        .map(|(i, name)| super::plots::Curve {
            name,
            values: rows.iter().map(|r| r.1[i]).collect(),
        })
        .collect();
    let outs: Vec<super::plots::Curve<'_>> = model
        .outputs
        .iter()
        .enumerate()
        .map(|(i, o)| super::plots::Curve {
            name: &o.name,
            values: rows.iter().map(|r| r.2[i]).collect(),
        })
        .collect();
    let energy: Vec<f64> = rows.iter().map(|r| r.3).collect();
    let plots = super::plots::all(&dir, &times, &coords, &energy, &outs)?;
    let mut stdout = std::io::stdout().lock();
    let _ = writeln!(
        stdout,
        "{}: t = 0..{} s, {} steps ({} rejected), {} rhs evaluations, max relative energy drift {:.2e}, {:.1} ms; wrote {} and {} plots",
        model.name,
        a.t_end,
        stats.accepted,
        stats.rejected,
        stats.rhs_evaluations,
        drift,
        wall.as_secs_f64() * 1e3,
        path.display(),
        plots.len()
    );
    Ok(())
}

/// A failed rhs, by the generated code's return code.
#[derive(Debug)]
struct RhsError(i32);

impl std::fmt::Display for RhsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            sinew_codegen::optimize::CODE_SINGULAR => write!(f, "the mass matrix is singular"),
            _ => write!(f, "a value is not finite"),
        }
    }
}

/// A progress bar on stderr for runs longer than about a second, and only
/// on a terminal (indicatif draws nothing when stderr is piped).
struct Progress {
    t_end: f64,
    started: Instant,
    bar: Option<indicatif::ProgressBar>,
    checks: u32,
}

impl Progress {
    fn new(t_end: f64, started: Instant) -> Progress {
        Progress {
            t_end,
            started,
            bar: None,
            checks: 0,
        }
    }

    fn update(&mut self, t: f64) {
        // Look at the clock only every 64 steps: this runs in the hot loop.
        self.checks = self.checks.wrapping_add(1);
        if self.bar.is_none() && self.checks % 64 == 0 && self.started.elapsed().as_secs_f64() > 1.0
        {
            let bar = indicatif::ProgressBar::new(1000).with_elapsed(self.started.elapsed());
            bar.set_style(
                indicatif::ProgressStyle::with_template("{bar:40} t = {msg} s  {elapsed}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            self.bar = Some(bar);
        }
        if let Some(bar) = &self.bar {
            bar.set_position((1000.0 * t / self.t_end) as u64);
            bar.set_message(format!("{t:.3}"));
        }
    }

    fn finish(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}
