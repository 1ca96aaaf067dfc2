//! `sinew simulate`: run a model from its file, evaluated by the compiled
//! tape (no compiler needed) or the compiled C ([`super::backend`]), and
//! write the trajectory as CSV and plots.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use sinew_codegen::Model;
use sinew_codegen::optimize::Program;
use sinew_integrate::{self as integrate, IntegrateError, Options};

/// The options of `sinew simulate`.
#[derive(clap::Args)]
pub struct Args {
    /// Parameter values, e.g. R=1.2,k=30 (others keep their defaults).
    #[arg(long)]
    pub set: Vec<String>,
    /// Initial coordinates, e.g. theta=0.8,phi=0.1.
    #[arg(long)]
    pub init: Vec<String>,
    /// Initial speeds, e.g. theta=0.5.
    #[arg(long)]
    pub speeds: Vec<String>,
    /// End time in seconds.
    #[arg(long, default_value_t = 10.0)]
    pub t_end: f64,
    /// Output interval in seconds.
    #[arg(long, default_value_t = 0.01)]
    pub dt_out: f64,
    #[arg(long, default_value_t = 1e-10)]
    pub rtol: f64,
    #[arg(long, default_value_t = 1e-10)]
    pub atol: f64,
    /// dop853 or dopri5 (adaptive, explicit), rk4 (fixed step), or bdf
    /// (implicit, for stiff models; needs the `bdf` feature).
    #[arg(long, default_value = "dop853")]
    pub method: String,
    /// The Jacobian `--method bdf` uses: exact (the model's generated
    /// jacobian) or differences (forward differences of the rhs).
    #[arg(long, default_value = "exact")]
    pub jacobian: String,
    /// The most integrator steps (accepted and rejected) before giving up.
    #[arg(long, default_value_t = 1_000_000)]
    pub max_steps: usize,
    /// The largest trajectory CSV to write, in GB; a finer grid is refused
    /// before the run (as is one that would not fit on the disk).
    #[arg(long, default_value_t = MAX_CSV_GB)]
    pub max_csv_gb: f64,
    /// Output directory (default ./sinew-out/MODEL/).
    #[arg(long)]
    pub out: Option<String>,
    /// tape (the compiled tape, no compiler needed) or c (the generated
    /// C, compiled by the system's C compiler and loaded).
    #[arg(long, default_value = "tape")]
    pub backend: String,
    /// Constant inputs, e.g. e_flexor=1,tau=0.5 (others keep their defaults).
    #[arg(long)]
    pub input: Vec<String>,
    /// Inputs over time from a CSV file: a column `t` and a column per
    /// input name, linearly interpolated (held constant outside its range).
    #[arg(long)]
    pub input_csv: Option<String>,
}

/// The inputs u(t) of a run: constants, or columns of a table over t.
pub(super) struct Inputs {
    constant: Vec<f64>,
    /// The columns a CSV gives.
    table: Vec<Column>,
}

/// One input over time: (its index, times, values).
type Column = (usize, Vec<f64>, Vec<f64>);

impl Inputs {
    pub(super) fn new(model: &Model, a: &Args) -> Result<Inputs, String> {
        let names: Vec<String> = model.inputs.iter().map(|u| u.name.clone()).collect();
        let mut constant = model.default_inputs();
        if !a.input.is_empty() && names.is_empty() {
            return Err(format!("--input: {} has no inputs", model.name));
        }
        for (i, v) in assignments(&a.input, &names, "input")? {
            constant[i] = v;
        }
        let mut table = Vec::new();
        if let Some(path) = &a.input_csv {
            table = read_input_csv(path, &names)?;
        }
        Ok(Inputs { constant, table })
    }

    /// The number of inputs.
    pub(super) fn len(&self) -> usize {
        self.constant.len()
    }

    /// u(t) into `out`.
    pub(super) fn at(&self, t: f64, out: &mut [f64]) {
        out.copy_from_slice(&self.constant);
        for (i, ts, vs) in &self.table {
            out[*i] = interpolate(ts, vs, t);
        }
    }
}

/// Linear interpolation in a table sorted by time, constant beyond its ends.
fn interpolate(ts: &[f64], vs: &[f64], t: f64) -> f64 {
    let k = ts.partition_point(|&x| x <= t);
    if k == 0 {
        return vs[0];
    }
    if k == ts.len() {
        return vs[ts.len() - 1];
    }
    let (t0, t1) = (ts[k - 1], ts[k]);
    let w = (t - t0) / (t1 - t0);
    vs[k - 1] + w * (vs[k] - vs[k - 1])
}

fn read_input_csv(path: &str, names: &[String]) -> Result<Vec<Column>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("--input-csv {path}: {e}"))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, head) = lines
        .next()
        .ok_or_else(|| format!("--input-csv {path}: the file is empty"))?;
    let cols: Vec<&str> = head.split(',').map(str::trim).collect();
    let tcol = cols
        .iter()
        .position(|c| *c == "t")
        .ok_or_else(|| format!("--input-csv {path}: no column `t` in the header"))?;
    let mut which = Vec::new();
    for (k, c) in cols.iter().enumerate() {
        if k == tcol {
            continue;
        }
        let i = names.iter().position(|n| n == c).ok_or_else(|| {
            format!(
                "--input-csv {path}: column `{c}` is not an input (the model has {})",
                if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(", ")
                }
            )
        })?;
        which.push((k, i));
    }
    let mut ts = Vec::new();
    let mut vals: Vec<Vec<f64>> = vec![Vec::new(); which.len()];
    for (ln, line) in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if cells.len() != cols.len() {
            return Err(format!(
                "--input-csv {path}:{}: expected {} values, found {}",
                ln + 1,
                cols.len(),
                cells.len()
            ));
        }
        let num = |k: usize| -> Result<f64, String> {
            let v: f64 = cells[k].parse().map_err(|_| {
                format!(
                    "--input-csv {path}:{}: `{}` is not a number",
                    ln + 1,
                    cells[k]
                )
            })?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(format!(
                    "--input-csv {path}:{}: `{}` is not finite",
                    ln + 1,
                    cells[k]
                ))
            }
        };
        let t = num(tcol)?;
        if ts.last().is_some_and(|&p: &f64| t <= p) {
            return Err(format!(
                "--input-csv {path}:{}: times must increase (t = {t})",
                ln + 1
            ));
        }
        ts.push(t);
        for (j, (k, _)) in which.iter().enumerate() {
            vals[j].push(num(*k)?);
        }
    }
    if ts.is_empty() {
        return Err(format!("--input-csv {path}: no rows"));
    }
    Ok(which
        .into_iter()
        .zip(vals)
        .map(|((_, i), v)| (i, ts.clone(), v))
        .collect())
}

/// `name=value,name=value` into (index, value) pairs of `names`.
pub(super) fn assignments(
    texts: &[String],
    names: &[String],
    what: &str,
) -> Result<Vec<(usize, f64)>, String> {
    let mut out = Vec::new();
    // The option may be repeated (`--input a=1 --input b=2`) or take a list.
    for part in texts
        .iter()
        .flat_map(|t| t.split(','))
        .filter(|s| !s.trim().is_empty())
    {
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

/// The largest CSV a run writes without being asked (`--max-csv-gb`).
const MAX_CSV_GB: f64 = 10.0;

fn simulate(model: &Model, a: &Args) -> Result<(), String> {
    if !(a.t_end > 0.0 && a.t_end.is_finite()) {
        return Err(format!("--t-end must be positive, got {}", a.t_end));
    }
    if !(a.dt_out > 0.0 && a.dt_out <= a.t_end) {
        return Err(format!("--dt-out must be in (0, t-end], got {}", a.dt_out));
    }
    if a.max_steps == 0 {
        return Err("--max-steps must be at least 1".into());
    }
    if !["dop853", "dopri5", "rk4", "bdf"].contains(&a.method.as_str()) {
        return Err(format!(
            "--method must be dop853, dopri5, rk4 or bdf, not `{}`",
            a.method
        ));
    }
    if !(a.rtol > 0.0 && a.rtol.is_finite()) {
        return Err(format!(
            "--rtol must be positive and finite, got {}",
            a.rtol
        ));
    }
    if !(a.atol >= 0.0 && a.atol.is_finite()) {
        return Err(format!(
            "--atol must be zero or positive and finite, got {}",
            a.atol
        ));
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
        .chain(model.initial_states())
        .collect();
    let inputs = Inputs::new(model, a)?;
    let mut u0 = vec![0.0; model.nu()];
    inputs.at(0.0, &mut u0);
    for (i, v) in assignments(&a.init, &qnames, "init")? {
        x0[i] = v;
    }
    for (i, v) in assignments(&a.speeds, &qnames, "speeds")? {
        x0[n + i] = v;
    }
    // States defined by an equation (a muscle's equilibrium) are solved
    // again at these parameters, coordinates and inputs.
    if model.states.iter().any(|z| z.defined_by.is_some()) {
        let z = model
            .initial_states_at(&params, &x0[..n], &u0)
            .map_err(|e| format!("at the initial state: {e}"))?;
        x0[2 * n..].copy_from_slice(&z);
    }
    // Declared constraints and a first evaluation, with the model's own words.
    model
        .evaluator()
        .evaluate_with(&params, &x0[..n], &x0[n..2 * n], &x0[2 * n..], &u0)
        .map_err(|e| format!("at the initial state: {e}"))?;

    // The derivatives only when the run uses them.
    let needs_jacobian = a.method == "bdf" && a.jacobian == "exact";
    let program = Program::build_with(
        model,
        if needs_jacobian {
            sinew_codegen::optimize::Derivatives::On
        } else {
            sinew_codegen::optimize::Derivatives::Off
        },
    );
    let mut fns = super::backend::load(&a.backend, &program)?;
    let mut c = vec![0.0; program.nc];
    fns.prepare(&params, &mut c)
        .map_err(|_| "prepare failed".to_string())?;
    let exact_jacobian = match a.jacobian.as_str() {
        "exact" => true,
        "differences" => false,
        other => {
            return Err(format!(
                "--jacobian must be exact or differences, not `{other}`"
            ));
        }
    };
    // rhs and the Jacobian share the backend (one call at a time).
    let fns = std::cell::RefCell::new(fns);

    let mut ubuf = u0.clone();
    let mut rhs = |t: f64, x: &[f64], out: &mut [f64]| -> Result<(), RhsError> {
        inputs.at(t, &mut ubuf);
        fns.borrow_mut().rhs(x, &ubuf, &c, out).map_err(RhsError)
    };
    let mut ujac = u0.clone();
    let mut jacobian = |t: f64, x: &[f64], out: &mut [f64]| -> Result<(), RhsError> {
        inputs.at(t, &mut ujac);
        fns.borrow_mut()
            .jacobian(x, &ujac, &c, out)
            .map_err(RhsError)
    };

    // Samples on the output grid, from the dense output, streamed to the
    // CSV as they come.
    let dir = a
        .out
        .as_ref()
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("sinew-out").join(&model.name));
    let path = dir.join("trajectory.csv");
    let speed_names: Vec<String> = qnames.iter().map(|q| format!("{q}_dot")).collect();
    let mut names: Vec<&str> = qnames.iter().map(String::as_str).collect();
    names.extend(speed_names.iter().map(String::as_str));
    names.extend(model.states.iter().map(|z| z.name.as_str()));
    let mut extra_names: Vec<&str> = model.outputs.iter().map(|o| o.name.as_str()).collect();
    extra_names.push("energy");
    // Refused before anything is created.
    check_output_size(a, &dir, names.len() + extra_names.len() + 1)?;
    std::fs::create_dir_all(&dir).map_err(|e| format!("--out {}: {e}", dir.display()))?;
    let mut rec =
        super::record::Recorder::new(&path, &names, &extra_names, &fns, &c, &inputs, program.ny)?;
    let mut traj = integrate::Grid::new(x0.len(), a.dt_out, a.t_end);
    traj.start(&x0, &mut rec);
    super::record::catch_interrupts();
    let mut events = 0usize;
    let started = Instant::now();
    let mut progress = Progress::new(a.t_end, started);
    let stats = match a.method.as_str() {
        "dop853" | "dopri5" => {
            let mut opts = Options {
                rtol: a.rtol,
                atol: a.atol,
                max_steps: a.max_steps,
                ..Options::default()
            };
            'adaptive: {
            let mut switches = Switches::new(model, &params, &inputs);
            let mut stats = integrate::Stats::default();
            let (mut t, mut x) = (0.0, x0.clone());
            loop {
                let mut event: Option<Crossing> = None;
                switches.reset(t, &x);
                let sample = |step: &integrate::DenseStep, x1: &[f64]| {
                    if super::record::interrupted() {
                        return integrate::Flow::Stop;
                    }
                    progress.update(step.t1());
                    match switches.crossing(step, x1) {
                        Some(te) => {
                            let mut xe = vec![0.0; x1.len()];
                            step.eval(te, &mut xe);
                            let mut xs = vec![0.0; x1.len()];
                            step.eval(step.t0, &mut xs);
                            event = Some(Crossing {
                                t: te,
                                x: xe,
                                step_t0: step.t0,
                                step_x0: xs,
                                h: step.h,
                            });
                            integrate::Flow::Stop
                        }
                        None => traj.sample(step, &mut rec),
                    }
                };
                let mut left = opts.clone();
                left.max_steps = a.max_steps.saturating_sub(stats.accepted + stats.rejected).max(1);
                if let Err(e) = adaptive_run(&a.method, &mut rhs, (t, &x, a.t_end), &left, sample, &mut stats) {
                    break 'adaptive Err(e);
                }
                // The step that crossed evaluated the rhs on both sides of
                // the switch, which its error estimate does not see (a
                // jump of 3e-9 in the wrapped seed's energy at rtol 1e-10):
                // the state at the switch comes from integrating again from
                // the step's start up to it, every stage on one side.
                let event = match event {
                    Some(Crossing {
                        t: te,
                        x: xe,
                        step_t0: ts,
                        step_x0: xs,
                        h,
                    }) if te - ts > 1e-14 * te.abs().max(1.0) => {
                        let mut to_event = opts.clone();
                        to_event.first_step = Some(te - ts);
                        to_event.max_steps =
                            a.max_steps.saturating_sub(stats.accepted + stats.rejected).max(1);
                        // The last step ends at t_e.
                        let mut x_at_event = xe;
                        let sample = |step: &integrate::DenseStep, x1: &[f64]| {
                            x_at_event.copy_from_slice(x1);
                            traj.sample_until(step, te, &mut rec)
                        };
                        let span = (ts, &xs[..], te);
                        if let Err(e) = adaptive_run(&a.method, &mut rhs, span, &to_event, sample, &mut stats) {
                            break 'adaptive Err(e);
                        }
                        Some((te, x_at_event, h))
                    }
                    Some(c) => Some((c.t, c.x, c.h)),
                    None => None,
                };
                match event {
                    Some((te, xe, h)) if te < a.t_end => {
                        events += 1;
                        (t, x) = (te, xe);
                        // Restart with the step size that reached the event,
                        // not a fresh estimate and its rejections.
                        opts.first_step = Some(h);
                    }
                    _ => break,
                }
            }
            Ok(stats)
            }
        }
        "rk4" => {
            let m = (a.dt_out / 1e-3).round().max(1.0);
            let h = a.dt_out / m;
            let steps = a.t_end / h;
            if steps > a.max_steps as f64 {
                return Err(format!(
                    "--method rk4 takes {steps:.3e} steps of {h:e} s to --t-end {}, more than --max-steps {}",
                    a.t_end, a.max_steps
                ));
            }
            integrate::rk4(rhs, 0.0, &x0, a.t_end, h, |t, x| {
                if super::record::interrupted() {
                    return integrate::Flow::Stop;
                }
                progress.update(t);
                traj.record(t, x, &mut rec)
            })
        }
        "bdf" => bdf(
            &mut rhs,
            exact_jacobian.then_some(&mut jacobian),
            &x0,
            a,
            &mut traj,
            &mut rec,
            &mut progress,
        ),
        other => {
            return Err(format!(
                "--method must be dop853, dopri5, rk4 or bdf, not `{other}`"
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

    if super::record::interrupted() {
        return Err(format!(
            "interrupted at sample {} (nothing written)",
            traj.taken()
        ));
    }
    if let Some(e) = rec.error.take() {
        return Err(e);
    }
    if !traj.is_complete() {
        return Err(format!(
            "the run ended at sample {} of {}",
            traj.taken(),
            integrate::Grid::points(a.dt_out, a.t_end)
        ));
    }
    let drift = rec.drift();
    let kept = rec.finish()?;
    let coords: Vec<super::plots::Curve<'_>> = qnames
        .iter()
        .enumerate()
        .map(|(i, name)| super::plots::Curve {
            name,
            values: kept.x.iter().map(|x| x[i]).collect(),
        })
        .collect();
    let outs: Vec<super::plots::Curve<'_>> = model
        .outputs
        .iter()
        .enumerate()
        .map(|(i, o)| super::plots::Curve {
            name: &o.name,
            values: kept.y.iter().map(|y| y[i]).collect(),
        })
        .collect();
    let mut plots = super::plots::all(&dir, &kept.t, &coords, &kept.energy, &outs)?;
    plots.extend(super::picture::draw(
        &dir, model, &params, &kept.t, &kept.x,
    )?);
    let mut stdout = std::io::stdout().lock();
    let _ = writeln!(
        stdout,
        "{}: t = 0..{} s, {} steps ({} rejected), {} rhs evaluations{}{}, max relative energy drift {:.2e}, {:.1} ms; wrote {} and {} plots",
        model.name,
        a.t_end,
        stats.accepted,
        stats.rejected,
        stats.rhs_evaluations,
        match stats.jacobian_evaluations {
            0 => String::new(),
            n => format!(", {n} exact Jacobians"),
        },
        match events {
            0 => String::new(),
            1 => ", 1 switch located".to_string(),
            n => format!(", {n} switches located"),
        },
        drift,
        wall.as_secs_f64() * 1e3,
        path.display(),
        plots.len()
    );
    Ok(())
}

/// Refuses, before the run, a CSV that would not fit on the output's file
/// system or is larger than `--max-csv-gb`.
fn check_output_size(a: &Args, dir: &std::path::Path, columns: usize) -> Result<(), String> {
    if a.max_csv_gb.is_nan() || a.max_csv_gb <= 0.0 {
        return Err(format!(
            "--max-csv-gb must be positive, got {}",
            a.max_csv_gb
        ));
    }
    let samples = (a.t_end / a.dt_out).round() + 1.0;
    let bytes = super::record::estimated_bytes(samples, columns);
    if bytes > a.max_csv_gb * 1e9 {
        return Err(format!(
            "--dt-out {:e} over --t-end {:e} makes {} samples, a CSV of about {}, more than --max-csv-gb {} (raise --dt-out or --max-csv-gb)",
            a.dt_out,
            a.t_end,
            if samples.is_finite() {
                format!("{samples:.3e}")
            } else {
                "uncountably many".to_string()
            },
            size(bytes),
            a.max_csv_gb
        ));
    }
    if let Some(free) = super::record::free_bytes(dir)
        && bytes > free
    {
        return Err(format!(
            "--dt-out {:e} over --t-end {:e} makes a CSV of about {}, more than the {} free in {} (raise --dt-out)",
            a.dt_out,
            a.t_end,
            size(bytes),
            size(free),
            dir.display()
        ));
    }
    Ok(())
}

/// A byte count for a message: "3.2 GB", "1.7e11 GB".
fn size(bytes: f64) -> String {
    let gb = bytes / 1e9;
    if gb < 1e5 {
        format!("{gb:.1} GB")
    } else {
        format!("{gb:.1e} GB")
    }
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

/// One run of DOP853 or DOPRI5 over (t0, x0, t_end), its counts added to
/// `stats`.
fn adaptive_run<F, O>(
    method: &str,
    rhs: &mut F,
    (t0, x0, t_end): (f64, &[f64], f64),
    opts: &Options,
    sample: O,
    stats: &mut integrate::Stats,
) -> Result<(), IntegrateError<RhsError>>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), RhsError>,
    O: FnMut(&integrate::DenseStep, &[f64]) -> integrate::Flow,
{
    let s = if method == "dop853" {
        integrate::dop853(rhs, t0, x0, t_end, opts, sample)?
    } else {
        integrate::dopri5(rhs, t0, x0, t_end, opts, sample)?
    };
    stats.accepted += s.accepted;
    stats.rejected += s.rejected;
    stats.rhs_evaluations += s.rhs_evaluations;
    Ok(())
}

/// Where a step crossed a switch: the time and the dense state there, and
/// the step (start, state at the start, size).
struct Crossing {
    t: f64,
    x: Vec<f64>,
    step_t0: f64,
    step_x0: Vec<f64>,
    h: f64,
}

/// The model's switching functions ([`Model::switching_functions`]) along
/// a run: a step across which one changes sign ends at the first such
/// time, and the run restarts there, so no step straddles a change of
/// formula (a path's contact, a `piecewise`).
struct Switches<'a> {
    eval: sinew_codegen::expr::Evaluator,
    params: Vec<f64>,
    n: usize,
    signs: Vec<bool>,
    buf: Vec<f64>,
    inputs: &'a Inputs,
    u: Vec<f64>,
    /// The function that changed sign at the last event, and its sign after.
    crossed: Option<(usize, bool)>,
}

impl<'a> Switches<'a> {
    fn new(model: &Model, params: &[f64], inputs: &'a Inputs) -> Switches<'a> {
        let (arena, fns) = model.switching_functions();
        Switches {
            eval: sinew_codegen::expr::Evaluator::new(&arena, &fns),
            params: params.to_vec(),
            n: model.nq(),
            signs: Vec::new(),
            buf: vec![0.0; 2 * model.nq() + model.nz()],
            inputs,
            u: model.default_inputs(),
            crossed: None,
        }
    }

    fn eval_at(
        eval: &sinew_codegen::expr::Evaluator,
        params: &[f64],
        n: usize,
        x: &[f64],
        u: &[f64],
    ) -> Vec<f64> {
        eval.eval(&sinew_codegen::expr::Inputs {
            params,
            q: &x[..n],
            qd: &x[n..2 * n],
            qdd: &[],
            z: &x[2 * n..],
            u,
        })
    }

    fn values(&mut self, t: f64, x: &[f64]) -> Vec<f64> {
        self.inputs.at(t, &mut self.u);
        Self::eval_at(&self.eval, &self.params, self.n, x, &self.u)
    }

    /// The signs at a (re)start. The function that crossed at the event
    /// counts as crossed, even where the state integrated again up to the
    /// event (see the caller) lies a hair before its zero: it would cross
    /// again within 1e-11 s, one switch counted twice.
    fn reset(&mut self, t: f64, x: &[f64]) {
        self.signs = self.values(t, x).iter().map(|v| *v > 0.0).collect();
        if let Some((k, after)) = self.crossed.take() {
            self.signs[k] = after;
        }
    }

    /// The first time in `step` where a switching function changes sign.
    fn crossing(&mut self, step: &integrate::DenseStep, x1: &[f64]) -> Option<f64> {
        if self.signs.is_empty() {
            return None;
        }
        let now: Vec<bool> = self
            .values(step.t1(), x1)
            .iter()
            .map(|v| *v > 0.0)
            .collect();
        let mut first: Option<(f64, usize)> = None;
        let tol = 1e-14 * step.t1().abs().max(1.0);
        for (k, (&was, &is)) in self.signs.iter().zip(&now).enumerate() {
            if was == is {
                continue;
            }
            let (eval, params, n, inputs) = (&self.eval, &self.params, self.n, self.inputs);
            let u = &mut self.u;
            let te = step.locate_sign_change(&mut self.buf, tol, |t, x| {
                inputs.at(t, u);
                let v = Self::eval_at(eval, params, n, x, u)[k];
                // The sign test of the generated code: `v > 0` or not.
                if v > 0.0 { 1.0 } else { -1.0 }
            });
            if let Some(te) = te
                && first.is_none_or(|(f, _)| te < f)
            {
                first = Some((te, k));
            }
        }
        match first {
            None => {
                self.signs = now;
                None
            }
            Some((te, k)) => {
                self.crossed = Some((k, now[k]));
                Some(te)
            }
        }
    }
}

/// diffsol's BDF on the same rhs; samples on the grid by linear
/// interpolation between its accepted steps (it has no dense output here).
#[cfg(feature = "bdf")]
fn bdf(
    rhs: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), RhsError>,
    jacobian: Option<&mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), RhsError>>,
    x0: &[f64],
    a: &Args,
    traj: &mut integrate::Grid,
    rec: &mut super::record::Recorder<'_>,
    progress: &mut Progress,
) -> Result<integrate::Stats, IntegrateError<RhsError>> {
    let opts = Options {
        rtol: a.rtol,
        atol: a.atol,
        max_steps: a.max_steps,
        ..Options::default()
    };
    let mut prev: Option<(f64, Vec<f64>)> = None;
    let observe = |t: f64, x: &[f64]| {
        if super::record::interrupted() {
            return integrate::Flow::Stop;
        }
        progress.update(t);
        let flow = match &prev {
            Some((t0, x_0)) => traj.sample_linear(*t0, x_0, t, x, rec),
            None => integrate::Flow::Continue,
        };
        prev = Some((t, x.to_vec()));
        flow
    };
    match jacobian {
        Some(jac) => {
            integrate::implicit::bdf_with_jacobian(rhs, jac, 0.0, x0, a.t_end, &opts, observe)
        }
        None => integrate::implicit::bdf(rhs, 0.0, x0, a.t_end, &opts, observe),
    }
}

#[cfg(not(feature = "bdf"))]
fn bdf(
    _rhs: &mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), RhsError>,
    _jacobian: Option<&mut impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), RhsError>>,
    _x0: &[f64],
    _a: &Args,
    _traj: &mut integrate::Grid,
    _rec: &mut super::record::Recorder<'_>,
    _progress: &mut Progress,
) -> Result<integrate::Stats, IntegrateError<RhsError>> {
    Err(IntegrateError::InvalidInput(
        "--method bdf needs sinew built with the `bdf` feature (cargo install sinew-codegen --features bdf)",
    ))
}
