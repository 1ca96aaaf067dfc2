//! `<model>.json`: names, defaults, sizes, C symbols and operation counts,
//! for tools that should not parse C.

use serde_json::{Value, json};

use super::{ABI_VERSION, SINEW_VERSION};
use crate::optimize::Program;

pub fn emit(p: &Program) -> String {
    let functions: Vec<Value> = p
        .functions
        .iter()
        .map(|f| {
            let c = f.op_counts();
            let mut v = json!({
                "name": f.kind.name(),
                "c_symbol": format!("{}_{}", p.model_name, f.kind.name()),
                "outputs": f.n_out,
                "temporaries": f.n_vars,
                "ops": {
                    "add": c.add, "mul": c.mul, "div": c.div, "sqrt": c.sqrt,
                    "transcendental": c.transcendental, "other": c.other, "total": c.total(),
                },
            });
            if let Some(pat) = &f.pattern {
                // Row-major (CSR): row i's entries are cols[row_ptr[i]..row_ptr[i + 1]].
                v["pattern"] = json!({
                    "rows": pat.rows,
                    "cols": pat.cols,
                    "storage": if pat.dense { "dense" } else { "sparse" },
                    "nnz": pat.entries.len(),
                    "row_ptr": pat.row_pointers(),
                    "col_index": pat.entries.iter().map(|e| e.1).collect::<Vec<_>>(),
                });
            }
            v
        })
        .collect();
    let v = json!({
        "generator": format!("sinew {SINEW_VERSION}"),
        "abi_version": ABI_VERSION,
        "model": p.model_name,
        "source": p.source_file,
        "sizes": { "nq": p.nq, "nz": p.nz, "nx": p.nx(), "nu": p.nu, "np": p.np, "nc": p.nc, "ny": p.ny },
        "coordinates": p.coordinates.iter().map(|(n, q0, qd0)| json!({"name": n, "initial_value": q0, "initial_speed": qd0})).collect::<Vec<_>>(),
        "states": p.states.iter().map(|(n, z0)| json!({"name": n, "initial": z0})).collect::<Vec<_>>(),
        "inputs": p.inputs.iter().map(|(n, d)| json!({"name": n, "default": d})).collect::<Vec<_>>(),
        "parameters": p.parameters.iter().map(|(n, d)| json!({"name": n, "default": d})).collect::<Vec<_>>(),
        "outputs": p.outputs,
        "parameter_constraints": p.constraints,
        "abi_symbol": format!("{}_abi_version", p.model_name),
        "trig": p.trig.name(),
        "formulation": p.formulation,
        "rhs_solve": p.rhs_solve.name(),
        "derivatives": p.derivatives.describe(),
        "functions": functions,
    });
    let mut s = serde_json::to_string_pretty(&v).expect("JSON of plain values");
    s.push('\n');
    s
}
