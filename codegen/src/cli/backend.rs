//! How `simulate` evaluates a model it only has as a file: the compiled
//! tape (no compiler needed, the default), or the generated C compiled by
//! the system's C compiler into a shared library and loaded (`--backend c`).
//! Both run the same optimized program, so they agree to rounding.

use std::path::Path;

use sinew_codegen::builder::render;
use sinew_codegen::optimize::tape::{Registers, Tape};
use sinew_codegen::optimize::{Kind, Program};

/// The generated functions `simulate` calls. Errors are the generated code's
/// return codes.
pub trait Functions {
    fn prepare(&mut self, p: &[f64], c: &mut [f64]) -> Result<(), i32>;
    fn rhs(&mut self, x: &[f64], u: &[f64], c: &[f64], xdot: &mut [f64]) -> Result<(), i32>;
    /// ∂ẋ/∂x, NX × NX row-major.
    fn jacobian(&mut self, x: &[f64], u: &[f64], c: &[f64], j: &mut [f64]) -> Result<(), i32>;
    fn energy(&mut self, x: &[f64], c: &[f64]) -> Result<f64, i32>;
    fn outputs(&mut self, x: &[f64], u: &[f64], c: &[f64], y: &mut [f64]) -> Result<(), i32>;
}

/// The backend `name` for `program`.
pub fn load(name: &str, program: &Program) -> Result<Box<dyn Functions>, String> {
    match name {
        "tape" => Ok(Box::new(TapeFunctions {
            tape: Tape::new(program),
            regs: Registers::default(),
        })),
        "c" => Ok(Box::new(CFunctions::build(program)?)),
        other => Err(format!("--backend must be tape or c, not `{other}`")),
    }
}

struct TapeFunctions {
    tape: Tape,
    regs: Registers,
}

impl Functions for TapeFunctions {
    fn prepare(&mut self, p: &[f64], c: &mut [f64]) -> Result<(), i32> {
        self.tape
            .run(Kind::Prepare, &[], &[], &[], p, c, &mut self.regs)
    }
    fn rhs(&mut self, x: &[f64], u: &[f64], c: &[f64], xdot: &mut [f64]) -> Result<(), i32> {
        self.tape
            .run_state(Kind::Rhs, x, u, c, &[], xdot, &mut self.regs)
    }
    fn jacobian(&mut self, x: &[f64], u: &[f64], c: &[f64], j: &mut [f64]) -> Result<(), i32> {
        self.tape
            .run_state(Kind::Jacobian, x, u, c, &[], j, &mut self.regs)
    }
    fn energy(&mut self, x: &[f64], c: &[f64]) -> Result<f64, i32> {
        let mut e = [0.0];
        self.tape
            .run_state(Kind::Energy, x, &[], c, &[], &mut e, &mut self.regs)?;
        if e[0].is_finite() {
            Ok(e[0])
        } else {
            Err(sinew_codegen::optimize::CODE_NON_FINITE)
        }
    }
    fn outputs(&mut self, x: &[f64], u: &[f64], c: &[f64], y: &mut [f64]) -> Result<(), i32> {
        self.tape
            .run_state(Kind::Outputs, x, u, c, &[], y, &mut self.regs)
    }
}

type PrepareFn = unsafe extern "C" fn(*const f64, *mut f64);
type RhsFn = unsafe extern "C" fn(f64, *const f64, *const f64, *const f64, *mut f64) -> i32;
type EnergyFn = unsafe extern "C" fn(*const f64, *const f64, *mut f64) -> i32;
type OutputsFn = unsafe extern "C" fn(*const f64, *const f64, *const f64, *mut f64) -> i32;
type AbiFn = unsafe extern "C" fn() -> u32;

/// The generated C, compiled into a shared library and loaded. The slices
/// passed in have the lengths the program's sizes give (checked here), which
/// is all the C functions rely on.
struct CFunctions {
    prepare: PrepareFn,
    rhs: RhsFn,
    jacobian: Option<RhsFn>,
    energy: EnergyFn,
    outputs: OutputsFn,
    /// (np, nc, nx, ny, nu)
    sizes: (usize, usize, usize, usize, usize),
    // Keeps the code of the function pointers above mapped.
    _library: libloading::Library,
}

impl CFunctions {
    fn build(program: &Program) -> Result<CFunctions, String> {
        // A private directory (mode 0700 on Unix) with an unpredictable
        // name, made atomically: no other local user can plant a library
        // where we compile and load ours. Removed when it drops.
        let dir = private_build_dir(&program.model_name)?;
        Self::build_in(program, dir.path())
    }

    fn build_in(program: &Program, dir: &Path) -> Result<CFunctions, String> {
        let name = &program.model_name;
        for (ext, text) in render(program, false, true, false) {
            let path = dir.join(format!("{name}.{ext}"));
            std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
        }
        let library = dir.join(libloading::library_filename(name));
        compile(&dir.join(format!("{name}.c")), &library)?;
        // SAFETY: the library is the one just compiled from sinew's C, whose
        // initialisers do nothing.
        let lib = unsafe { libloading::Library::new(&library) }
            .map_err(|e| format!("--backend c: loading {}: {e}", library.display()))?;
        let symbol = |f: &str| format!("{name}_{f}");
        // SAFETY: each symbol is declared in the generated header with the
        // signature of the type it is read as.
        unsafe {
            let abi: AbiFn = get(&lib, &symbol("abi_version"))?;
            let want = sinew_codegen::emit::ABI_VERSION;
            if abi() != want {
                return Err(format!(
                    "--backend c: the compiled code has ABI version {}, expected {want}",
                    abi()
                ));
            }
            Ok(CFunctions {
                prepare: get(&lib, &symbol("prepare"))?,
                rhs: get(&lib, &symbol("rhs"))?,
                jacobian: if program.has_derivatives() {
                    Some(get(&lib, &symbol("jacobian"))?)
                } else {
                    None
                },
                energy: get(&lib, &symbol("energy"))?,
                outputs: get(&lib, &symbol("outputs"))?,
                sizes: (program.np, program.nc, program.nx(), program.ny, program.nu),
                _library: lib,
            })
        }
    }

    /// The C functions read and write exactly the header's lengths, so a
    /// slice of another length would be a bug in `simulate` (never input).
    fn assert_lengths(what: &[(&str, usize, usize)]) {
        for (name, have, want) in what {
            assert_eq!(have, want, "{name}: wrong length for the C backend");
        }
    }
}

/// A fresh private directory to compile a model's C in (see `build`).
fn private_build_dir(model: &str) -> Result<tempfile::TempDir, String> {
    let prefix = format!("sinew-{model}-");
    let mut b = tempfile::Builder::new();
    b.prefix(&prefix);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(0o700));
    }
    b.tempdir()
        .map_err(|e| format!("--backend c: cannot make a private build directory: {e}"))
}

/// Reads symbol `name` as a `T`.
///
/// # Safety
/// `T` must be the symbol's true type.
unsafe fn get<T: Copy>(lib: &libloading::Library, name: &str) -> Result<T, String> {
    // SAFETY: forwarded to the caller.
    unsafe { lib.get::<T>(name.as_bytes()) }
        .map(|s| *s)
        .map_err(|e| format!("--backend c: symbol {name}: {e}"))
}

/// Compiles `source` into the shared library `out` with the C compiler the
/// cc crate finds (`$CC`, else the platform's `cc`).
fn compile(source: &Path, out: &Path) -> Result<(), String> {
    let target = host_triple();
    let tool = cc::Build::new()
        .cargo_metadata(false)
        .cargo_warnings(false)
        .target(&target)
        .host(&target)
        .opt_level(2)
        .std("c99")
        .try_get_compiler()
        .map_err(|e| format!("--backend c needs a C compiler: {e}"))?;
    let mut cmd = tool.to_command();
    // No fused multiply-adds: the tape rounds every product, so the C must
    // too for the two backends to agree bit for bit (clang contracts by
    // default, gcc in its GNU modes).
    if !tool.is_like_msvc() {
        cmd.arg("-ffp-contract=off");
    }
    // The batched rhs's lane copy is most of the compile time, and
    // simulate never calls the batch.
    if let Some(stem) = source.file_stem().and_then(|s| s.to_str()) {
        cmd.arg(format!("-D{}_NO_BATCH_LANES", stem.to_ascii_uppercase()));
    }
    cmd.args(["-shared", "-fPIC", "-o"])
        .arg(out)
        .arg(source)
        .arg("-lm");
    let output = cmd.output().map_err(|e| {
        format!(
            "--backend c needs a C compiler: running {}: {e}",
            tool.path().display()
        )
    })?;
    if !output.status.success() {
        let stderr = String::from_utf8_lossy(&output.stderr);
        let first = stderr.lines().next().unwrap_or("no diagnostics");
        return Err(format!(
            "--backend c: {} failed to compile the generated C: {first}",
            tool.path().display()
        ));
    }
    Ok(())
}

/// The target triple this binary was built for, which is the one cc needs
/// outside a build script.
fn host_triple() -> String {
    let arch = std::env::consts::ARCH;
    match std::env::consts::OS {
        "linux" => format!("{arch}-unknown-linux-gnu"),
        "macos" => format!("{arch}-apple-darwin"),
        "windows" => format!("{arch}-pc-windows-msvc"),
        os => format!("{arch}-unknown-{os}"),
    }
}

impl Functions for CFunctions {
    fn prepare(&mut self, p: &[f64], c: &mut [f64]) -> Result<(), i32> {
        let (np, nc, ..) = self.sizes;
        Self::assert_lengths(&[("p", p.len(), np), ("c", c.len(), nc)]);
        // SAFETY: p and c have the lengths the header gives.
        unsafe { (self.prepare)(p.as_ptr(), c.as_mut_ptr()) };
        Ok(())
    }
    fn rhs(&mut self, x: &[f64], u: &[f64], c: &[f64], xdot: &mut [f64]) -> Result<(), i32> {
        let (_, nc, nx, _, nu) = self.sizes;
        Self::assert_lengths(&[
            ("x", x.len(), nx),
            ("u", u.len(), nu),
            ("c", c.len(), nc),
            ("xdot", xdot.len(), nx),
        ]);
        // SAFETY: as above.
        match unsafe { (self.rhs)(0.0, x.as_ptr(), u.as_ptr(), c.as_ptr(), xdot.as_mut_ptr()) } {
            0 => Ok(()),
            code => Err(code),
        }
    }
    fn jacobian(&mut self, x: &[f64], u: &[f64], c: &[f64], j: &mut [f64]) -> Result<(), i32> {
        let (_, nc, nx, _, nu) = self.sizes;
        Self::assert_lengths(&[
            ("x", x.len(), nx),
            ("u", u.len(), nu),
            ("c", c.len(), nc),
            ("J", j.len(), nx * nx),
        ]);
        // SAFETY: as above.
        let jacobian = self
            .jacobian
            .expect("simulate builds the derivatives when it uses them");
        match unsafe { jacobian(0.0, x.as_ptr(), u.as_ptr(), c.as_ptr(), j.as_mut_ptr()) } {
            0 => Ok(()),
            code => Err(code),
        }
    }
    fn energy(&mut self, x: &[f64], c: &[f64]) -> Result<f64, i32> {
        let (_, nc, nx, _, _) = self.sizes;
        Self::assert_lengths(&[("x", x.len(), nx), ("c", c.len(), nc)]);
        // SAFETY: as above.
        let mut e = 0.0;
        match unsafe { (self.energy)(x.as_ptr(), c.as_ptr(), &mut e) } {
            0 => Ok(e),
            code => Err(code),
        }
    }
    fn outputs(&mut self, x: &[f64], u: &[f64], c: &[f64], y: &mut [f64]) -> Result<(), i32> {
        let (_, nc, nx, ny, nu) = self.sizes;
        Self::assert_lengths(&[
            ("x", x.len(), nx),
            ("u", u.len(), nu),
            ("c", c.len(), nc),
            ("y", y.len(), ny),
        ]);
        // SAFETY: as above.
        match unsafe { (self.outputs)(x.as_ptr(), u.as_ptr(), c.as_ptr(), y.as_mut_ptr()) } {
            0 => Ok(()),
            code => Err(code),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_c_build_directory_is_private_and_unpredictable() {
        // Regression: a fixed `sinew-{model}-{pid}` in the shared temporary
        // directory could be raced by another local user.
        let a = private_build_dir("m").unwrap();
        let b = private_build_dir("m").unwrap();
        assert_ne!(a.path(), b.path());
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(a.path()).unwrap().permissions().mode();
            assert_eq!(mode & 0o077, 0, "mode {mode:o}");
        }
    }
}
