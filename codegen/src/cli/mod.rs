//! Subcommands of the `sinew` CLI. Each returns the process exit status:
//! 0 on success, 1 when some input failed, 2 for a bad model or usage.

mod backend;
mod bitmap_text;
mod emit;
mod eval;
mod picture;
mod plots;
mod show;
mod simulate;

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
    },
    /// Simulate a model from its file and write DIR/trajectory.csv.
    Simulate {
        /// The model file.
        model: String,
        /// Parameter values, e.g. R=1.2,k=30 (others keep their defaults).
        #[arg(long)]
        set: Option<String>,
        /// Initial coordinates, e.g. theta=0.8,phi=0.1.
        #[arg(long)]
        init: Option<String>,
        /// Initial speeds, e.g. theta=0.5.
        #[arg(long)]
        speeds: Option<String>,
        /// End time in seconds.
        #[arg(long, default_value_t = 10.0)]
        t_end: f64,
        /// Output interval in seconds.
        #[arg(long, default_value_t = 0.01)]
        dt_out: f64,
        #[arg(long, default_value_t = 1e-10)]
        rtol: f64,
        #[arg(long, default_value_t = 1e-10)]
        atol: f64,
        /// dop853 or dopri5 (adaptive), or rk4 (fixed step).
        #[arg(long, default_value = "dop853")]
        method: String,
        /// Output directory (default ./sinew-out/<model>/).
        #[arg(long)]
        out: Option<String>,
        /// tape (the compiled tape, no compiler needed) or c (the generated
        /// C, compiled by the system's C compiler and loaded).
        #[arg(long, default_value = "tape")]
        backend: String,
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
        Command::Eval { model } => with_model(&model, eval::run),
        Command::Emit {
            model,
            out,
            lang,
            trig,
        } => with_model(&model, |m| emit::run(m, &out, &lang, &trig)),
        Command::Simulate {
            model,
            set,
            init,
            speeds,
            t_end,
            dt_out,
            rtol,
            atol,
            method,
            out,
            backend,
        } => {
            let args = simulate::Args {
                set,
                init,
                speeds,
                t_end,
                dt_out,
                rtol,
                atol,
                method,
                out,
                backend,
            };
            with_model(&model, |m| simulate::run(m, &args))
        }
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
