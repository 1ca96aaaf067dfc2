//! `sinew sweep`: the outputs (path lengths, moment arms, anything the model
//! declares) over a range of one coordinate, as CSV and plots — the
//! moment-arm-against-angle figure of every muscle study.

use std::io::Write;
use std::path::PathBuf;

use sinew_codegen::Model;
use sinew_codegen::expr::{Evaluator, Inputs};

use super::simulate::assignments;

/// The options of `sinew sweep`.
#[derive(clap::Args)]
pub struct Args {
    /// The coordinate to vary.
    #[arg(long)]
    pub coordinate: String,
    /// Its first value.
    #[arg(long, allow_negative_numbers = true)]
    pub from: f64,
    /// Its last value.
    #[arg(long, allow_negative_numbers = true)]
    pub to: f64,
    /// Intervals between the first and the last value.
    #[arg(long, default_value_t = 200)]
    pub steps: usize,
    /// Parameter values, e.g. R=1.2,k=30.
    #[arg(long)]
    pub set: Vec<String>,
    /// The other coordinates (default: their initial values).
    #[arg(long)]
    pub init: Vec<String>,
    /// Speeds, for outputs that use them (default: the initial speeds).
    #[arg(long)]
    pub speeds: Vec<String>,
    /// Output directory (default ./sinew-out/MODEL/).
    #[arg(long)]
    pub out: Option<String>,
}

/// The most samples a sweep takes.
const MAX_STEPS: usize = 1_000_000;

pub fn run(model: &Model, args: &Args) -> i32 {
    match sweep(model, args) {
        Ok(()) => 0,
        Err(msg) => {
            eprintln!("sinew: error: {msg}");
            1
        }
    }
}

fn sweep(model: &Model, a: &Args) -> Result<(), String> {
    let qnames: Vec<String> = model.coordinates.iter().map(|c| c.name.clone()).collect();
    let pnames: Vec<String> = model.parameters.iter().map(|p| p.name.clone()).collect();
    let k = qnames
        .iter()
        .position(|n| *n == a.coordinate)
        .ok_or_else(|| {
            format!(
                "--coordinate: unknown coordinate `{}` (the model has {})",
                a.coordinate,
                qnames.join(", ")
            )
        })?;
    if !(a.from.is_finite() && a.to.is_finite()) || a.from == a.to {
        return Err(format!(
            "--from and --to must be finite and different, got {} and {}",
            a.from, a.to
        ));
    }
    if a.steps == 0 || a.steps > MAX_STEPS {
        return Err(format!(
            "--steps must be in 1..={MAX_STEPS}, got {}",
            a.steps
        ));
    }
    if model.outputs.is_empty() {
        return Err(format!(
            "{} declares no outputs to sweep; add `output(…)` lines",
            model.name
        ));
    }
    let mut params = model.default_params();
    for (i, v) in assignments(&a.set, &pnames, "set")? {
        params[i] = v;
    }
    let mut q: Vec<f64> = model.coordinates.iter().map(|c| c.initial_value).collect();
    let mut qd: Vec<f64> = model.coordinates.iter().map(|c| c.initial_speed).collect();
    for (i, v) in assignments(&a.init, &qnames, "init")? {
        q[i] = v;
    }
    for (i, v) in assignments(&a.speeds, &qnames, "speeds")? {
        qd[i] = v;
    }
    let z = model.initial_states();
    let u = model.default_inputs();
    // The model's constraints, in its own words, at the first point.
    q[k] = a.from;
    model
        .evaluate(&params, &q, &qd)
        .map_err(|e| format!("at {} = {}: {e}", a.coordinate, a.from))?;
    let roots: Vec<_> = model.outputs.iter().map(|o| o.expr).collect();
    let ev = Evaluator::new(&model.arena, &roots);
    let mut xs = Vec::with_capacity(a.steps + 1);
    let mut ys: Vec<Vec<f64>> = Vec::with_capacity(a.steps + 1);
    for s in 0..=a.steps {
        let x = a.from + (a.to - a.from) * s as f64 / a.steps as f64;
        q[k] = x;
        // A muscle's equilibrium state follows the swept coordinate.
        let z = if model.states.iter().any(|z| z.defined_by.is_some()) {
            model
                .initial_states_at(&params, &q, &u)
                .map_err(|e| format!("at {} = {x}: {e}", a.coordinate))?
        } else {
            z.clone()
        };
        let y = ev.eval(&Inputs {
            params: &params,
            q: &q,
            qd: &qd,
            qdd: &[],
            z: &z,
            u: &u,
        });
        if let Some(i) = y.iter().position(|v| !v.is_finite()) {
            return Err(format!(
                "output `{}` is not finite at {} = {x}",
                model.outputs[i].name, a.coordinate
            ));
        }
        xs.push(x);
        ys.push(y);
    }

    let dir = a
        .out
        .as_ref()
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("sinew-out").join(&model.name));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let path = dir.join("sweep.csv");
    let mut csv = String::new();
    csv.push_str(&a.coordinate);
    for o in &model.outputs {
        csv.push(',');
        csv.push_str(&o.name);
    }
    csv.push('\n');
    for (x, y) in xs.iter().zip(&ys) {
        csv.push_str(&format!("{x:?}"));
        for v in y {
            csv.push_str(&format!(",{v:?}"));
        }
        csv.push('\n');
    }
    super::atomic_write(&path, csv.as_bytes())?;
    let mut plots = Vec::new();
    for (i, o) in model.outputs.iter().enumerate() {
        let curve = super::plots::Curve {
            name: &o.name,
            values: ys.iter().map(|y| y[i]).collect(),
        };
        let stem = dir.join(format!("sweep_{}", o.name));
        let title = format!("{} over {}", o.name, a.coordinate);
        plots.extend(super::plots::plot(
            &stem,
            &title,
            (&a.coordinate, &o.name),
            &xs,
            std::slice::from_ref(&curve),
        )?);
    }
    let _ = writeln!(
        std::io::stdout().lock(),
        "{}: {} from {} to {} in {} steps; wrote {} and {} plots",
        model.name,
        a.coordinate,
        a.from,
        a.to,
        a.steps,
        path.display(),
        plots.len()
    );
    Ok(())
}
