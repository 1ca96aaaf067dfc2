//! sinew-codegen: from a mechanics model written in Rust syntax to the
//! equations of motion M(q) q̈ = f(q, q̇), and (later stages) to
//! straight-line Rust and C.
//!
//! ```
//! let model = sinew_codegen::parse_model(
//!     "fn pendulum() {
//!         let q = coordinate(0.3, 0.0);
//!         let l = parameter(1.0); let m = parameter(2.0); let g = parameter(9.81);
//!         let N = ReferenceFrame::inertial();
//!         let A = N.orient_axis(N.z, q);
//!         let O = Point::fixed();
//!         let P = O.locate(l * A.x);
//!         particle(P, m);
//!         gravity(-g * N.y);
//!     }",
//!     "pendulum.rs",
//! )?;
//! // M = m l², f = −m g l cos q
//! let e = model.evaluate(&[1.0, 2.0, 9.81], &[0.0], &[0.0]).unwrap();
//! assert!((e.mass_matrix[0] - 2.0).abs() < 1e-12);
//! assert!((e.forcing[0] + 2.0 * 9.81).abs() < 1e-12);
//! # Ok::<(), sinew_codegen::Diagnostic>(())
//! ```

pub mod attribute;
pub mod builder;
pub mod emit;
pub mod equations;
pub mod error;
pub mod expr;
pub mod lagrange;
pub mod lang;
pub mod mechanics;
pub mod model;
pub mod optimize;
pub mod samples;
pub mod trig;

pub use builder::Builder;
pub use error::{Diagnostic, Error};
pub use model::{EvalError, Evaluation, Formulation, Model};

/// Parses and derives a model from source text; `file` names it in diagnostics.
///
/// Runs on a thread with a large stack, so that even pathological input
/// cannot overflow the caller's stack while syn parses it.
pub fn parse_model(source: &str, file: &str) -> Result<Model, Diagnostic> {
    let (src, name) = (source.to_string(), file.to_string());
    let handle = std::thread::Builder::new()
        .name("sinew-parse".into())
        .stack_size(256 << 20)
        .spawn(move || lang::parse_model(&src, &name).map_err(SendDiagnostic::from));
    let result = match handle {
        Ok(h) => h.join(),
        // No thread could be started: parse here instead.
        Err(_) => return lang::parse_model(source, file),
    };
    match result {
        Ok(r) => r.map_err(SendDiagnostic::into_diagnostic),
        Err(_) => Err(Diagnostic {
            file: file.to_string(),
            line: 1,
            column: 1,
            message: "internal error while reading this model (please report it)".into(),
            source_line: None,
            width: 1,
            span: proc_macro2::Span::call_site(),
            related: Vec::new(),
        }),
    }
}

/// Reads a model file and derives it.
pub fn parse_model_file(path: impl AsRef<std::path::Path>) -> Result<Model, Error> {
    let path = path.as_ref();
    let display = path.display().to_string();
    let source = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: display.clone(),
        source,
    })?;
    Ok(parse_model(&source, &display)?)
}

/// A diagnostic without its span, which cannot cross threads.
struct SendDiagnostic {
    file: String,
    line: u32,
    column: u32,
    message: String,
    source_line: Option<String>,
    width: u32,
    related: Vec<SendDiagnostic>,
}

impl From<Diagnostic> for SendDiagnostic {
    fn from(d: Diagnostic) -> Self {
        SendDiagnostic {
            file: d.file,
            line: d.line,
            column: d.column,
            message: d.message,
            source_line: d.source_line,
            width: d.width,
            related: d.related.into_iter().map(SendDiagnostic::from).collect(),
        }
    }
}

impl SendDiagnostic {
    fn into_diagnostic(self) -> Diagnostic {
        Diagnostic {
            file: self.file,
            line: self.line,
            column: self.column,
            message: self.message,
            source_line: self.source_line,
            width: self.width,
            span: proc_macro2::Span::call_site(),
            related: self
                .related
                .into_iter()
                .map(SendDiagnostic::into_diagnostic)
                .collect(),
        }
    }
}
