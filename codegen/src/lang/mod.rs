//! The model language: a Rust function whose statements build the model,
//! parsed with syn and interpreted statement by statement.
//!
//! ```text
//! fn pendulum() {
//!     let q = coordinate(0.3, 0.0);
//!     let l = parameter(1.0); let m = parameter(1.0); let g = parameter(9.81);
//!     let N = ReferenceFrame::inertial();
//!     let A = N.orient_axis(N.z, q);
//!     let O = Point::fixed();
//!     let P = O.locate(l * A.x);
//!     particle(P, m);
//!     gravity(-g * N.y);
//! }
//! ```
//!
//! **Invariant:** every mistake in a model is a [`Diagnostic`] at the
//! offending token; interpreting never panics, whatever the input.

mod builtins;
mod interp;
mod muscles;
mod value;

use proc_macro2::Span;

pub use value::{CondKind, Value};

use crate::error::Diagnostic;
use crate::model::Model;

/// Deepest bracket nesting accepted, so that neither syn nor the
/// interpreter can exhaust the stack on hostile input.
const MAX_NESTING: usize = 200;

/// Parses and derives a model from the text of a model file.
pub fn parse_model(source: &str, file: &str) -> Result<Model, Diagnostic> {
    let mk = |span: Span, message: String| make_diagnostic(source, file, span, message);
    check_nesting(source).map_err(|(line, col)| Diagnostic {
        file: file.to_string(),
        line: line as u32,
        column: col as u32,
        message: format!("brackets nested more than {MAX_NESTING} deep"),
        source_line: source.lines().nth(line - 1).map(str::to_string),
        width: 1,
        span: Span::call_site(),
        related: Vec::new(),
    })?;
    let parsed = syn::parse_file(source).map_err(|e| mk(e.span(), format!("syntax error: {e}")))?;
    let mut fns = parsed.items.iter().filter_map(|i| match i {
        syn::Item::Fn(f) => Some(f),
        _ => None,
    });
    let Some(func) = fns.next() else {
        let span = parsed
            .items
            .first()
            .map(syn::spanned::Spanned::span)
            .unwrap_or_else(Span::call_site);
        return Err(mk(
            span,
            "expected a model: a function such as `fn my_model() { … }`".into(),
        ));
    };
    if let Some(extra) = fns.next() {
        return Err(mk(
            extra.sig.ident.span(),
            "a model file holds one model function; found a second".into(),
        ));
    }
    if let Some(other) = parsed.items.iter().find(|i| !matches!(i, syn::Item::Fn(_))) {
        return Err(mk(
            syn::spanned::Spanned::span(other),
            "only the model function may stand in a model file".into(),
        ));
    }
    interp::interpret(func, &|span, msg| mk(span, msg), file)
}

/// Derives a model from an already parsed function (the attribute macro's path).
pub fn model_from_fn(
    func: &syn::ItemFn,
    file: &str,
    source: Option<&str>,
) -> Result<Model, Diagnostic> {
    let src = source.unwrap_or("");
    interp::interpret(
        func,
        &|span, msg| make_diagnostic(src, file, span, msg),
        file,
    )
}

fn make_diagnostic(source: &str, file: &str, span: Span, message: String) -> Diagnostic {
    let start = span.start();
    let end = span.end();
    let line = start.line.max(1);
    let column = start.column + 1;
    let width = if end.line == start.line {
        end.column.saturating_sub(start.column).max(1)
    } else {
        1
    };
    Diagnostic {
        file: file.to_string(),
        line: line as u32,
        column: column as u32,
        message,
        source_line: source
            .lines()
            .nth(line - 1)
            .map(str::to_string)
            .filter(|_| start.line > 0),
        width: width as u32,
        span,
        related: Vec::new(),
    }
}

/// Finds the first place where brackets nest deeper than [`MAX_NESTING`],
/// skipping string literals and comments roughly (a false alarm needs
/// absurd nesting anyway).
fn check_nesting(source: &str) -> Result<(), (usize, usize)> {
    let mut depth = 0usize;
    for (ln, line) in source.lines().enumerate() {
        let code = line.split("//").next().unwrap_or("");
        for (col, ch) in code.chars().enumerate() {
            match ch {
                '(' | '[' | '{' => {
                    depth += 1;
                    if depth > MAX_NESTING {
                        return Err((ln + 1, col + 1));
                    }
                }
                ')' | ']' | '}' => depth = depth.saturating_sub(1),
                _ => {}
            }
        }
    }
    Ok(())
}
