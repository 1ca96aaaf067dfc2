//! `sinew eval`: JSON lines in, JSON lines out.

use std::io::{BufRead, Write};

use serde_json::{Map, Value, json};
use sinew_codegen::Model;

pub fn run(model: &Model, jacobian: bool) -> i32 {
    let evaluator = model.evaluator();
    // The exact Jacobians come from the generated program (through the tape).
    let mut derivatives = jacobian.then(|| super::linearize::Derivatives::new(model));
    let stdin = std::io::stdin().lock();
    let mut stdout = std::io::BufWriter::new(std::io::stdout().lock());
    let mut failed = false;
    // Lines as bytes: one line that is not UTF-8 gets its own error answer
    // instead of ending the run.
    for (i, line) in stdin.split(b'\n').enumerate() {
        let lineno = i + 1;
        let bytes = match line {
            Ok(l) => l,
            Err(e) => {
                eprintln!("sinew: error: cannot read stdin: {e}");
                return 1;
            }
        };
        let text = String::from_utf8(bytes);
        let reply = match text {
            Ok(line) if line.trim().is_empty() => continue,
            Ok(line) => eval_line(
                model,
                &evaluator,
                derivatives.as_mut(),
                line.trim_end_matches('\r'),
            ),
            Err(_) => Err("the line is not valid UTF-8".to_string()),
        };
        let reply = match reply {
            Ok(v) => v,
            Err(msg) => {
                failed = true;
                json!({ "error": format!("line {lineno}: {msg}"), "line": lineno })
            }
        };
        if writeln!(stdout, "{reply}").is_err() {
            return 1;
        }
    }
    if stdout.flush().is_err() {
        return 1;
    }
    i32::from(failed)
}

fn numbers(v: Option<&Value>, what: &str, n: usize) -> Result<Vec<f64>, String> {
    numbers_of(v, what, n, "coordinates")
}

fn numbers_of(v: Option<&Value>, what: &str, n: usize, of: &str) -> Result<Vec<f64>, String> {
    let Some(v) = v else {
        return Err(format!("missing \"{what}\" (an array of {n} numbers)"));
    };
    let arr = v
        .as_array()
        .ok_or_else(|| format!("\"{what}\" must be an array of {n} numbers"))?;
    if arr.len() != n {
        return Err(format!(
            "\"{what}\" has {} values; the model has {n} {of}",
            arr.len()
        ));
    }
    arr.iter()
        .map(|x| {
            x.as_f64()
                .ok_or_else(|| format!("\"{what}\" holds a non-number: {x}"))
        })
        .collect()
}

fn eval_line(
    model: &Model,
    ev: &sinew_codegen::model::ModelEvaluator,
    derivatives: Option<&mut super::linearize::Derivatives>,
    line: &str,
) -> Result<Value, String> {
    let v: Value = serde_json::from_str(line).map_err(|e| format!("invalid JSON: {e}"))?;
    let obj = v
        .as_object()
        .ok_or("expected a JSON object {\"q\":[…], \"qd\":[…], \"params\":{…}}")?;
    for key in obj.keys() {
        if !["q", "qd", "z", "u", "params"].contains(&key.as_str()) {
            return Err(format!(
                "unknown key \"{key}\" (expected q, qd, z, u, params)"
            ));
        }
    }
    let n = model.nq();
    let q = numbers(obj.get("q"), "q", n)?;
    let qd = numbers(obj.get("qd"), "qd", n)?;
    // First-order states default to the initial ones at this line's
    // parameters, coordinates and inputs (those defined by an equation, a
    // muscle's equilibrium, solved there), inputs to their defaults.
    let z_given = match obj.get("z") {
        None => None,
        v => Some(numbers_of(v, "z", model.nz(), "first-order states")?),
    };
    let u = match obj.get("u") {
        None => model.default_inputs(),
        v => numbers_of(v, "u", model.nu(), "inputs")?,
    };
    let mut params = model.default_params();
    if let Some(p) = obj.get("params") {
        let p = p
            .as_object()
            .ok_or("\"params\" must be an object of name: number")?;
        for (name, val) in p {
            let i = model.parameter_index(name).ok_or_else(|| {
                let known: Vec<&str> = model.parameters.iter().map(|p| p.name.as_str()).collect();
                format!(
                    "unknown parameter \"{name}\" (the model has {})",
                    known.join(", ")
                )
            })?;
            params[i] = val
                .as_f64()
                .ok_or_else(|| format!("parameter \"{name}\" must be a number"))?;
        }
    }
    let z = match z_given {
        Some(z) => z,
        None => model.initial_states_at(&params, &q, &u)?,
    };
    let e = ev
        .evaluate_with(&params, &q, &qd, &z, &u)
        .map_err(|e| e.to_string())?;
    let m: Vec<Value> = e.mass_matrix.chunks(n).map(|r| json!(r)).collect();
    let mut outputs = Map::new();
    for (o, y) in model.outputs.iter().zip(&e.outputs) {
        if !y.is_finite() {
            return Err(format!("output {} is not finite at this state", o.name));
        }
        outputs.insert(o.name.clone(), json!(y));
    }
    for (what, x) in [("T", e.kinetic_energy), ("V", e.potential_energy)] {
        if !x.is_finite() {
            return Err(format!("{what} is not finite at this state"));
        }
    }
    let mut reply = json!({ "M": m, "f": e.forcing, "qdd": e.qdd, "T": e.kinetic_energy, "V": e.potential_energy, "outputs": outputs });
    if model.nz() > 0 {
        reply["zdot"] = json!(e.zdot);
    }
    if let Some(d) = derivatives {
        d.prepare(&params)?;
        let x: Vec<f64> = [q, qd, z].concat();
        let (a, b) = d.jacobians(&x, &u)?;
        let nx = x.len();
        reply["dxdot_dx"] = super::linearize::rows(&a, nx, nx);
        if model.nu() > 0 {
            reply["dxdot_du"] = super::linearize::rows(&b, model.nu(), nx);
        }
    }
    Ok(reply)
}
