//! Errors of the library: model diagnostics (`file:line:col: error: …`) and I/O.

use std::fmt;

use proc_macro2::Span;

/// A mistake in a model, located at the offending token.
#[derive(Clone, Debug)]
pub struct Diagnostic {
    pub file: String,
    /// 1-based line.
    pub line: u32,
    /// 1-based column (in characters).
    pub column: u32,
    pub message: String,
    /// The source line, for the snippet under the message.
    pub source_line: Option<String>,
    /// Width of the offending token, for the `^^^` marker.
    pub width: u32,
    /// The token's span, so the attribute macro can point at it.
    pub span: Span,
    /// Further mistakes found in the same model, in source order.
    pub related: Vec<Diagnostic>,
}

impl Diagnostic {
    /// The first line alone: `file:line:col: error: message`.
    pub fn headline(&self) -> String {
        format!(
            "{}:{}:{}: error: {}",
            self.file, self.line, self.column, self.message
        )
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.headline())?;
        if let Some(src) = &self.source_line {
            let pad = " ".repeat(self.column.saturating_sub(1) as usize);
            let marks = "^".repeat(self.width.clamp(1, 80) as usize);
            write!(f, "\n    | {src}\n    | {pad}{marks}")?;
        }
        for r in &self.related {
            write!(f, "\n{r}")?;
        }
        Ok(())
    }
}

impl std::error::Error for Diagnostic {}

/// Everything the library can fail with.
///
/// `Debug` prints the same text as `Display`, so that a build script whose
/// `main` returns this error fails with the `file:line:col` diagnostic
/// rather than a struct dump.
#[derive(thiserror::Error)]
pub enum Error {
    /// The model source is wrong; the diagnostic says where and why.
    #[error("{0}")]
    Model(Box<Diagnostic>),
    /// A model file could not be read or an output file written.
    #[error("{path}: error: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

impl From<Diagnostic> for Error {
    fn from(d: Diagnostic) -> Error {
        Error::Model(Box::new(d))
    }
}

impl fmt::Debug for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}
