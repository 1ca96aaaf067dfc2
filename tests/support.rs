//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The repository root (tests live in the top-level tests/ folder).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

pub fn model_path(name: &str) -> PathBuf {
    root().join("examples/models").join(format!("{name}.rs"))
}

pub fn load_model(name: &str) -> sinew_codegen::Model {
    sinew_codegen::parse_model_file(model_path(name)).unwrap_or_else(|e| panic!("{e}"))
}

pub fn fixture(name: &str) -> serde_json::Value {
    let p = root().join("tests/reference").join(format!("{name}.json"));
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).expect("fixture is JSON")
}

/// |got − want| ≤ tol·max(1, |want|).
pub fn close(got: f64, want: f64, tol: f64) -> bool {
    (got - want).abs() <= tol * want.abs().max(1.0)
}
