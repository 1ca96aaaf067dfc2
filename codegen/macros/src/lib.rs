//! `#[sinew::model]`: a model written where it is used, compiled with the
//! crate. A thin shim: all the work is `sinew_codegen::attribute::expand`,
//! the same parser, optimizer and Rust emitter build.rs uses.

use proc_macro::TokenStream;

/// Turns a model function (or, with `file = "…"`, a model file) into a type
/// with the generated functions, implementing `sinew::System`.
#[proc_macro_attribute]
pub fn model(attr: TokenStream, item: TokenStream) -> TokenStream {
    match sinew_codegen::attribute::expand(attr.into(), item.into()) {
        Ok(ts) => ts.into(),
        Err(e) => e.to_compile_error().into(),
    }
}
