//! The C backend: `<model>.h` and `<model>.c`, C99 and valid C++.

use super::{ABI_VERSION, At, SINEW_VERSION, SourceWriter, StatementBackend, float_literal, walk};
use crate::expr::Func;
use crate::optimize::{
    CODE_INVALID_PARAMETERS, CODE_NON_FINITE, CODE_SINGULAR, Expr, Function, Input, Kind,
    PIVOT_TOLERANCE, Program, Stmt, Test, ZERO_TOLERANCE,
};
use crate::trig::Trig;

mod batch;

/// When the C kernel's rounding trick cannot work and libm computes sin
/// and cos instead: wider evaluation (x87) or fast-math reassociation.
const LIBM_TRIG_CONDITION: &str =
    "#if (defined(FLT_EVAL_METHOD) && FLT_EVAL_METHOD != 0) || defined(__FAST_MATH__)";

/// The header and the source, in that order.
pub fn emit(p: &Program) -> (String, String) {
    (header(p), source(p))
}

fn upper(p: &Program) -> String {
    p.model_name.to_ascii_uppercase()
}

/// The argument list of a generated function, with the restrict macro.
fn signature(p: &Program, kind: Kind) -> String {
    let r = format!("{}_RESTRICT", upper(p));
    let name = &p.model_name;
    match kind {
        Kind::Prepare => format!("void {name}_prepare(const double *{r} p, double *{r} c)"),
        Kind::MassMatrix => format!(
            "int {name}_mass_matrix(const double *{r} q, const double *{r} c, double *{r} M)"
        ),
        Kind::Forcing => {
            format!(
                "int {name}_forcing(const double *{r} x, const double *{r} u, const double *{r} c, double *{r} f)"
            )
        }
        Kind::Rhs => format!(
            "int {name}_rhs(double t, const double *{r} x, const double *{r} u, const double *{r} c, double *{r} xdot)"
        ),
        Kind::Energy => {
            format!("int {name}_energy(const double *{r} x, const double *{r} c, double *{r} e)")
        }
        Kind::Outputs => {
            format!(
                "int {name}_outputs(const double *{r} x, const double *{r} u, const double *{r} c, double *{r} y)"
            )
        }
        Kind::CheckParameters => {
            format!("int {name}_check_parameters(const double *{r} p, int *violated)")
        }
        Kind::Jacobian | Kind::InputJacobian => format!(
            "int {name}_{}(double t, const double *{r} x, const double *{r} u, const double *{r} c, double *{r} {})",
            kind.name(),
            out_name(kind)
        ),
        Kind::Residual | Kind::ResidualJacobianX | Kind::ResidualJacobianXdot => format!(
            "int {name}_{}(double t, const double *{r} x, const double *{r} xdot, const double *{r} u, const double *{r} c, double *{r} {})",
            kind.name(),
            out_name(kind)
        ),
    }
}

fn doc(kind: Kind) -> &'static str {
    match kind {
        Kind::Prepare => {
            "Fills c[NC] with the parameter-only constants of p[NP]; call once per parameter set."
        }
        Kind::MassMatrix => "M(q), NQ*NQ row-major. Returns 0, or 2 if an entry is not finite.",
        Kind::Forcing => "f(x, u) with M q'' = f. Returns 0, or 2 if an entry is not finite.",
        Kind::Rhs => {
            "xdot = [qd; M^-1 f; zdot] at x = [q; qd; z] and inputs u. Returns 0, 1 if M is\n   singular, 2 if not finite."
        }
        Kind::Energy => "*e = T + V at x. Returns 0, or 2 if it is not finite.",
        Kind::Outputs => {
            "The named outputs y[NY] at x and u. Returns 0, or 2 if a value is not finite."
        }
        Kind::CheckParameters => {
            "Returns 0 if p[NP] satisfies the parameter constraints listed above, else 3 and,\n   unless violated is NULL, the index of the first constraint it breaks in *violated."
        }
        Kind::Jacobian => {
            "J = d xdot / d x, NX*NX row-major, exact (the rhs's LDL^T reused, never a\n   symbolic inverse). Returns 0, 1 if M is singular, 2 if not finite."
        }
        Kind::InputJacobian => {
            "B = d xdot / d u, NX*NU row-major (with NU = 0 it writes nothing). Returns 0,\n   1 if M is singular, 2 if not finite."
        }
        Kind::Residual => {
            "The implicit form r[NX] = [qd' - v; M(q) v' - f(x, u); z' - g(x, u)] at x = [q; v; z]\n   and its rate xdot = [qd'; v'; z']. Returns 0, or 2 if not finite."
        }
        Kind::ResidualJacobianX => {
            "dr/dx: its RESIDUAL_JACOBIAN_X_NNZ structurally nonzero entries in CSR order\n   (the _row_ptr and _cols arrays above). Returns 0, or 2 if not finite."
        }
        Kind::ResidualJacobianXdot => {
            "dr/dxdot: its RESIDUAL_JACOBIAN_XDOT_NNZ structurally nonzero entries in CSR\n   order (the _row_ptr and _cols arrays above). Returns 0, or 2 if not finite."
        }
    }
}

/// The CSR pattern of a sparse function, as macros and constant arrays.
fn pattern_arrays(w: &mut SourceWriter, p: &Program, f: &Function) {
    let Some(pat) = f.pattern.as_ref().filter(|pat| !pat.dense) else {
        return;
    };
    let up = upper(p);
    let kname = f.kind.name();
    let kup = kname.to_ascii_uppercase();
    w.line(format!(
        "/* Structurally nonzero entries of {}_{kname}: row i holds entries",
        p.model_name
    ));
    w.line("   row_ptr[i] .. row_ptr[i + 1] - 1, in the columns cols[k]. */");
    w.line(format!("#define {up}_{kup}_NNZ {}", pat.entries.len()));
    let list = |w: &mut SourceWriter, name: String, values: Vec<usize>| {
        w.line(format!("static const int {name}[{}] = {{", values.len()));
        w.indent();
        for chunk in values.chunks(16) {
            let items: Vec<String> = chunk.iter().map(usize::to_string).collect();
            w.line(format!("{},", items.join(", ")));
        }
        w.dedent();
        w.line("};");
    };
    list(
        w,
        format!("{}_{kname}_row_ptr", p.model_name),
        pat.row_pointers(),
    );
    list(
        w,
        format!("{}_{kname}_cols", p.model_name),
        pat.entries.iter().map(|&(_, j)| j as usize).collect(),
    );
}

fn header(p: &Program) -> String {
    let up = upper(p);
    let guard = format!("SINEW_{up}_H");
    let mut w = SourceWriter::new();
    w.line(format!(
        "/* @generated by sinew {SINEW_VERSION} from {}. Do not edit.",
        p.source_file
    ));
    w.line(" *");
    w.line(format!(
        " * Model {}: M(q) q'' = f(q, q', z, u), z' = g(q, q', z, u); x = [q; qd; z].",
        p.model_name
    ));
    w.line(" * u holds the inputs; with NU = 0 it is never read and may be NULL.");
    w.line(" * Thread-safe: no global mutable state (only constant tables); every");
    w.line(" * function works on the caller's arrays, so threads may call it at once.");
    w.line(" *");
    w.line(" * Coordinates (q[i], and qd[i] = x[NQ + i]), with initial value and speed:");
    for (i, (n, q0, qd0)) in p.coordinates.iter().enumerate() {
        w.line(format!(
            " *   {i:>2}  {n} = {}, speed {}",
            float_literal(*q0),
            float_literal(*qd0)
        ));
    }
    if !p.states.is_empty() {
        w.line(" * First-order states (z[i] = x[2 NQ + i]), with initial values:");
        for (i, (n, z0)) in p.states.iter().enumerate() {
            w.line(format!(" *   {i:>2}  {n} = {}", float_literal(*z0)));
        }
    }
    if !p.inputs.is_empty() {
        w.line(" * Inputs u[i], with defaults:");
        for (i, (n, u0)) in p.inputs.iter().enumerate() {
            w.line(format!(" *   {i:>2}  {n} = {}", float_literal(*u0)));
        }
    }
    w.line(" * Parameters p[i], with defaults:");
    for (i, (n, d)) in p.parameters.iter().enumerate() {
        w.line(format!(" *   {i:>2}  {n} = {}", float_literal(*d)));
    }
    if !p.outputs.is_empty() {
        w.line(" * Outputs y[i]:");
        for (i, n) in p.outputs.iter().enumerate() {
            w.line(format!(" *   {i:>2}  {n}"));
        }
    }
    if !p.constraints.is_empty() {
        w.line(" * Parameter constraints, tested by check_parameters:");
        for (i, c) in p.constraints.iter().enumerate() {
            w.line(format!(" *   {i:>2}  {}", c.replace("*/", "* /")));
        }
    }
    w.line(" *");
    w.line(format!(" * Return codes: 0 success, {CODE_SINGULAR} singular mass matrix, {CODE_NON_FINITE} non-finite result, {CODE_INVALID_PARAMETERS} invalid parameters."));
    w.line(" * A nonzero return leaves a function's result array unspecified, unless its comment says what it writes.");
    w.line(" */");
    w.line(format!("#ifndef {guard}"));
    w.line(format!("#define {guard}"));
    w.blank();
    w.line("#include <stddef.h>");
    w.line("#include <stdint.h>");
    w.blank();
    w.line("#ifdef __cplusplus");
    w.line("extern \"C\" {");
    w.line("#endif");
    w.blank();
    w.line("/* restrict is C99; C++ compilers spell it __restrict. */");
    w.line(format!("#ifndef {up}_RESTRICT"));
    w.line("#if defined(__cplusplus)");
    w.line(format!("#define {up}_RESTRICT __restrict"));
    w.line("#elif defined(__STDC_VERSION__) && __STDC_VERSION__ >= 199901L");
    w.line(format!("#define {up}_RESTRICT restrict"));
    w.line("#else");
    w.line(format!("#define {up}_RESTRICT"));
    w.line("#endif");
    w.line("#endif");
    w.blank();
    w.line(format!("#define {up}_VERSION \"{SINEW_VERSION}\""));
    w.line("/* Since ABI 2, <model>_energy returns a status code and writes T + V to *e.");
    w.line("   Since ABI 3, x = [q; qd; z], and forcing, rhs and outputs take the inputs u.");
    w.line("   Since ABI 4, the exact jacobian, input_jacobian and the implicit form");
    w.line("   (residual and its sparse Jacobians) are generated too, unless left out.");
    w.line("   Since ABI 5, <model>_rhs_batch evaluates many states at once.");
    w.line(format!(
        "   This file's derivatives: {}. */",
        p.derivatives.describe()
    ));
    w.line(format!("#define {up}_ABI_VERSION {ABI_VERSION}u"));
    w.blank();
    for (name, v) in [
        ("NQ", p.nq),
        ("NZ", p.nz),
        ("NX", p.nx()),
        ("NU", p.nu),
        ("NP", p.np),
        ("NC", p.nc),
        ("NY", p.ny),
    ] {
        w.line(format!("#define {up}_{name} {v}"));
    }
    w.blank();
    for (i, (n, _)) in p.parameters.iter().enumerate() {
        w.line(format!("#define {up}_P_{n} {i}"));
    }
    for (i, (n, _, _)) in p.coordinates.iter().enumerate() {
        w.line(format!("#define {up}_Q_{n} {i}"));
    }
    for (i, (n, _)) in p.states.iter().enumerate() {
        w.line(format!("#define {up}_Z_{n} {i}"));
    }
    for (i, (n, _)) in p.inputs.iter().enumerate() {
        w.line(format!("#define {up}_U_{n} {i}"));
    }
    for (i, n) in p.outputs.iter().enumerate() {
        w.line(format!("#define {up}_Y_{n} {i}"));
    }
    w.blank();
    w.line(format!("#define {up}_OK 0"));
    w.line(format!("#define {up}_SINGULAR {CODE_SINGULAR}"));
    w.line(format!("#define {up}_NON_FINITE {CODE_NON_FINITE}"));
    w.line(format!(
        "#define {up}_INVALID_PARAMETERS {CODE_INVALID_PARAMETERS}"
    ));
    for f in &p.functions {
        if f.pattern.as_ref().is_some_and(|pat| !pat.dense) {
            w.blank();
            pattern_arrays(&mut w, p, f);
        }
    }
    w.blank();
    w.line("/* The ABI version of the compiled code, to compare with the macro. */");
    w.line(format!("uint32_t {}_abi_version(void);", p.model_name));
    for f in &p.functions {
        w.blank();
        w.line(format!("/* {} */", doc(f.kind)));
        w.line(format!("{};", signature(p, f.kind)));
        if f.kind == Kind::Rhs {
            w.blank();
            w.line(format!("/* {} */", batch::doc(p)));
            w.line(format!("{};", batch::signature(p)));
        }
    }
    w.blank();
    w.line("#ifdef __cplusplus");
    w.line("}");
    w.line("#endif");
    w.blank();
    w.line(format!("#endif /* {guard} */"));
    w.finish()
}

fn source(p: &Program) -> String {
    let up = upper(p);
    let mut w = SourceWriter::new();
    w.line(format!(
        "/* @generated by sinew {SINEW_VERSION} from {}. Do not edit. */",
        p.source_file
    ));
    w.line(format!("#include \"{}.h\"", p.model_name));
    w.blank();
    if kernel(p) {
        w.line("#include <float.h>");
    }
    w.line("#include <math.h>");
    if kernel(p) || checks_finite(p) {
        w.line("#include <string.h>");
    }
    w.blank();
    w.line("/* gcc fuses a * b + c into one rounding in its GNU modes on FMA hardware,");
    w.line("   and not alike in the batched rhs's lane loops and the one-state functions;");
    w.line("   off, every product is rounded, as in the tape and the generated Rust. */");
    w.directive("#if defined(__GNUC__) && !defined(__clang__)");
    w.line("#pragma GCC optimize(\"fp-contract=off\")");
    w.directive("#endif");
    if kernel(p) {
        w.blank();
        sincos_kernel(&mut w, p);
    }
    hyperbolic(&mut w, p);
    if p.calls_atan2() {
        w.blank();
        atan2_kernel(&mut w, p);
    }
    if checks_finite(p) {
        w.blank();
        w.line("/* Finite by the bits: under -ffinite-math-only (-ffast-math, -Ofast)");
        w.line("   compilers fold isfinite() to true, and the error codes would go. */");
        w.open(format!(
            "static inline int {}_finite(double v)",
            p.model_name
        ));
        w.line("uint64_t b;");
        w.line("memcpy(&b, &v, sizeof b);");
        w.line("return (b & UINT64_C(0x7ff0000000000000)) != UINT64_C(0x7ff0000000000000);");
        w.close("");
    }
    w.blank();
    w.open(format!("uint32_t {}_abi_version(void)", p.model_name));
    w.line(format!("return {up}_ABI_VERSION;"));
    w.close("");
    for f in &p.functions {
        w.blank();
        function(&mut w, p, f);
    }
    if let Some(f) = batch::rhs(p) {
        w.blank();
        batch::lanes_macro(&mut w, p);
        if batch::uses_lane_kernel(p) {
            w.blank();
            w.directive(format!("#ifndef {}_NO_BATCH_LANES", upper(p)));
            batch::sincos_lanes_kernel(&mut w, p);
            w.directive("#endif");
        }
        w.blank();
        batch::functions(&mut w, p, f);
    }
    w.finish()
}

/// The C translation of `trig/hyperbolic.rs`: tanh, sinh and cosh from
/// libm's expm1 and exp, the same arithmetic as the tape and the Rust.
fn hyperbolic(w: &mut SourceWriter, p: &Program) {
    let name = &p.model_name;
    if p.calls(Func::Tanh) {
        w.blank();
        w.line("/* tanh x = E/(E + 2), E = expm1(2|x|), exp(2|x|) - 1 from 1 on (glibc's exp is");
        w.line("   about four times faster than its expm1): several times faster than glibc's");
        w.line("   tanh, within 3 ulp of it; from |x| = 22 on the quotient rounds to 1. */");
        w.open(format!("static inline double {name}_tanh(double x)"));
        w.line("const double a = fabs(x) > 22.0 ? 22.0 : fabs(x);");
        w.line("const double y = 2.0 * a;");
        w.line("const double e = y < 1.0 ? expm1(y) : exp(y) - 1.0;");
        w.line("return copysign(e / (e + 2.0), x);");
        w.close("");
    }
    if p.calls(Func::Sinh) {
        w.blank();
        w.line("/* sinh x = (E + E/(E + 1))/2, E = expm1(|x|), exp(|x|) - 1 from 1 on; libm where");
        w.line("   E would overflow. */");
        w.open(format!("static inline double {name}_sinh(double x)"));
        w.line("const double a = fabs(x);");
        w.line("double e;");
        w.open("if (a > 709.0)");
        w.line("return sinh(x);");
        w.close("");
        w.line("e = a < 1.0 ? expm1(a) : exp(a) - 1.0;");
        w.line("return copysign(0.5 * (e + e / (e + 1.0)), x);");
        w.close("");
    }
    if p.calls(Func::Cosh) {
        w.blank();
        w.line("/* cosh x = (E + 1/E)/2, E = exp(|x|); libm where E would overflow. */");
        w.open(format!("static inline double {name}_cosh(double x)"));
        w.line("const double a = fabs(x);");
        w.line("double e;");
        w.open("if (a > 709.0)");
        w.line("return cosh(x);");
        w.close("");
        w.line("e = exp(a);");
        w.line("return 0.5 * (e + 1.0 / e);");
        w.close("");
    }
}

/// The C translation of `trig/atan2.rs`, with its constants read from there:
/// the same arithmetic as the tape and the Rust (tests/c_backend.rs checks
/// the bits).
fn atan2_kernel(w: &mut SourceWriter, p: &Program) {
    let name = &p.model_name;
    w.line("/* atan2(y, x): t = min(|x|, |y|)/max(|x|, |y|) reduced by");
    w.line(" * atan t = atan c + atan((t - c)/(1 + t c)), c = 0, 1/2 or 1, to |u| <= 1/4, a");
    w.line(" * polynomial there and the octant. Within 2 ulp of glibc's atan2 and about twice");
    w.line(" * as fast; libm for NaN, infinities, and where both |x| and |y| are below");
    w.line(" * 2^-1000 or one is beyond 2^1000. */");
    w.open(format!(
        "static inline double {name}_atan2(double y, double x)"
    ));
    kernel_constants(w, crate::trig::atan2_constants());
    w.line("const double ax = fabs(x);");
    w.line("const double ay = fabs(y);");
    w.open("if (!(ax <= LIMIT && ay <= LIMIT && (ax >= SMALL || ay >= SMALL)))");
    w.line("return atan2(y, x);");
    w.close("");
    w.line("const int swap = ay > ax;");
    w.line("const double n = swap ? ax : ay;");
    w.line("const double d = swap ? ay : ax;");
    w.line("/* 4n is exact: t < 1/4 is decided without rounding or underflow. */");
    w.line("const int big = 4.0 * n >= 3.0 * d;");
    w.line("const int mid = 4.0 * n >= d;");
    w.line("const double c = big ? 1.0 : (mid ? 0.5 : 0.0);");
    w.line("const double b0 = big ? QUARTER_PI[0] : (mid ? ATAN_HALF[0] : 0.0);");
    w.line("const double b1 = big ? QUARTER_PI[1] : (mid ? ATAN_HALF[1] : 0.0);");
    w.line("const double u = (n - c * d) / (d + c * n);");
    w.line("const double z = u * u;");
    w.line("const double z2 = z * z;");
    w.line("const double z4 = z2 * z2;");
    w.line("const double z8 = z4 * z4;");
    w.line("const double q = ((P[0] + z * P[1]) + z2 * (P[2] + z * P[3])) + z4 * ((P[4] + z * P[5]) + z2 * (P[6] + z * P[7])) + z8 * P[8];");
    w.line("const double r = b0 + (b1 + (u + (u * z) * q));");
    w.line("const int neg = x < 0.0;");
    w.line("const double t0 = swap ? HALF_PI[0] : (neg ? PI[0] : 0.0);");
    w.line("const double t1 = swap ? HALF_PI[1] : (neg ? PI[1] : 0.0);");
    w.line("const double s = neg != swap ? -r : r;");
    w.line("return copysign(t0 + (t1 + s), y);");
    w.close("");
}

/// Whether some function checks its results' finiteness.
fn checks_finite(p: &Program) -> bool {
    p.functions.iter().any(|f| {
        f.n_out > 0
            && f.stmts
                .iter()
                .any(|s| matches!(s, Stmt::RequireFiniteOutputs { .. }))
    })
}

/// Whether the source carries the trigonometric kernel.
fn kernel(p: &Program) -> bool {
    p.trig == Trig::Kernel && p.uses_sin_cos()
}

/// The C translation of `trig/sincos.rs`, with its constants read from
/// there; the tests check that both give the same bits.
fn sincos_kernel(w: &mut SourceWriter, p: &Program) {
    let name = &p.model_name;
    let constants = crate::trig::kernel_constants();
    w.line("/* sin(x) and cos(x) together: reduction by pi/2 in four pieces (Cody-Waite),");
    w.line(" * polynomial kernels on [-pi/4, pi/4] and a branch-free quadrant. Within 2 ulp");
    w.line(" * of glibc for 2^-26 <= |x| <= 823549; libm outside that range, for NaN and");
    w.line(" * infinities, and where doubles are evaluated in a wider format");
    w.line(" * (FLT_EVAL_METHOD != 0) or under -ffast-math/-Ofast (__FAST_MATH__, which lets");
    w.line(" * the compiler reassociate y - ROUND away): the rounding step tolerates neither. */");
    if !super::uses_single_sin_cos(p) {
        // Every angle goes through the two-lane form below.
        sincos2_kernel(w, p, constants);
        return;
    }
    w.open(format!(
        "static inline void {name}_sincos(double x, double *s, double *c)"
    ));
    w.directive(LIBM_TRIG_CONDITION);
    w.line("*s = sin(x);");
    w.line("*c = cos(x);");
    w.directive("#else");
    kernel_constants(w, constants);
    w.line("const double a = fabs(x);");
    w.open("if (!(a >= TINY && a <= REDUCE_LIMIT))");
    w.line("*s = sin(x);");
    w.line("*c = cos(x);");
    w.line("return;");
    w.close("");
    w.line("/* y holds k = round(x * 2/pi) in its low mantissa bits. */");
    w.line("const double y = x * TWO_OVER_PI + ROUND;");
    w.line("const double k = y - ROUND;");
    w.line("uint64_t n;");
    w.line("memcpy(&n, &y, sizeof n);");
    w.line("const double r = (((x - k * P1) - k * P2) - k * P3) - k * P4;");
    w.line("const double z = r * r;");
    w.line("const double z2 = z * z;");
    w.line("const double z4 = z2 * z2;");
    w.line("const double sr = r + (r * z) * ((S[0] + z * S[1]) + z2 * (S[2] + z * S[3]) + z4 * (S[4] + z * S[5]));");
    w.line("const double h = 0.5 * z;");
    w.line("const double wz = 1.0 - h;");
    w.line("const double cr = wz + (((1.0 - wz) - h) + z2 * ((C[0] + z * C[1]) + z2 * (C[2] + z * C[3]) + z4 * (C[4] + z * C[5])));");
    w.line("/* Quadrant n: odd swaps sin and cos; n & 2 negates sin, (n + 1) & 2 cos. */");
    w.line("const uint64_t odd = (uint64_t)0 - (n & 1);");
    w.line("uint64_t sb, cb, sin_bits, cos_bits;");
    w.line("memcpy(&sb, &sr, sizeof sb);");
    w.line("memcpy(&cb, &cr, sizeof cb);");
    w.line("sin_bits = ((cb & odd) | (sb & ~odd)) ^ ((n & 2) << 62);");
    w.line("cos_bits = ((sb & odd) | (cb & ~odd)) ^ (((n + 1) & 2) << 62);");
    w.line("memcpy(s, &sin_bits, sizeof sin_bits);");
    w.line("memcpy(c, &cos_bits, sizeof cos_bits);");
    w.directive("#endif");
    w.close("");
    if super::uses_sin_cos_pairs(p) {
        w.blank();
        sincos2_kernel(w, p, constants);
    }
}

/// The kernel's constants as locals of a C function.
fn kernel_constants(w: &mut SourceWriter, constants: &[(String, Vec<f64>)]) {
    for (cname, values) in constants {
        let v: Vec<String> = values.iter().map(|v| float_literal(*v)).collect();
        if values.len() == 1 {
            w.line(format!("const double {cname} = {};", v[0]));
        } else {
            w.line(format!(
                "static const double {cname}[{}] = {{{}}};",
                v.len(),
                v.join(", ")
            ));
        }
    }
}

/// The kernel on two angles at once, lane by lane in loops of two that the
/// compiler turns into vector instructions; each lane gets the bits of
/// `<model>_sincos`.
fn sincos2_kernel(w: &mut SourceWriter, p: &Program, constants: &[(String, Vec<f64>)]) {
    let name = &p.model_name;
    w.line("/* Two angles at once: the same arithmetic per lane as the function above. */");
    w.open(format!(
        "static inline void {name}_sincos2(double x0, double x1, double *s0, double *c0, double *s1, double *c1)"
    ));
    w.directive(LIBM_TRIG_CONDITION);
    // libm, as the one-lane kernel does there; calling it would leave that
    // function unused (a clang warning) in files that need only pairs.
    w.line("*s0 = sin(x0);");
    w.line("*c0 = cos(x0);");
    w.line("*s1 = sin(x1);");
    w.line("*c1 = cos(x1);");
    w.directive("#else");
    lane_kernel(w, constants, "2", &["const double x[2] = {x0, x1};"], true);
    w.line("*s0 = s[0];");
    w.line("*c0 = c[0];");
    w.line("*s1 = s[1];");
    w.line("*c1 = c[1];");
    w.directive("#endif");
    w.close("");
}

/// The kernel's arithmetic over `n` lanes of the arrays `x`, `s` and `c`, in
/// loops the compiler turns into vector instructions: each lane gets the
/// bits of `<model>_sincos`. `prologue` defines `x`; `own_outputs` declares
/// `s` and `c` (else they are the caller's pointers).
fn lane_kernel(
    w: &mut SourceWriter,
    constants: &[(String, Vec<f64>)],
    n: &str,
    prologue: &[&str],
    own_outputs: bool,
) {
    kernel_constants(w, constants);
    for line in prologue {
        w.line(*line);
    }
    let outputs = if own_outputs {
        format!(", s[{n}], c[{n}]")
    } else {
        String::new()
    };
    w.line(format!(
        "double y[{n}], k[{n}], r[{n}], z[{n}], z2[{n}], z4[{n}], sr[{n}], h[{n}], wz[{n}], cr[{n}]{outputs};"
    ));
    w.line(format!(
        "uint64_t n[{n}], sb[{n}], cb[{n}], odd[{n}], sin_bits[{n}], cos_bits[{n}];"
    ));
    w.line("int l;");
    let lanes = |w: &mut SourceWriter, body: &str| {
        w.line(format!("for (l = 0; l < {n}; ++l) {body}"));
    };
    lanes(w, "y[l] = x[l] * TWO_OVER_PI + ROUND;");
    lanes(w, "k[l] = y[l] - ROUND;");
    w.line("memcpy(n, y, sizeof n);");
    lanes(
        w,
        "r[l] = (((x[l] - k[l] * P1) - k[l] * P2) - k[l] * P3) - k[l] * P4;",
    );
    lanes(w, "z[l] = r[l] * r[l];");
    lanes(w, "z2[l] = z[l] * z[l];");
    lanes(w, "z4[l] = z2[l] * z2[l];");
    lanes(
        w,
        "sr[l] = r[l] + (r[l] * z[l]) * ((S[0] + z[l] * S[1]) + z2[l] * (S[2] + z[l] * S[3]) + z4[l] * (S[4] + z[l] * S[5]));",
    );
    lanes(w, "h[l] = 0.5 * z[l];");
    lanes(w, "wz[l] = 1.0 - h[l];");
    lanes(
        w,
        "cr[l] = wz[l] + (((1.0 - wz[l]) - h[l]) + z2[l] * ((C[0] + z[l] * C[1]) + z2[l] * (C[2] + z[l] * C[3]) + z4[l] * (C[4] + z[l] * C[5])));",
    );
    w.line("memcpy(sb, sr, sizeof sb);");
    w.line("memcpy(cb, cr, sizeof cb);");
    lanes(w, "odd[l] = (uint64_t)0 - (n[l] & 1);");
    lanes(
        w,
        "sin_bits[l] = ((cb[l] & odd[l]) | (sb[l] & ~odd[l])) ^ ((n[l] & 2) << 62);",
    );
    lanes(
        w,
        "cos_bits[l] = ((sb[l] & odd[l]) | (cb[l] & ~odd[l])) ^ (((n[l] + 1) & 2) << 62);",
    );
    w.line("memcpy(s, sin_bits, sizeof sin_bits);");
    w.line("memcpy(c, cos_bits, sizeof cos_bits);");
    w.open(format!("for (l = 0; l < {n}; ++l)"));
    w.open("if (!(fabs(x[l]) >= TINY && fabs(x[l]) <= REDUCE_LIMIT))");
    w.line("s[l] = sin(x[l]);");
    w.line("c[l] = cos(x[l]);");
    w.close("");
    w.close("");
}

/// Component `i` of state `k + l` in structure-of-arrays layout.
fn soa(array: &str, i: usize) -> String {
    match i {
        0 => format!("{array}[k + l]"),
        1 => format!("{array}[n + k + l]"),
        i => format!("{array}[{i} * n + k + l]"),
    }
}

/// An input of a batched function: the state and input arrays hold n states
/// in structure-of-arrays layout; constants are shared.
fn lane_input_name(p: &Program, input: Input) -> String {
    match input {
        Input::Coord(i) => soa("x", i as usize),
        Input::Speed(i) => soa("x", p.nq + i as usize),
        Input::State(i) => soa("x", 2 * p.nq + i as usize),
        Input::U(i) => soa("u", i as usize),
        Input::Rate(i) => soa("xdot", i as usize),
        Input::Const(k) => format!("c[{k}]"),
        Input::Param(i) => format!("p[{i}]"),
    }
}

/// The C name of the array that holds `input` in a function of `kind`.
fn input_name(p: &Program, at: At, input: Input) -> String {
    if at.lanes {
        return lane_input_name(p, input);
    }
    let state = at.kind != Kind::MassMatrix;
    match input {
        Input::Coord(i) if state => format!("x[{i}]"),
        Input::Coord(i) => format!("q[{i}]"),
        Input::Speed(i) => format!("x[{}]", p.nq + i as usize),
        Input::State(i) => format!("x[{}]", 2 * p.nq + i as usize),
        Input::U(i) => format!("u[{i}]"),
        Input::Rate(i) => format!("xdot[{i}]"),
        Input::Const(k) => format!("c[{k}]"),
        Input::Param(i) => format!("p[{i}]"),
    }
}

fn out_name(kind: Kind) -> &'static str {
    match kind {
        Kind::Prepare => "c",
        Kind::MassMatrix => "M",
        Kind::Forcing => "f",
        Kind::Rhs => "xdot",
        Kind::Energy => "e",
        Kind::Outputs => "y",
        Kind::CheckParameters => "",
        Kind::Jacobian => "J",
        Kind::InputJacobian => "B",
        Kind::Residual => "r",
        Kind::ResidualJacobianX => "dr_dx",
        Kind::ResidualJacobianXdot => "dr_dxdot",
    }
}

/// The arguments a function never reads, silenced with `(void)`.
fn unused_args(p: &Program, f: &Function) -> Vec<&'static str> {
    let used = crate::optimize::inputs_used(f);
    let mut out = Vec::new();
    let has = |pred: &dyn Fn(&Input) -> bool| used.iter().any(pred);
    match f.kind {
        Kind::Prepare => {
            if !has(&|i| matches!(i, Input::Param(_))) {
                out.push("p");
            }
        }
        Kind::CheckParameters => {
            if !has(&|i| matches!(i, Input::Param(_))) {
                out.push("p");
            }
            if f.stmts.is_empty() {
                out.push("violated");
            }
            return out;
        }
        Kind::MassMatrix => {
            if !has(&|i| matches!(i, Input::Coord(_))) {
                out.push("q");
            }
        }
        _ => {
            let state =
                |i: &Input| matches!(i, Input::Coord(_) | Input::Speed(_) | Input::State(_));
            if p.nx() == 0 || !has(&state) {
                out.push("x");
            }
            if (matches!(f.kind, Kind::Forcing | Kind::Outputs) || f.kind.is_timed())
                && !has(&|i| matches!(i, Input::U(_)))
            {
                out.push("u");
            }
            if f.kind.reads_rate() && !has(&|i| matches!(i, Input::Rate(_))) {
                out.push("xdot");
            }
        }
    }
    if f.kind != Kind::Prepare && !has(&|i| matches!(i, Input::Const(_))) {
        out.push("c");
    }
    if f.kind.is_timed() {
        out.push("t");
    }
    if f.n_out == 0 {
        out.push(out_name(f.kind));
    }
    out
}

fn function(w: &mut SourceWriter, p: &Program, f: &Function) {
    let up = upper(p);
    w.open(signature(p, f.kind));
    for a in unused_args(p, f) {
        w.line(format!("(void){a};"));
    }
    let mut body = CBody {
        w,
        p,
        kind: f.kind,
        out: out_name(f.kind),
        up: up.clone(),
    };
    walk(p, f, &mut body);
    match f.kind {
        Kind::Prepare => {}
        _ => w.line(format!("return {up}_OK;")),
    }
    w.close("");
}

/// The C spelling of each statement, as lines.
struct CBody<'a> {
    w: &'a mut SourceWriter,
    p: &'a Program,
    kind: Kind,
    out: &'static str,
    up: String,
}

impl CBody<'_> {
    fn pr(&self, e: &Expr) -> String {
        expr(self.p, At::one(self.kind), e, 0)
    }
}

impl StatementBackend for CBody<'_> {
    fn bind(&mut self, var: u32, value: &Expr) {
        let v = self.pr(value);
        self.w.line(format!("const double t{var} = {v};"));
    }

    fn sin_cos(&mut self, sin: u32, cos: u32, arg: &Expr) {
        let a = self.pr(arg);
        if self.p.trig == Trig::Kernel {
            self.w.line(format!("double t{sin}, t{cos};"));
            self.w.line(format!(
                "{}_sincos({a}, &t{sin}, &t{cos});",
                self.p.model_name
            ));
        } else {
            self.w.line(format!("const double t{sin} = sin({a});"));
            self.w.line(format!("const double t{cos} = cos({a});"));
        }
    }

    fn sin_cos_pair(&mut self, [(s0, c0, a0), (s1, c1, a1)]: [(u32, u32, &Expr); 2]) {
        let (a0, a1) = (self.pr(a0), self.pr(a1));
        self.w.line(format!("double t{s0}, t{c0}, t{s1}, t{c1};"));
        self.w.line(format!(
            "{}_sincos2({a0}, {a1}, &t{s0}, &t{c0}, &t{s1}, &t{c1});",
            self.p.model_name
        ));
    }

    fn store(&mut self, slot: u32, value: &Expr) {
        let v = self.pr(value);
        self.w.line(format!("{}[{slot}] = {v};", self.out));
    }

    fn require_pivot(&mut self, value: &Expr, scale: Option<&Expr>, code: i32) {
        let v = wrap(self.p, At::one(self.kind), value, 2);
        match scale {
            Some(sc) => {
                let sc = self.pr(sc);
                self.w.line(format!(
                    "if (!({v} > {} * fabs({sc}))) {{",
                    float_literal(PIVOT_TOLERANCE)
                ))
            }
            None => self.w.line(format!("if (!({v} > 0.0)) {{")),
        }
        self.w.indent();
        self.w
            .line(format!("return {};", code_name(&self.up, code)));
        self.w.dedent();
        self.w.line("}");
    }

    fn require_condition(&mut self, value: &Expr, test: Test, scale: Option<&Expr>, index: u32) {
        let holds = match test {
            Test::Positive => format!("{} > 0.0", wrap(self.p, At::one(self.kind), value, 2)),
            Test::NonNegative => format!("{} >= 0.0", wrap(self.p, At::one(self.kind), value, 2)),
            Test::Zero => format!(
                "fabs({}) <= {} * fmax(1.0, fabs({}))",
                self.pr(value),
                float_literal(ZERO_TOLERANCE),
                scale.map_or("1.0".to_string(), |s| self.pr(s))
            ),
        };
        self.w.open(format!("if (!({holds}))"));
        self.w.open("if (violated)");
        self.w.line(format!("*violated = {index};"));
        self.w.close("");
        self.w
            .line(format!("return {}_INVALID_PARAMETERS;", self.up));
        self.w.close("");
    }

    fn require_finite_outputs(&mut self, n_out: usize, code: i32) {
        if n_out == 0 {
            return;
        }
        self.w.open(format!("for (int i = 0; i < {n_out}; ++i)"));
        self.w.open(format!(
            "if (!{}_finite({}[i]))",
            self.p.model_name, self.out
        ));
        self.w
            .line(format!("return {};", code_name(&self.up, code)));
        self.w.close("");
        self.w.close("");
    }
}

fn code_name(up: &str, code: i32) -> String {
    match code {
        CODE_SINGULAR => format!("{up}_SINGULAR"),
        CODE_NON_FINITE => format!("{up}_NON_FINITE"),
        other => other.to_string(),
    }
}

// Precedence: 1 sum, 2 product, 3 unary, 5 atom.
fn prec(e: &Expr) -> u8 {
    match e {
        Expr::Sum(_) => 1,
        Expr::Mul(_) | Expr::Div(..) => 2,
        Expr::Neg(_) => 3,
        Expr::Lit(v) if *v < 0.0 => 3,
        _ => 5,
    }
}

fn wrap(p: &Program, at: At, e: &Expr, min: u8) -> String {
    let s = expr(p, at, e, 0);
    if prec(e) < min { format!("({s})") } else { s }
}

fn expr(p: &Program, at: At, e: &Expr, _depth: u8) -> String {
    match e {
        Expr::Input(i) => input_name(p, at, *i),
        Expr::Var(v) if at.lanes => format!("t{v}[l]"),
        Expr::Var(v) => format!("t{v}"),
        Expr::Lit(v) if *v < 0.0 => format!("({})", float_literal(*v)),
        Expr::Lit(v) => float_literal(*v),
        Expr::Sum(ts) => {
            let mut s = String::new();
            for (i, (neg, t)) in ts.iter().enumerate() {
                match (i, neg) {
                    (0, false) => s.push_str(&wrap(p, at, t, 1)),
                    (0, true) => s.push_str(&format!("-{}", wrap(p, at, t, 3))),
                    (_, false) => s.push_str(&format!(" + {}", wrap(p, at, t, 1))),
                    (_, true) => s.push_str(&format!(" - {}", wrap(p, at, t, 2))),
                }
            }
            s
        }
        Expr::Neg(a) => format!("-{}", wrap(p, at, a, 5)),
        Expr::Mul(fs) => fs
            .iter()
            .enumerate()
            .map(|(i, f)| wrap(p, at, f, if i == 0 { 2 } else { 3 }))
            .collect::<Vec<_>>()
            .join(" * "),
        Expr::Div(a, b) => format!("{} / {}", wrap(p, at, a, 2), wrap(p, at, b, 3)),
        Expr::Sqrt(a) => format!("sqrt({})", expr(p, at, a, 0)),
        Expr::Call(f @ (Func::Tanh | Func::Sinh | Func::Cosh), a) => {
            format!("{}_{}({})", p.model_name, c_func(*f), expr(p, at, a, 0))
        }
        Expr::Call(f, a) => format!("{}({})", c_func(*f), expr(p, at, a, 0)),
        Expr::Atan2(y, x) => format!(
            "{}_atan2({}, {})",
            p.model_name,
            expr(p, at, y, 0),
            expr(p, at, x, 0)
        ),
        Expr::Powf(b, x) => format!("pow({}, {})", expr(p, at, b, 0), expr(p, at, x, 0)),
        Expr::Select(c, a, b) => {
            format!(
                "({} > 0.0 ? {} : {})",
                wrap(p, at, c, 2),
                wrap(p, at, a, 2),
                wrap(p, at, b, 2)
            )
        }
    }
}

fn c_func(f: Func) -> &'static str {
    match f {
        Func::Sin => "sin",
        Func::Cos => "cos",
        Func::Tan => "tan",
        Func::Asin => "asin",
        Func::Acos => "acos",
        Func::Atan => "atan",
        Func::Exp => "exp",
        Func::Ln => "log",
        Func::Abs => "fabs",
        Func::Sinh => "sinh",
        Func::Cosh => "cosh",
        Func::Tanh => "tanh",
        Func::Floor => "floor",
    }
}
