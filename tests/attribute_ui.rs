//! Model mistakes inside `#[sinew::model]` are compile errors at the
//! offending token (trybuild; refresh the .stderr files with
//! `TRYBUILD=overwrite cargo test -p sinew-examples --test attribute_ui`).

#[test]
fn attribute_errors_point_at_the_offending_token() {
    let t = trybuild::TestCases::new();
    t.compile_fail(concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/ui/*.rs"));
}
