//! `sinew emit`: write the generated files and print the operation counts.

use sinew_codegen::builder::{render, write_if_changed};
use sinew_codegen::optimize::{DerivativeStatus, Derivatives, Program};
use sinew_codegen::trig::Trig;

pub fn run(
    model: &sinew_codegen::Model,
    out: &str,
    lang: &str,
    trig: &str,
    derivatives: &str,
) -> i32 {
    let (rust, c) = match lang {
        "rust" => (true, false),
        "c" => (false, true),
        "all" => (true, true),
        other => {
            eprintln!("sinew: error: --lang must be rust, c or all, not `{other}`");
            return 2;
        }
    };
    let trig = match trig {
        "kernel" => Trig::Kernel,
        "libm" => Trig::Libm,
        other => {
            eprintln!("sinew: error: --trig must be kernel or libm, not `{other}`");
            return 2;
        }
    };
    let derivatives = match derivatives {
        "auto" => Derivatives::Auto,
        "on" => Derivatives::On,
        "off" => Derivatives::Off,
        other => {
            eprintln!("sinew: error: --derivatives must be auto, on or off, not `{other}`");
            return 2;
        }
    };
    let mut program = Program::build_with(model, derivatives);
    program.trig = trig;
    if let Err(e) = std::fs::create_dir_all(out) {
        eprintln!("sinew: error: --out {out}: {e}");
        return 1;
    }
    for (ext, text) in render(&program, rust, c, true) {
        let path = std::path::Path::new(out).join(format!("{}.{ext}", program.model_name));
        if let Err(e) = write_if_changed(&path, &text) {
            eprintln!("sinew: error: {e}");
            return 1;
        }
        println!("wrote {}", path.display());
    }
    println!(
        "arena: {} nodes, {:.1} MB",
        program.nodes,
        program.arena_bytes as f64 / 1e6
    );
    println!("rhs solve: {}", program.rhs_solve.describe());
    if program.derivatives != DerivativeStatus::Generated {
        println!("derivatives {}", program.derivatives.describe());
    }
    println!(
        "{:<12} {:>6} {:>6} {:>6} {:>6} {:>7} {:>6} {:>6}",
        "function", "add", "mul", "div", "sqrt", "transc", "other", "total"
    );
    for f in &program.functions {
        let c = f.op_counts();
        println!(
            "{:<12} {:>6} {:>6} {:>6} {:>6} {:>7} {:>6} {:>6}",
            f.kind.name(),
            c.add,
            c.mul,
            c.div,
            c.sqrt,
            c.transcendental,
            c.other,
            c.total()
        );
    }
    0
}
