//! `sinew show`: the derived model in SymPy's notation or LaTeX.

use std::io::Write;

use sinew_codegen::expr::Notation;
use sinew_codegen::{Formulation, Model};

pub fn run(model: &Model, latex: bool) -> i32 {
    let notation = if latex {
        Notation::Latex
    } else {
        Notation::Sympy
    };
    let a = &model.arena;
    let n = model.nq();
    // Everything printed at once, so sums shared between entries are named
    // once (the recursive derivation shares a chain's link quantities).
    let mut roots = vec![model.kinetic_energy, model.potential_energy];
    roots.extend(model.outputs.iter().map(|o| o.expr));
    roots.extend(&model.mass_matrix);
    roots.extend(&model.forcing);
    let printed = a.print_shared(&roots, notation);
    let mut text = printed.roots.into_iter();
    let mut p = move || text.next().unwrap_or_default();
    let mut out = String::new();
    out.push_str(&format!("model {} ({})\n", model.name, model.file));
    out.push_str(&format!(
        "formulation: {} ({})\n",
        match model.formulation {
            Formulation::Recursive => "recursive (composite rigid bodies + Newton-Euler)",
            Formulation::Lagrange => "Lagrange's method",
        },
        model.formulation_reason
    ));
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
    if !printed.definitions.is_empty() {
        out.push_str("where:\n");
        for (name, def) in &printed.definitions {
            out.push_str(&format!("  {name} = {def}\n"));
        }
    }
    out.push_str(&format!("T = {}\n", p()));
    out.push_str(&format!("V = {}\n", p()));
    if !model.outputs.is_empty() {
        out.push_str("outputs:\n");
        for o in &model.outputs {
            out.push_str(&format!("  {} = {}\n", o.name, p()));
        }
    }
    out.push_str("mass matrix M (M q'' = f):\n");
    for i in 0..n {
        for j in 0..n {
            out.push_str(&format!("  M[{i},{j}] = {}\n", p()));
        }
    }
    out.push_str("forcing f:\n");
    for i in 0..n {
        out.push_str(&format!("  f[{i}] = {}\n", p()));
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
