//! Generates Rust and C for every model in models/, and links the C.

fn main() -> Result<(), sinew_codegen::Error> {
    let mut models: Vec<_> = std::fs::read_dir("models")
        .expect("examples/models exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "rs"))
        .collect();
    models.sort();
    println!("cargo:rerun-if-changed=models");
    sinew_codegen::Builder::new()
        .rust(true)
        .c(true)
        .compile_c(true)
        .compile(&models)?;
    // The seed once more with libm's sin and cos, to measure the kernel.
    let out = std::path::PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    sinew_codegen::Builder::new()
        .rust(true)
        .manifest(false)
        .trig(sinew_codegen::trig::Trig::Libm)
        .out_dir(out.join("libm"))
        .compile(&["models/sphere_muscle.rs"])
}
