//! The build.rs API, in the style of prost-build's `Config`.
//!
//! ```no_run
//! // build.rs of a downstream crate
//! fn main() -> Result<(), sinew_codegen::Error> {
//!     sinew_codegen::Builder::new()
//!         .rust(true)
//!         .c(true)
//!         .compile_c(true)
//!         .compile(&["models/sphere_muscle.rs"])
//! }
//! ```

use std::path::{Path, PathBuf};

use crate::emit;
use crate::error::Error;
use crate::optimize::{Derivatives, Program};
use crate::trig::Trig;

/// What to generate, and where.
#[derive(Clone, Debug)]
pub struct Builder {
    rust: bool,
    c: bool,
    manifest: bool,
    compile_c: bool,
    out_dir: Option<PathBuf>,
    cargo_metadata: bool,
    trig: Trig,
    derivatives: Derivatives,
}

impl Default for Builder {
    fn default() -> Self {
        Builder {
            rust: true,
            c: false,
            manifest: true,
            compile_c: false,
            out_dir: None,
            cargo_metadata: true,
            trig: Trig::Kernel,
            derivatives: Derivatives::Auto,
        }
    }
}

/// The files written for one model.
#[derive(Clone, Debug)]
pub struct Generated {
    pub model: String,
    pub files: Vec<PathBuf>,
    pub program: Program,
}

impl Builder {
    /// Rust on, C off, manifest on, out dir `$OUT_DIR`.
    pub fn new() -> Self {
        Self::default()
    }

    /// How the generated code computes sin and cos: the inlined kernel of
    /// [`crate::trig`] (the default; within 2 ulp of glibc, and it lets the
    /// compiler overlap both angles with the arithmetic around them) or the
    /// platform's libm.
    pub fn trig(&mut self, trig: Trig) -> &mut Self {
        self.trig = trig;
        self
    }

    /// Whether to generate the exact derivatives and the implicit form
    /// (`jacobian`, `input_jacobian`, `residual`,
    /// `residual_jacobian_x`/`_xdot`). The default, [`Derivatives::Auto`],
    /// generates them unless they exceed
    /// [`DERIVATIVE_BUDGET`](crate::optimize::DERIVATIVE_BUDGET) operations:
    /// on long chains they are most of the code and its compile time.
    pub fn derivatives(&mut self, which: Derivatives) -> &mut Self {
        self.derivatives = which;
        self
    }

    /// Generate `<model>.rs` (default on).
    pub fn rust(&mut self, on: bool) -> &mut Self {
        self.rust = on;
        self
    }

    /// Generate `<model>.h` and `<model>.c`.
    pub fn c(&mut self, on: bool) -> &mut Self {
        self.c = on;
        self
    }

    /// Generate `<model>.json` (default on).
    pub fn manifest(&mut self, on: bool) -> &mut Self {
        self.manifest = on;
        self
    }

    /// Compile the generated C into a static library linked into the calling
    /// crate (with the cc crate; implies `c(true)`).
    pub fn compile_c(&mut self, on: bool) -> &mut Self {
        self.compile_c = on;
        if on {
            self.c = true;
        }
        self
    }

    pub fn out_dir(&mut self, dir: impl Into<PathBuf>) -> &mut Self {
        self.out_dir = Some(dir.into());
        self
    }

    /// Print `cargo:` lines (default on; off outside build scripts).
    pub fn cargo_metadata(&mut self, on: bool) -> &mut Self {
        self.cargo_metadata = on;
        self
    }

    /// Generates every model; stops at the first model error.
    pub fn compile(&self, models: &[impl AsRef<Path>]) -> Result<(), Error> {
        self.generate(models).map(|_| ())
    }

    /// Like [`Builder::compile`], returning what was written.
    pub fn generate(&self, models: &[impl AsRef<Path>]) -> Result<Vec<Generated>, Error> {
        let out_dir = match &self.out_dir {
            Some(d) => d.clone(),
            None => std::env::var_os("OUT_DIR")
                .map(PathBuf::from)
                .ok_or_else(|| Error::Io {
                    path: "OUT_DIR".into(),
                    source: std::io::Error::other(
                        "OUT_DIR is not set: call out_dir(…) outside a build script",
                    ),
                })?,
        };
        std::fs::create_dir_all(&out_dir).map_err(|source| Error::Io {
            path: out_dir.display().to_string(),
            source,
        })?;
        let mut all = Vec::new();
        for m in models {
            let path = m.as_ref();
            if self.cargo_metadata {
                println!("cargo:rerun-if-changed={}", path.display());
            }
            let model = crate::parse_model_file(path)?;
            let mut program = Program::build_with(&model, self.derivatives);
            program.trig = self.trig;
            let mut files = Vec::new();
            for (ext, text) in render(&program, self.rust, self.c, self.manifest) {
                let file = out_dir.join(format!("{}.{ext}", program.model_name));
                write_if_changed(&file, &text)?;
                files.push(file);
            }
            if self.compile_c {
                let src = out_dir.join(format!("{}.c", program.model_name));
                cc::Build::new()
                    .file(&src)
                    .include(&out_dir)
                    .std("c99")
                    .warnings(true)
                    .extra_warnings(true)
                    .flag_if_supported("-Wpedantic")
                    .opt_level(3)
                    .out_dir(&out_dir)
                    .cargo_metadata(self.cargo_metadata)
                    .compile(&format!("sinew_{}", program.model_name));
            }
            all.push(Generated {
                model: program.model_name.clone(),
                files,
                program,
            });
        }
        Ok(all)
    }
}

/// The generated files' extensions and contents.
pub fn render(p: &Program, rust: bool, c: bool, manifest: bool) -> Vec<(&'static str, String)> {
    let mut out = Vec::new();
    if rust {
        out.push(("rs", emit::rust::emit(p)));
    }
    if c {
        let (h, src) = emit::c::emit(p);
        out.push(("h", h));
        out.push(("c", src));
    }
    if manifest {
        out.push(("json", emit::manifest::emit(p)));
    }
    out
}

/// Writes only when the contents differ, so builds that depend on the file
/// are not redone for nothing; and atomically (a temporary file beside it,
/// renamed into place), so an interrupted build never leaves a truncated
/// file that the next build would take as up to date.
pub fn write_if_changed(path: &Path, text: &str) -> Result<bool, Error> {
    if std::fs::read_to_string(path).is_ok_and(|old| old == text) {
        return Ok(false);
    }
    let io = |source| Error::Io {
        path: path.display().to_string(),
        source,
    };
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(format!(".sinew-tmp{}", std::process::id()));
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, text).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io(e)
    })?;
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_if_changed_replaces_whole_files_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("sinew-wic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("m.rs");
        assert!(write_if_changed(&file, "one").unwrap());
        assert!(!write_if_changed(&file, "one").unwrap());
        assert!(write_if_changed(&file, "two, longer").unwrap());
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "two, longer");
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["m.rs"]);
        // An unwritable place is an error naming the file, not a panic.
        let bad = dir.join("no/such/dir/m.rs");
        let e = write_if_changed(&bad, "x").unwrap_err().to_string();
        assert!(e.contains("no/such/dir/m.rs"), "{e}");
        let _ = std::fs::remove_dir_all(dir);
    }
}
