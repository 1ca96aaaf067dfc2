//! The seed's generated files are reviewed as golden files: a change to the
//! output shows in the diff. Refresh them with `SINEW_BLESS=1 cargo test`.

mod support;

use sinew_codegen::builder::render;
use sinew_codegen::optimize::Program;

#[test]
fn seed_output_matches_the_golden_files() {
    let src = std::fs::read_to_string(support::model_path("sphere_muscle")).unwrap();
    // The same relative path the README and build.rs use, so headers match.
    let model = sinew_codegen::parse_model(&src, "examples/models/sphere_muscle.rs").unwrap();
    let program = Program::build(&model);
    let dir = support::root().join("tests/golden");
    let bless = std::env::var_os("SINEW_BLESS").is_some();
    let mut stale = Vec::new();
    for (ext, text) in render(&program, true, true, true) {
        let path = dir.join(format!("sphere_muscle.{ext}"));
        if bless {
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(&path, &text).unwrap();
        } else if std::fs::read_to_string(&path).ok().as_deref() != Some(text.as_str()) {
            stale.push(path.display().to_string());
        }
    }
    assert!(
        stale.is_empty(),
        "generated output differs from {stale:?}; review it and rerun with SINEW_BLESS=1"
    );
}

#[test]
fn generation_is_deterministic() {
    for name in ["sphere_muscle", "double_pendulum", "cylinder_muscle"] {
        let src = std::fs::read_to_string(support::model_path(name)).unwrap();
        let once = render(
            &Program::build(&sinew_codegen::parse_model(&src, "m.rs").unwrap()),
            true,
            true,
            true,
        );
        let twice = render(
            &Program::build(&sinew_codegen::parse_model(&src, "m.rs").unwrap()),
            true,
            true,
            true,
        );
        assert_eq!(once, twice, "{name}");
    }
}

#[test]
fn the_builder_rewrites_files_only_when_they_change() {
    let dir = std::env::temp_dir().join(format!("sinew-builder-{}", std::process::id()));
    let mut b = sinew_codegen::Builder::new();
    b.c(true).out_dir(&dir).cargo_metadata(false);
    let generated = b.generate(&[support::model_path("sphere_muscle")]).unwrap();
    assert_eq!(generated[0].files.len(), 4);
    let stamp = |p: &std::path::Path| std::fs::metadata(p).unwrap().modified().unwrap();
    let before: Vec<_> = generated[0].files.iter().map(|f| stamp(f)).collect();
    std::thread::sleep(std::time::Duration::from_millis(20));
    b.generate(&[support::model_path("sphere_muscle")]).unwrap();
    let after: Vec<_> = generated[0].files.iter().map(|f| stamp(f)).collect();
    assert_eq!(before, after);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_model_error_fails_the_builder_with_its_location() {
    let dir = std::env::temp_dir().join(format!("sinew-builder-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.rs");
    std::fs::write(
        &bad,
        "fn bad() {\n    let q = coordinate(0.0, 0.0);\n    let x = nope;\n}\n",
    )
    .unwrap();
    let err = sinew_codegen::Builder::new()
        .out_dir(&dir)
        .cargo_metadata(false)
        .compile(&[&bad])
        .unwrap_err();
    let text = format!("{err:?}");
    assert!(
        text.starts_with(&format!(
            "{}:3:13: error: unknown name `nope`",
            bad.display()
        )),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(dir);
}
