//! The attribute's expansion is the code build.rs writes for the same model.

use quote::quote;

#[test]
fn attribute_expansion_equals_the_build_rs_output() {
    let file = "../examples/models/sphere_muscle.rs";
    let expanded = sinew_codegen::attribute::expand(
        quote!(file = #file),
        quote!(
            pub struct SphereMuscle;
        ),
    )
    .unwrap();
    let expanded: syn::File = syn::parse2(expanded).unwrap();
    // Everything but the trailing include_str! that tracks the file.
    let mut items = expanded.items.clone();
    assert!(matches!(items.pop(), Some(syn::Item::Const(_))));
    let from_attribute = prettyplease::unparse(&syn::File { items, ..expanded });

    let dir = std::env::temp_dir().join(format!("sinew-attr-{}", std::process::id()));
    sinew_codegen::Builder::new()
        .out_dir(&dir)
        .cargo_metadata(false)
        .compile(&[file])
        .unwrap();
    let written = std::fs::read_to_string(dir.join("sphere_muscle.rs")).unwrap();
    let body = written.split_once("\n\n").unwrap().1;
    assert_eq!(from_attribute, body);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn inline_model_errors_point_at_the_token() {
    let item = quote! {
        fn m() {
            let q = coordinate(0.0, 0.0);
            let x = nope + q;
        }
    };
    let err = sinew_codegen::attribute::expand(quote!(), item).unwrap_err();
    assert_eq!(
        err.to_string(),
        "unknown name `nope`; bind it first with `let`"
    );
}

#[test]
fn malformed_attribute_arguments() {
    let item = quote!(
        struct S;
    );
    for (attr, msg) in [
        (
            quote!(path = "x.rs"),
            "unknown argument; expected `file = \"path/to/model.rs\"`",
        ),
        (
            quote!(file = 3),
            "expected a string literal: `file = \"path/to/model.rs\"`",
        ),
        (
            quote!(file),
            "expected `file = \"path/to/model.rs\"` or nothing",
        ),
    ] {
        let err = sinew_codegen::attribute::expand(attr, item.clone()).unwrap_err();
        assert_eq!(err.to_string(), msg);
    }
}
