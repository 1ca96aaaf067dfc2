//! `sinew linearize`: A = ∂ẋ/∂x and B = ∂ẋ/∂u at a state, or at the static
//! equilibrium nearest the initial state; their eigenvalues with natural
//! frequencies and damping ratios; a JSON file. Also the exact Jacobians
//! `sinew eval --jacobian` adds to its answers ([`Derivatives`]).

use std::fmt::Write as _;
use std::path::PathBuf;

use nalgebra::{DMatrix, DVector};
use serde_json::{Value, json};
use sinew_codegen::Model;
use sinew_codegen::optimize::tape::{Registers, Tape};
use sinew_codegen::optimize::{CODE_INVALID_PARAMETERS, CODE_SINGULAR, Kind, Program};

use super::simulate::assignments;

/// The options of `sinew linearize`.
#[derive(clap::Args)]
pub struct Args {
    /// Coordinates of the state, e.g. theta=0.8,phi=0.1 (others keep their
    /// initial values).
    #[arg(long)]
    pub at: Vec<String>,
    /// Speeds of the state, e.g. theta=0.5 (others keep their initial speeds).
    #[arg(long)]
    pub speeds: Vec<String>,
    /// First-order states, e.g. a_flexor=0.2 (others keep their initial values).
    #[arg(long)]
    pub states: Vec<String>,
    /// Inputs, e.g. tau=0.5 (others keep their defaults).
    #[arg(long)]
    pub input: Vec<String>,
    /// Parameter values, e.g. R=1.2,k=30.
    #[arg(long)]
    pub set: Vec<String>,
    /// Linearize at the static equilibrium nearest the state (q̇ = 0, q̈ = 0,
    /// ż = 0; Newton on the coordinates and the states with the exact
    /// Jacobian).
    #[arg(long)]
    pub equilibrium: bool,
    /// Where to write the JSON (default ./sinew-out/MODEL/linearization.json).
    #[arg(long)]
    pub out: Option<String>,
}

/// The exact Jacobians of a model through the tape, parameters prepared once.
pub(super) struct Derivatives {
    tape: Tape,
    regs: Registers,
    c: Vec<f64>,
    nx: usize,
    nu: usize,
    constraints: Vec<String>,
}

impl Derivatives {
    pub(super) fn new(model: &Model) -> Derivatives {
        // Through the tape, so no size budget: always the derivatives.
        let program = Program::build_with(model, sinew_codegen::optimize::Derivatives::On);
        Derivatives {
            tape: Tape::new(&program),
            regs: Registers::default(),
            c: vec![0.0; program.nc],
            nx: program.nx(),
            nu: program.nu,
            constraints: program.constraints.clone(),
        }
    }

    /// Checks the parameters against the model's constraints and prepares.
    pub(super) fn prepare(&mut self, params: &[f64]) -> Result<(), String> {
        let mut none: [f64; 0] = [];
        if self
            .tape
            .run(
                Kind::CheckParameters,
                &[],
                &[],
                &[],
                params,
                &mut none,
                &mut self.regs,
            )
            .is_err()
        {
            return Err(format!(
                "the parameters violate a constraint ({})",
                self.constraints.join("; ")
            ));
        }
        self.tape
            .run(
                Kind::Prepare,
                &[],
                &[],
                &[],
                params,
                &mut self.c,
                &mut self.regs,
            )
            .map_err(|_| "the parameters give non-finite constants".to_string())
    }

    fn call(&mut self, kind: Kind, x: &[f64], u: &[f64], n_out: usize) -> Result<Vec<f64>, String> {
        let mut out = vec![0.0; n_out];
        self.tape
            .run_state(kind, x, u, &self.c, &[], &mut out, &mut self.regs)
            .map_err(|code| match code {
                CODE_SINGULAR => "the mass matrix is singular at this state".to_string(),
                CODE_INVALID_PARAMETERS => "the parameters violate a constraint".to_string(),
                _ => format!("{} is not finite at this state", kind.name()),
            })?;
        Ok(out)
    }

    pub(super) fn rhs(&mut self, x: &[f64], u: &[f64]) -> Result<Vec<f64>, String> {
        self.call(Kind::Rhs, x, u, self.nx)
    }

    /// ∂ẋ/∂x, row-major.
    pub(super) fn jacobian(&mut self, x: &[f64], u: &[f64]) -> Result<Vec<f64>, String> {
        self.call(Kind::Jacobian, x, u, self.nx * self.nx)
    }

    /// (∂ẋ/∂x, ∂ẋ/∂u), row-major.
    pub(super) fn jacobians(
        &mut self,
        x: &[f64],
        u: &[f64],
    ) -> Result<(Vec<f64>, Vec<f64>), String> {
        let a = self.jacobian(x, u)?;
        let b = self.call(Kind::InputJacobian, x, u, self.nx * self.nu)?;
        Ok((a, b))
    }
}

/// A row-major matrix as JSON rows.
pub(super) fn rows(m: &[f64], cols: usize, rows: usize) -> Value {
    if cols == 0 {
        return json!(vec![Vec::<f64>::new(); rows]);
    }
    json!(m.chunks(cols).map(|r| r.to_vec()).collect::<Vec<_>>())
}

pub fn run(model: &Model, args: &Args) -> i32 {
    match linearize(model, args) {
        Ok(()) => 0,
        Err(msg) => {
            eprintln!("sinew: error: {msg}");
            1
        }
    }
}

/// The static equilibrium nearest `x`: Newton on (q, z) for q̈ = 0 and ż = 0
/// at q̇ = 0 (the same roots as f = 0, M being regular), the exact Jacobian's
/// rows, least squares through the SVD where it is singular (a free
/// coordinate), with step halving so the residual never grows.
fn equilibrium(d: &mut Derivatives, x: &mut [f64], u: &[f64], n: usize) -> Result<usize, String> {
    let nx = x.len();
    let free: Vec<usize> = (0..n).chain(2 * n..nx).collect();
    for v in &mut x[n..2 * n] {
        *v = 0.0;
    }
    let residual = |d: &mut Derivatives, x: &[f64]| -> Result<DVector<f64>, String> {
        let xd = d.rhs(x, u)?;
        Ok(DVector::from_iterator(
            free.len(),
            free.iter().map(|&r| xd[if r < n { n + r } else { r }]),
        ))
    };
    let mut r = residual(d, x)?;
    for iteration in 0..100 {
        let scale = 1.0 + x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if r.amax() <= 1e-12 * scale {
            return Ok(iteration);
        }
        let j = d.jacobian(x, u)?;
        let rows_of = |r: usize| if r < n { n + r } else { r };
        let jac = DMatrix::from_fn(free.len(), free.len(), |a, b| {
            j[rows_of(free[a]) * nx + free[b]]
        });
        let eps = 1e-12 * jac.amax().max(1e-300);
        let step = jac
            .svd(true, true)
            .solve(&r, eps)
            .map_err(|e| format!("the equilibrium's Newton step failed: {e}"))?;
        let mut t = 1.0;
        loop {
            let mut trial = x.to_vec();
            for (k, &i) in free.iter().enumerate() {
                trial[i] -= t * step[k];
            }
            if let Ok(rt) = residual(d, &trial)
                && rt.norm() < r.norm()
            {
                x.copy_from_slice(&trial);
                r = rt;
                break;
            }
            t /= 2.0;
            if t < 1e-10 {
                return Err(format!(
                    "no static equilibrium found near the state (the residual stays at {:.3e})",
                    r.amax()
                ));
            }
        }
    }
    Err(format!(
        "no static equilibrium found near the state after 100 Newton steps (residual {:.3e})",
        r.amax()
    ))
}

/// An eigenvalue's description: a real mode's time constant, or an
/// oscillatory pair's natural frequency and damping ratio.
fn mode(re: f64, im: f64) -> Value {
    let wn = re.hypot(im);
    if im.abs() <= 1e-12 * wn.max(1e-300) || wn == 0.0 {
        json!({ "re": re, "im": 0.0, "kind": "real", "time_constant": if re != 0.0 { json!(-1.0 / re) } else { Value::Null } })
    } else {
        json!({ "re": re, "im": im, "kind": "oscillatory", "natural_frequency_rad_s": wn,
                "natural_frequency_hz": wn / std::f64::consts::TAU, "damping_ratio": -re / wn + 0.0 })
    }
}

fn linearize(model: &Model, a: &Args) -> Result<(), String> {
    let n = model.nq();
    let names = |v: Vec<&str>| v.into_iter().map(String::from).collect::<Vec<_>>();
    let qnames = names(model.coordinates.iter().map(|c| c.name.as_str()).collect());
    let znames = names(model.states.iter().map(|z| z.name.as_str()).collect());
    let unames = names(model.inputs.iter().map(|u| u.name.as_str()).collect());
    let pnames = names(model.parameters.iter().map(|p| p.name.as_str()).collect());
    let mut params = model.default_params();
    for (i, v) in assignments(&a.set, &pnames, "set")? {
        params[i] = v;
    }
    let mut x: Vec<f64> = model
        .coordinates
        .iter()
        .map(|c| c.initial_value)
        .chain(model.coordinates.iter().map(|c| c.initial_speed))
        .chain(model.initial_states())
        .collect();
    for (i, v) in assignments(&a.at, &qnames, "at")? {
        x[i] = v;
    }
    for (i, v) in assignments(&a.speeds, &qnames, "speeds")? {
        x[n + i] = v;
    }
    if !a.states.is_empty() && znames.is_empty() {
        return Err(format!(
            "--states: {} has no first-order states",
            model.name
        ));
    }
    for (i, v) in assignments(&a.states, &znames, "states")? {
        x[2 * n + i] = v;
    }
    if !a.input.is_empty() && unames.is_empty() {
        return Err(format!("--input: {} has no inputs", model.name));
    }
    let mut u = model.default_inputs();
    for (i, v) in assignments(&a.input, &unames, "input")? {
        u[i] = v;
    }
    // States defined by an equation (a muscle's equilibrium) are solved at
    // this state, parameters and inputs; --states still has the last word.
    if model.states.iter().any(|z| z.defined_by.is_some()) {
        let z = model
            .initial_states_at(&params, &x[..n], &u)
            .map_err(|e| format!("at the state: {e}"))?;
        x[2 * n..].copy_from_slice(&z);
        for (i, v) in assignments(&a.states, &znames, "states")? {
            x[2 * n + i] = v;
        }
    }
    let mut d = Derivatives::new(model);
    d.prepare(&params)?;
    let newton = if a.equilibrium {
        Some(equilibrium(&mut d, &mut x, &u, n)?)
    } else {
        None
    };
    let xdot = d.rhs(&x, &u).map_err(|e| format!("at the state: {e}"))?;
    let (am, bm) = d
        .jacobians(&x, &u)
        .map_err(|e| format!("at the state: {e}"))?;
    let nx = x.len();
    let nu = u.len();
    let eig = DMatrix::from_row_slice(nx, nx, &am).complex_eigenvalues();
    let mut eigs: Vec<(f64, f64)> = eig.iter().map(|c| (c.re, c.im)).collect();
    eigs.sort_by(|p, q| p.0.total_cmp(&q.0).then(q.1.total_cmp(&p.1)));

    let xnames: Vec<String> = qnames
        .iter()
        .cloned()
        .chain(qnames.iter().map(|q| format!("{q}_dot")))
        .chain(znames.iter().cloned())
        .collect();
    let mut text = String::new();
    let _ = writeln!(
        text,
        "{}: linearized at {} ({})",
        model.name,
        if newton.is_some() {
            "the static equilibrium"
        } else {
            "the state"
        },
        xnames
            .iter()
            .zip(&x)
            .map(|(k, v)| format!("{k} = {v:.6}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if let Some(it) = newton {
        let _ = writeln!(text, "equilibrium found in {it} Newton steps");
    }
    let matrix = |text: &mut String, title: &str, m: &[f64], cols: &[String]| {
        let _ = writeln!(text, "{title}:");
        let _ = writeln!(
            text,
            "{:>12} {}",
            "",
            cols.iter()
                .map(|c| format!("{c:>12.12}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
        for (r, name) in xnames.iter().enumerate() {
            let row = &m[r * cols.len()..(r + 1) * cols.len()];
            let _ = writeln!(
                text,
                "{name:>12.12} {}",
                row.iter()
                    .map(|v| format!("{v:>12.5e}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            );
        }
    };
    matrix(&mut text, "A = d xdot/d x", &am, &xnames);
    if nu > 0 {
        matrix(&mut text, "B = d xdot/d u", &bm, &unames);
    }
    let _ = writeln!(text, "eigenvalues of A:");
    let mut modes = Vec::new();
    for &(re, im) in &eigs {
        let m = mode(re, im);
        let line = if m["kind"] == "oscillatory" {
            format!(
                "  {re:>12.5e} {:+.5e}i   ω_n = {:.5e} rad/s ({:.5e} Hz), ζ = {:.5}",
                im,
                m["natural_frequency_rad_s"].as_f64().unwrap_or(0.0),
                m["natural_frequency_hz"].as_f64().unwrap_or(0.0),
                m["damping_ratio"].as_f64().unwrap_or(0.0)
            )
        } else {
            format!("  {re:>12.5e}")
        };
        let _ = writeln!(text, "{line}");
        modes.push(m);
    }
    let report = json!({
        "model": model.name,
        "state_names": xnames,
        "input_names": unames,
        "parameters": pnames.iter().zip(&params).map(|(k, v)| (k.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
        "x": x,
        "u": u,
        "xdot": xdot,
        "equilibrium": newton.is_some(),
        "A": rows(&am, nx, nx),
        "B": rows(&bm, nu, nx),
        "eigenvalues": modes,
    });
    let path = a.out.as_ref().map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from("sinew-out")
            .join(&model.name)
            .join("linearization.json")
    });
    if let Some(dir) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let mut body = serde_json::to_string_pretty(&report).expect("JSON of plain values");
    body.push('\n');
    super::atomic_write(&path, body.as_bytes())?;
    let _ = writeln!(text, "wrote {}", path.display());
    use std::io::Write as _;
    let _ = std::io::stdout().lock().write_all(text.as_bytes());
    Ok(())
}
