//! Subcommands of the `sinew` CLI. Each returns the process exit status:
//! 0 on success, 1 when some input failed, 2 for a bad model or usage.

mod backend;
mod bitmap_text;
mod emit;
mod eval;
mod linearize;
mod picture;
mod plots;
mod record;
mod show;
mod simulate;
mod sweep;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "sinew",
    version,
    about = "Equations of motion for musculoskeletal models, as fast code"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print a model's coordinates, parameters, energies, outputs, M and f.
    Show {
        /// The model file (a Rust function in sinew's model language).
        model: String,
        /// Print LaTeX instead of SymPy's notation.
        #[arg(long)]
        latex: bool,
    },
    /// Evaluate M, f, q̈, T, V and the outputs for JSON lines read on stdin:
    /// {"q":[…], "qd":[…], "params":{"R":1.2}}
    Eval {
        /// The model file.
        model: String,
        /// Also answer the exact Jacobians: "dxdot_dx" (NX rows) and, with
        /// inputs, "dxdot_du".
        #[arg(long)]
        jacobian: bool,
    },
    /// Write the generated Rust, C (header and source) and JSON manifest.
    Emit {
        /// The model file.
        model: String,
        /// The output directory.
        #[arg(long, default_value = ".")]
        out: String,
        /// rust, c or all.
        #[arg(long, default_value = "all")]
        lang: String,
        /// sin and cos by sinew's inlined kernel, or by libm.
        #[arg(long, default_value = "kernel")]
        trig: String,
        /// The exact Jacobians and the implicit form: auto (unless over the
        /// operation budget), on or off.
        #[arg(long, default_value = "auto")]
        derivatives: String,
    },
    /// Simulate a model from its file and write DIR/trajectory.csv.
    Simulate {
        /// The model file.
        model: String,
        #[command(flatten)]
        args: simulate::Args,
    },
    /// A = ∂ẋ/∂x and B = ∂ẋ/∂u at a state or at the static equilibrium,
    /// their eigenvalues (natural frequencies, damping ratios), as JSON.
    Linearize {
        /// The model file.
        model: String,
        #[command(flatten)]
        args: linearize::Args,
    },
    /// Evaluate the outputs over a range of one coordinate and write
    /// DIR/sweep.csv and a plot per output (moment arms against angle).
    Sweep {
        /// The model file.
        model: String,
        #[command(flatten)]
        args: sweep::Args,
    },
}

pub fn run() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    match cli.command {
        Command::Show { model, latex } => with_model(&model, |m| show::run(m, latex)),
        Command::Eval { model, jacobian } => with_model(&model, |m| eval::run(m, jacobian)),
        Command::Linearize { model, args } => with_model(&model, |m| linearize::run(m, &args)),
        Command::Emit {
            model,
            out,
            lang,
            trig,
            derivatives,
        } => with_model(&model, |m| emit::run(m, &out, &lang, &trig, &derivatives)),
        Command::Simulate { model, args } => with_model(&model, |m| simulate::run(m, &args)),
        Command::Sweep { model, args } => with_model(&model, |m| sweep::run(m, &args)),
    }
}

/// Loads the model, printing its diagnostic and returning 2 if it is bad.
fn with_model(path: &str, f: impl FnOnce(&sinew_codegen::Model) -> i32) -> i32 {
    match sinew_codegen::parse_model_file(path) {
        Ok(m) => f(&m),
        Err(e) => {
            eprintln!("{e}");
            2
        }
    }
}

/// Writes `bytes` to a temporary file beside `path` and renames it into
/// place, so an interrupted run never leaves a truncated file behind.
fn atomic_write(path: &std::path::Path, bytes: &[u8]) -> Result<(), String> {
    let err = |e: std::io::Error| format!("{}: {e}", path.display());
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(format!(".tmp{}", std::process::id()));
    let tmp = std::path::PathBuf::from(tmp);
    std::fs::write(&tmp, bytes).map_err(err)?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        err(e)
    })
}
