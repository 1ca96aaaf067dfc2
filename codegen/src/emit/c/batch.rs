//! `<model>_rhs_batch`: the rhs of n states at once.
//!
//! The states are in structure-of-arrays layout (component i of state k at
//! `X[i * n + k]`), so one component of consecutive states is contiguous and
//! a block of `<MODEL>_LANES` states is a vector. The rhs's statements are
//! printed once more with every temporary an array over the lanes and every
//! statement a loop over them, which compilers turn into vector
//! instructions (and unroll into registers); sin and cos go through the
//! kernel over all lanes. Each lane runs exactly the arithmetic of
//! `<model>_rhs`, so every state gets the bits the one-state function gives
//! it. A block in which some state fails, and the last `n % LANES` states,
//! are evaluated one state at a time by `<model>_rhs`: the error is that of
//! the first failing state, and the results before it are written.

use super::super::At;
use super::super::{StatementBackend, float_literal, walk};
use super::{PIVOT_TOLERANCE, Program, SourceWriter, Test, code_name, upper, wrap};
use crate::optimize::{BATCH_LANES_BUDGET, Expr, Function, Kind, Stmt, ZERO_TOLERANCE};
use crate::trig::Trig;

/// The batched function's declaration (without the `;`).
pub(in crate::emit) fn signature(p: &Program) -> String {
    let r = format!("{}_RESTRICT", upper(p));
    format!(
        "int {}_rhs_batch(size_t n, double t, const double *{r} X, const double *{r} U, const double *{r} c, double *{r} XD, size_t *failed)",
        p.model_name
    )
}

/// Its comment in the header.
pub(in crate::emit) fn doc(p: &Program) -> String {
    let up = upper(p);
    format!(
        "The rhs of n states at once, in structure-of-arrays layout: component i of state k\n   \
         is X[i*n + k] (i < NX), likewise U[i*n + k] (i < NU; NULL if NU = 0) and XD[i*n + k];\n   \
         c is one parameter set's constants. The states go {up}_LANES at a time through\n   \
         vector instructions ({up}_LANES is 8 with AVX-512, else 4; define it when compiling\n   \
         the .c to choose); each gets the bits {}_rhs gives it. Returns 0, or the code of\n   \
         the first state that fails, with its index in *failed unless failed is NULL; the\n   \
         states before it are written, XD from it on is unspecified.",
        p.model_name
    )
}

/// Whether the program has an rhs to batch.
pub(in crate::emit) fn rhs(p: &Program) -> Option<&Function> {
    p.functions.iter().find(|f| f.kind == Kind::Rhs)
}

/// The lane count's default, chosen by the compiler's target.
pub(in crate::emit) fn lanes_macro(w: &mut SourceWriter, p: &Program) {
    let up = upper(p);
    w.line("/* States per block of the batched rhs: one vector of doubles, or two. */");
    w.directive(format!("#ifndef {up}_LANES"));
    w.directive("#if defined(__AVX512F__)");
    w.line(format!("#define {up}_LANES 8"));
    w.directive("#else");
    w.line(format!("#define {up}_LANES 4"));
    w.directive("#endif");
    w.directive("#endif");
    w.directive(format!("#if {up}_LANES < 1"));
    w.line(format!("#error \"{up}_LANES must be at least 1\""));
    w.directive("#endif");
}

/// Whether the batch evaluates lanes of states together (else one state
/// after the other): up to [`BATCH_LANES_BUDGET`] operations.
pub(in crate::emit) fn in_lanes(f: &Function) -> bool {
    f.op_counts().total() <= BATCH_LANES_BUDGET
}

/// Whether the batched rhs calls the kernel over the lanes.
pub(in crate::emit) fn uses_lane_kernel(p: &Program) -> bool {
    p.trig == Trig::Kernel
        && rhs(p).is_some_and(|f| {
            in_lanes(f) && f.stmts.iter().any(|s| matches!(s, Stmt::SinCos { .. }))
        })
}

/// sin and cos of `<MODEL>_LANES` angles: the kernel's lane loops.
pub(in crate::emit) fn sincos_lanes_kernel(w: &mut SourceWriter, p: &Program) {
    let name = &p.model_name;
    let lanes = format!("{}_LANES", upper(p));
    w.line("/* The batched rhs's angles, a block at a time: the same arithmetic per lane. */");
    w.open(format!(
        "static inline void {name}_sincos_lanes(const double *x, double *s, double *c)"
    ));
    w.directive(super::LIBM_TRIG_CONDITION);
    w.line("int i;");
    w.open(format!("for (i = 0; i < {lanes}; ++i)"));
    w.line("s[i] = sin(x[i]);");
    w.line("c[i] = cos(x[i]);");
    w.close("");
    w.directive("#else");
    super::lane_kernel(w, crate::trig::kernel_constants(), &lanes, &[], false);
    w.directive("#endif");
    w.close("");
}

/// The block function, the one-state fallback and `<model>_rhs_batch`.
pub(in crate::emit) fn functions(w: &mut SourceWriter, p: &Program, f: &Function) {
    let name = &p.model_name;
    let up = upper(p);
    let lanes = format!("{up}_LANES");
    let in_lanes = in_lanes(f);
    if in_lanes {
        // Left out by `-D<MODEL>_NO_BATCH_LANES` (sinew simulate --backend c
        // never calls the batch, and the copy is most of the compile time).
        w.directive(format!("#ifndef {up}_NO_BATCH_LANES"));
        lanes_function(w, p, f);
        w.directive("#endif");
        w.blank();
    }
    state_function(w, p);
    w.blank();
    w.open(signature(p));
    if !in_lanes {
        w.line(format!(
            "/* Over {BATCH_LANES_BUDGET} operations: one state after the other. */"
        ));
    }
    w.line("size_t k = 0;");
    w.open("while (k < n)");
    w.line("size_t end;");
    if in_lanes {
        w.directive(format!("#ifndef {up}_NO_BATCH_LANES"));
        w.open(format!(
            "if (n - k >= {lanes} && {name}_rhs_lanes(n, k, t, X, U, c, XD) == {up}_OK)"
        ));
        w.line(format!("k += {lanes};"));
        w.line("continue;");
        w.close("");
        w.directive("#endif");
    }
    w.line(format!("end = n - k >= {lanes} ? k + {lanes} : n;"));
    w.open("for (; k < end; ++k)");
    w.line(format!(
        "const int status = {name}_rhs_state(n, k, t, X, U, c, XD);"
    ));
    w.open(format!("if (status != {up}_OK)"));
    w.open("if (failed)");
    w.line("*failed = k;");
    w.close("");
    w.line("return status;");
    w.close("");
    w.close("");
    w.close("");
    w.line(format!("return {up}_OK;"));
    w.close("");
}

/// `<model>_rhs_lanes`: the rhs over a block of states.
fn lanes_function(w: &mut SourceWriter, p: &Program, f: &Function) {
    let name = &p.model_name;
    let up = upper(p);
    let r = format!("{up}_RESTRICT");
    let lanes = format!("{up}_LANES");
    w.line(format!(
        "/* {lanes} states from k on; returns nonzero where {name}_rhs would fail for one of them. */"
    ));
    w.open(format!(
        "static int {name}_rhs_lanes(size_t n, size_t k, double t, const double *{r} x, const double *{r} u, const double *{r} c, double *{r} xdot)"
    ));
    for a in super::unused_args(p, f) {
        w.line(format!("(void){a};"));
    }
    w.line("size_t l;");
    if f.stmts.iter().any(|s| {
        matches!(s, Stmt::RequirePivot { .. } | Stmt::RequireCondition { .. })
            || matches!(s, Stmt::RequireFiniteOutputs { .. }) && f.n_out > 0
    }) {
        w.line("int bad;");
    }
    let mut body = Lanes {
        w,
        p,
        up: up.clone(),
        lanes: lanes.clone(),
    };
    walk(p, f, &mut body);
    w.line(format!("return {up}_OK;"));
    w.close("");
}

/// `<model>_rhs_state`: one state of the batch through `<model>_rhs`.
fn state_function(w: &mut SourceWriter, p: &Program) {
    let name = &p.model_name;
    let up = upper(p);
    let r = format!("{up}_RESTRICT");
    let nx = p.nx().max(1);
    w.line(format!(
        "/* State k alone, through {name}_rhs: for the last states and a block that fails. */"
    ));
    w.open(format!(
        "static int {name}_rhs_state(size_t n, size_t k, double t, const double *{r} X, const double *{r} U, const double *{r} c, double *{r} XD)"
    ));
    w.line(format!("double x[{nx}], xdot[{nx}];"));
    if p.nu > 0 {
        w.line(format!("double u[{}];", p.nu));
    } else {
        w.line("(void)U;");
    }
    w.line("size_t i;");
    w.line("int status;");
    w.line(format!(
        "for (i = 0; i < {}; ++i) x[i] = X[i * n + k];",
        p.nx()
    ));
    if p.nu > 0 {
        w.line(format!(
            "for (i = 0; i < {}; ++i) u[i] = U[i * n + k];",
            p.nu
        ));
    }
    let u = if p.nu > 0 { "u" } else { "NULL" };
    w.line(format!("status = {name}_rhs(t, x, {u}, c, xdot);"));
    w.open(format!("if (status != {up}_OK)"));
    w.line("return status;");
    w.close("");
    w.line(format!(
        "for (i = 0; i < {}; ++i) XD[i * n + k] = xdot[i];",
        p.nx()
    ));
    w.line(format!("return {up}_OK;"));
    w.close("");
}

/// The C spelling of each statement over the lanes.
struct Lanes<'a> {
    w: &'a mut SourceWriter,
    p: &'a Program,
    up: String,
    lanes: String,
}

impl Lanes<'_> {
    fn pr(&self, e: &Expr) -> String {
        super::expr(self.p, At::lanes(Kind::Rhs), e, 0)
    }

    fn each(&mut self, body: String) {
        self.w
            .line(format!("for (l = 0; l < {}; ++l) {body}", self.lanes));
    }

    fn fail_if_bad(&mut self, code: String) {
        self.w.open("if (bad)");
        self.w.line(format!("return {code};"));
        self.w.close("");
    }
}

impl StatementBackend for Lanes<'_> {
    fn bind(&mut self, var: u32, value: &Expr) {
        let v = self.pr(value);
        self.w.line(format!("double t{var}[{}];", self.lanes));
        self.each(format!("t{var}[l] = {v};"));
    }

    fn sin_cos(&mut self, sin: u32, cos: u32, arg: &Expr) {
        let a = self.pr(arg);
        let n = self.lanes.clone();
        self.w
            .line(format!("double a{sin}[{n}], t{sin}[{n}], t{cos}[{n}];"));
        self.each(format!("a{sin}[l] = {a};"));
        if self.p.trig == Trig::Kernel {
            self.w.line(format!(
                "{}_sincos_lanes(a{sin}, t{sin}, t{cos});",
                self.p.model_name
            ));
        } else {
            self.w.open(format!("for (l = 0; l < {n}; ++l)"));
            self.w.line(format!("t{sin}[l] = sin(a{sin}[l]);"));
            self.w.line(format!("t{cos}[l] = cos(a{sin}[l]);"));
            self.w.close("");
        }
    }

    fn sin_cos_pair(&mut self, [(s0, c0, a0), (s1, c1, a1)]: [(u32, u32, &Expr); 2]) {
        // The lanes are the states here; each angle is one kernel call.
        self.sin_cos(s0, c0, a0);
        self.sin_cos(s1, c1, a1);
    }

    fn store(&mut self, slot: u32, value: &Expr) {
        let v = self.pr(value);
        let out = super::soa("xdot", slot as usize);
        self.each(format!("{out} = {v};"));
    }

    fn require_pivot(&mut self, value: &Expr, scale: Option<&Expr>, code: i32) {
        let v = wrap(self.p, At::lanes(Kind::Rhs), value, 2);
        self.w.line("bad = 0;");
        match scale {
            Some(sc) => {
                let sc = self.pr(sc);
                self.each(format!(
                    "bad |= !({v} > {} * fabs({sc}));",
                    float_literal(PIVOT_TOLERANCE)
                ))
            }
            None => self.each(format!("bad |= !({v} > 0.0);")),
        }
        let code = code_name(&self.up, code);
        self.fail_if_bad(code);
    }

    fn require_condition(&mut self, value: &Expr, test: Test, scale: Option<&Expr>, _index: u32) {
        let at = At::lanes(Kind::Rhs);
        let holds = match test {
            Test::Positive => format!("{} > 0.0", wrap(self.p, at, value, 2)),
            Test::NonNegative => format!("{} >= 0.0", wrap(self.p, at, value, 2)),
            Test::Zero => format!(
                "fabs({}) <= {} * fmax(1.0, fabs({}))",
                self.pr(value),
                float_literal(ZERO_TOLERANCE),
                scale.map_or("1.0".to_string(), |s| self.pr(s))
            ),
        };
        self.w.line("bad = 0;");
        self.each(format!("bad |= !({holds});"));
        let code = format!("{}_INVALID_PARAMETERS", self.up);
        self.fail_if_bad(code);
    }

    fn require_finite_outputs(&mut self, n_out: usize, code: i32) {
        if n_out == 0 {
            return;
        }
        let name = &self.p.model_name;
        self.w.line("bad = 0;");
        self.w.open(format!("for (size_t i = 0; i < {n_out}; ++i)"));
        self.w.line(format!(
            "for (l = 0; l < {}; ++l) bad |= !{name}_finite(xdot[i * n + k + l]);",
            self.lanes
        ));
        self.w.close("");
        let code = code_name(&self.up, code);
        self.fail_if_bad(code);
    }
}
