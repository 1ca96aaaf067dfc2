//! `sinew show`: the derived model in SymPy's notation or LaTeX.

use std::io::Write;

use sinew_codegen::Model;
use sinew_codegen::expr::Notation;

pub fn run(model: &Model, latex: bool) -> i32 {
    let notation = if latex {
        Notation::Latex
    } else {
        Notation::Sympy
    };
    let a = &model.arena;
    let p = |e| a.print(e, notation);
    let mut out = String::new();
    let n = model.nq();
    out.push_str(&format!("model {} ({})\n", model.name, model.file));
    out.push_str("coordinates:\n");
    for c in &model.coordinates {
        out.push_str(&format!(
            "  {}  initial value {}, initial speed {}\n",
            c.name, c.initial_value, c.initial_speed
        ));
    }
    out.push_str("parameters:\n");
    for prm in &model.parameters {
        out.push_str(&format!("  {} = {}\n", prm.name, prm.default));
    }
    if !model.constraints.is_empty() {
        out.push_str("constraints:\n");
        for c in &model.constraints {
            out.push_str(&format!("  {}\n", c.description));
        }
    }
    out.push_str(&format!("T = {}\n", p(model.kinetic_energy)));
    out.push_str(&format!("V = {}\n", p(model.potential_energy)));
    if !model.outputs.is_empty() {
        out.push_str("outputs:\n");
        for o in &model.outputs {
            out.push_str(&format!("  {} = {}\n", o.name, p(o.expr)));
        }
    }
    out.push_str("mass matrix M (M q'' = f):\n");
    for i in 0..n {
        for j in 0..n {
            out.push_str(&format!(
                "  M[{i},{j}] = {}\n",
                p(model.mass_matrix[i * n + j])
            ));
        }
    }
    out.push_str("forcing f:\n");
    for i in 0..n {
        out.push_str(&format!("  f[{i}] = {}\n", p(model.forcing[i])));
    }
    let mut stdout = std::io::stdout().lock();
    match stdout
        .write_all(out.as_bytes())
        .and_then(|_| stdout.flush())
    {
        Ok(()) => 0,
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => 0,
        Err(e) => {
            eprintln!("sinew: error: cannot write output: {e}");
            1
        }
    }
}
