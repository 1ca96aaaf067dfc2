//! The expansion behind `#[sinew::model]`; the proc-macro crate is a shim
//! that calls [`expand`].
//!
//! Two forms:
//! - `#[sinew::model] fn sphere_muscle() { … }` — the function body is the
//!   model; it becomes `pub struct SphereMuscle` with the generated code.
//! - `#[sinew::model(file = "models/sphere_muscle.rs")] pub struct SphereMuscle;`
//!   — the model is read from a file relative to `CARGO_MANIFEST_DIR`, and
//!   the expansion `include_str!`s it so the crate rebuilds when it changes.
//!
//! Model errors become spanned compile errors: at the offending token for an
//! inline model, at the file name for a model file (with the file's
//! `file:line:col` in the message).

use proc_macro2::TokenStream;
use quote::{format_ident, quote};
use syn::spanned::Spanned;

use crate::emit::{self, type_name};
use crate::optimize::Program;

/// Expands the attribute; `attr` is what stands in its parentheses.
pub fn expand(attr: TokenStream, item: TokenStream) -> syn::Result<TokenStream> {
    let file = parse_attr(attr)?;
    match file {
        None => {
            let func: syn::ItemFn = syn::parse2(item).map_err(|e| {
                syn::Error::new(
                    e.span(),
                    "#[sinew::model] goes on a model function `fn name() { … }`, or takes `file = \"…\"`",
                )
            })?;
            let model = crate::lang::model_from_fn(&func, &format!("fn {}", func.sig.ident), None)
                .map_err(|d| {
                    let mut e = syn::Error::new(d.span, d.message);
                    for r in d.related {
                        e.combine(syn::Error::new(r.span, r.message));
                    }
                    e
                })?;
            let program = Program::build(&model);
            let ty = format_ident!(
                "{}",
                type_name(&program.model_name),
                span = func.sig.ident.span()
            );
            let vis = &func.vis;
            Ok(emit::rust::tokens_for(&program, &ty, &quote!(#vis)))
        }
        Some(lit) => {
            let target: syn::ItemStruct = syn::parse2(item).map_err(|e| {
                syn::Error::new(
                    e.span(),
                    "#[sinew::model(file = \"…\")] goes on a unit struct: `pub struct Name;`",
                )
            })?;
            if !matches!(target.fields, syn::Fields::Unit) {
                return Err(syn::Error::new(
                    target.fields.span(),
                    "expected a unit struct: `pub struct Name;`",
                ));
            }
            let dir = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| ".".into());
            let path = std::path::Path::new(&dir).join(lit.value());
            let source = std::fs::read_to_string(&path).map_err(|e| {
                syn::Error::new(
                    lit.span(),
                    // The path as written, from the crate's directory: an
                    // absolute path would name the build's target directory.
                    format!(
                        "cannot read model file `{}` (relative to the crate's directory, CARGO_MANIFEST_DIR): {e}",
                        lit.value()
                    ),
                )
            })?;
            let model = crate::lang::parse_model(&source, &lit.value())
                .map_err(|d| syn::Error::new(lit.span(), d.to_string()))?;
            let program = Program::build(&model);
            let vis = &target.vis;
            let code = emit::rust::tokens_for(&program, &target.ident, &quote!(#vis));
            let abs = path.display().to_string();
            Ok(quote! {
                #code
                // Makes the crate depend on the model file.
                const _: &str = include_str!(#abs);
            })
        }
    }
}

/// `` (nothing) or `file = "…"`.
fn parse_attr(attr: TokenStream) -> syn::Result<Option<syn::LitStr>> {
    if attr.is_empty() {
        return Ok(None);
    }
    let span = attr.span();
    let meta: syn::MetaNameValue = syn::parse2(attr)
        .map_err(|_| syn::Error::new(span, "expected `file = \"path/to/model.rs\"` or nothing"))?;
    if !meta.path.is_ident("file") {
        return Err(syn::Error::new(
            meta.path.span(),
            "unknown argument; expected `file = \"path/to/model.rs\"`",
        ));
    }
    match meta.value {
        syn::Expr::Lit(syn::ExprLit {
            lit: syn::Lit::Str(s),
            ..
        }) => Ok(Some(s)),
        other => Err(syn::Error::new(
            other.span(),
            "expected a string literal: `file = \"path/to/model.rs\"`",
        )),
    }
}
