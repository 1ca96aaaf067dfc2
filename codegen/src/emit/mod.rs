//! Emitters: one backend per language over the optimizer's program.
//!
//! **Invariant:** the emitters know nothing about mechanics or the
//! expression DAG; they print [`crate::optimize::Program`] and nothing else.
//! Output is deterministic: the same program gives byte-identical text.

pub mod c;
pub mod manifest;
pub mod rust;
mod writer;

pub use writer::SourceWriter;

/// The version written into generated files and the C version macro.
pub const SINEW_VERSION: &str = env!("CARGO_PKG_VERSION");

/// Bumped when the generated C ABI (signatures, array layouts) changes.
pub const ABI_VERSION: u32 = 1;

/// `sphere_muscle` → `SphereMuscle`.
pub fn type_name(model: &str) -> String {
    model
        .split('_')
        .filter(|s| !s.is_empty())
        .map(|s| {
            let mut c = s.chars();
            match c.next() {
                Some(f) => f.to_ascii_uppercase().to_string() + c.as_str(),
                None => String::new(),
            }
        })
        .collect()
}

/// A double literal that reads back exactly (shortest round-trip form).
pub fn float_literal(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}
