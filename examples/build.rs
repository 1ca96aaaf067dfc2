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
        .compile(&models)
}
