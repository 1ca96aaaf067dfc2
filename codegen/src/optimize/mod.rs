//! The optimizer: from a model's expressions to straight-line programs, the
//! one intermediate representation every emitter prints.
//!
//! Per generated function, the reachable part of the shared DAG is lowered
//! in id order (a topological order); a node gets a temporary only when it
//! is used more than once; integer powers become multiplication chains; a
//! shared `x^-1` is one reciprocal; sin and cos of one argument are
//! computed together; and every subexpression that depends on parameters
//! only is moved into `prepare`, which fills the constants array `c` once
//! per parameter set. In a function that keeps more values live than
//! `schedule::CROWDED`, the checks then move after the outputs
//! (`checks.rs`) and the statements are reordered for register pressure
//! (`schedule.rs`).
//!
//! **Invariant:** the IR knows nothing of mechanics or of any target
//! language; emitters know nothing of expressions or mechanics.

mod articulated;
mod checks;
mod collect;
mod count;
mod factor;
mod jacobian;
mod lower;
mod schedule;
mod solve;
pub mod tape;

pub use count::OpCounts;

use crate::expr::Func;
use crate::model::Model;

/// A value a function reads from its arguments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Input {
    /// q_i: `q[i]`, or `x[i]` in functions of the state.
    Coord(u32),
    /// q̇_i: `qd[i]`, or `x[NQ + i]`.
    Speed(u32),
    /// z_i, a first-order state: `x[2·NQ + i]`.
    State(u32),
    /// u_i, an input: `u[i]`.
    U(u32),
    /// ẋ_i, the state's rate given to the implicit form: `xdot[i]`.
    Rate(u32),
    /// A parameter-only constant, `c[k]`, filled by `prepare`.
    Const(u32),
    /// A parameter, `p[i]` (only `prepare` reads parameters).
    Param(u32),
}

/// An expression tree of the IR. Leaves are inputs, temporaries and literals.
#[derive(Clone, Debug, PartialEq)]
pub enum Expr {
    Input(Input),
    Var(u32),
    Lit(f64),
    /// Σ ±term; `true` marks a subtracted term. The first term is positive
    /// unless every term is negative.
    Sum(Vec<(bool, Expr)>),
    Neg(Box<Expr>),
    Mul(Vec<Expr>),
    Div(Box<Expr>, Box<Expr>),
    Sqrt(Box<Expr>),
    Call(Func, Box<Expr>),
    Atan2(Box<Expr>, Box<Expr>),
    Powf(Box<Expr>, Box<Expr>),
    /// `if cond > 0 { a } else { b }`.
    Select(Box<Expr>, Box<Expr>, Box<Expr>),
}

/// One statement of a straight-line program.
#[derive(Clone, Debug, PartialEq)]
pub enum Stmt {
    /// `let t{var} = value;`
    Let { var: u32, value: Expr },
    /// `let (t{sin}, t{cos}) = arg.sin_cos();`
    SinCos { sin: u32, cos: u32, arg: Expr },
    /// `out[slot] = value;`
    Store { slot: u32, value: Expr },
    /// Return `code` unless `value > tol·|scale|`, or `value > 0` without a
    /// scale (a pivot of the solve, against its diagonal entry of M).
    RequirePivot {
        value: Expr,
        scale: Option<Expr>,
        code: i32,
    },
    /// Return `code` unless every stored output is finite.
    RequireFiniteOutputs { code: i32 },
    /// Return [`CODE_INVALID_PARAMETERS`], naming constraint `index`, unless
    /// `value` passes `test` (`Zero`: |value| ≤ 1e-9·max(1, |scale|)).
    RequireCondition {
        value: Expr,
        test: Test,
        scale: Option<Expr>,
        index: u32,
    },
}

/// What a [`Stmt::RequireCondition`] asks of its value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Test {
    Positive,
    NonNegative,
    Zero,
}

/// Relative tolerance of a `Zero` condition.
pub const ZERO_TOLERANCE: f64 = 1e-9;

/// What a generated function computes, which fixes its signature.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Prepare,
    MassMatrix,
    Forcing,
    Rhs,
    Energy,
    Outputs,
    /// The model's parameter-only constraints, checked on `p`.
    CheckParameters,
    /// ∂ẋ/∂x, NX × NX row-major.
    Jacobian,
    /// ∂ẋ/∂u, NX × NU row-major.
    InputJacobian,
    /// The implicit form r(x, ẋ, u) = [q̇ − v; M v̇ − f; ż − g].
    Residual,
    /// ∂r/∂x, its structurally nonzero entries in [`Pattern`] order.
    ResidualJacobianX,
    /// ∂r/∂ẋ, likewise.
    ResidualJacobianXdot,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::Prepare => "prepare",
            Kind::MassMatrix => "mass_matrix",
            Kind::Forcing => "forcing",
            Kind::Rhs => "rhs",
            Kind::Energy => "energy",
            Kind::Outputs => "outputs",
            Kind::CheckParameters => "check_parameters",
            Kind::Jacobian => "jacobian",
            Kind::InputJacobian => "input_jacobian",
            Kind::Residual => "residual",
            Kind::ResidualJacobianX => "residual_jacobian_x",
            Kind::ResidualJacobianXdot => "residual_jacobian_xdot",
        }
    }

    /// Whether the function reads the state's rate ẋ (the implicit form).
    pub fn reads_rate(self) -> bool {
        matches!(
            self,
            Kind::Residual | Kind::ResidualJacobianX | Kind::ResidualJacobianXdot
        )
    }

    /// Whether the function takes `t, x, u, c` like `rhs` (and `xdot` after
    /// `x` when it [`reads_rate`](Kind::reads_rate)).
    pub fn is_timed(self) -> bool {
        matches!(
            self,
            Kind::Rhs
                | Kind::Jacobian
                | Kind::InputJacobian
                | Kind::Residual
                | Kind::ResidualJacobianX
                | Kind::ResidualJacobianXdot
        )
    }
}

/// Which entries of a matrix-valued function are structurally nonzero: every
/// entry outside is exactly zero for every state and parameter.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pattern {
    pub rows: usize,
    pub cols: usize,
    /// (row, column), row-major (the CSR order).
    pub entries: Vec<(u32, u32)>,
    /// Whether the function stores the whole matrix (row-major) rather than
    /// only `entries`, in their order.
    pub dense: bool,
}

impl Pattern {
    /// CSR row pointers: row i's entries are `entries[ptr[i]..ptr[i + 1]]`.
    pub fn row_pointers(&self) -> Vec<usize> {
        let mut ptr = vec![0; self.rows + 1];
        for &(i, _) in &self.entries {
            ptr[i as usize + 1] += 1;
        }
        for i in 0..self.rows {
            ptr[i + 1] += ptr[i];
        }
        ptr
    }
}

#[derive(Clone, Debug)]
pub struct Function {
    pub kind: Kind,
    pub stmts: Vec<Stmt>,
    /// Length of the output array (1 for energy, which returns its value).
    pub n_out: usize,
    /// Number of temporaries.
    pub n_vars: u32,
    /// The structurally nonzero entries of a matrix-valued result (the
    /// derivative functions).
    pub pattern: Option<Pattern>,
}

impl Function {
    pub fn op_counts(&self) -> OpCounts {
        count::count(&self.stmts)
    }
}

/// Everything generated for one model.
#[derive(Clone, Debug)]
pub struct Program {
    pub model_name: String,
    pub source_file: String,
    pub nq: usize,
    /// First-order states: x = [q; q̇; z].
    pub nz: usize,
    pub nu: usize,
    pub np: usize,
    pub nc: usize,
    pub ny: usize,
    pub coordinates: Vec<(String, f64, f64)>,
    /// First-order states: name and initial value.
    pub states: Vec<(String, f64)>,
    /// Inputs: name and default value.
    pub inputs: Vec<(String, f64)>,
    pub parameters: Vec<(String, f64)>,
    pub outputs: Vec<String>,
    pub functions: Vec<Function>,
    /// The descriptions of the parameter-only constraints, in the order
    /// `check_parameters` tests them.
    pub constraints: Vec<String>,
    /// How the emitters and the tape compute sin and cos.
    pub trig: crate::trig::Trig,
    /// Which derivation M and f came from (`"recursive"` or `"lagrange"`),
    /// recorded in the manifest.
    pub formulation: &'static str,
    /// How the rhs solves M q̈ = f; recorded in the manifest.
    pub rhs_solve: RhsSolve,
    /// DAG nodes after optimization: the model's, the factored sums' and
    /// the derivatives' (a measure of what building the program cost).
    pub nodes: usize,
    /// The heap of the arena behind those nodes ([`crate::expr::Arena::heap_bytes`]) at
    /// its largest, the end of the build: the derivation's peak memory.
    pub arena_bytes: usize,
    /// Whether the derivative functions are in `functions`, and why not.
    pub derivatives: DerivativeStatus,
}

/// How the rhs solves M q̈ = f.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RhsSolve {
    /// M formed and factored (LDLᵀ).
    Ldlt,
    /// The articulated-body solve over the kinematic tree, O(n), taken
    /// when it is the shorter program.
    Articulated,
}

impl RhsSolve {
    pub fn name(self) -> &'static str {
        match self {
            RhsSolve::Ldlt => "ldlt",
            RhsSolve::Articulated => "articulated",
        }
    }

    pub fn describe(self) -> &'static str {
        match self {
            RhsSolve::Ldlt => "LDLT of M",
            RhsSolve::Articulated => {
                "articulated-body algorithm over the tree (shorter than M's LDLT here)"
            }
        }
    }
}

/// Whether a program carries the derivative functions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Derivatives {
    /// Generated unless they would take more than [`DERIVATIVE_BUDGET`]
    /// operations (then left out, and the program says so).
    #[default]
    Auto,
    /// Always generated, whatever their size.
    On,
    /// Never generated.
    Off,
}

/// The most operations [`Derivatives::Auto`] generates in the derivative
/// functions together. Past it the straight-line code grows into megabytes
/// that take C compilers minutes: under gcc -O2 the planar 8-link chain's C
/// (19,000 derivative operations) compiles in 5.5 s, the 12-link chain's
/// (51,000) in 33 s, the 20-link chain's (150,000; 2.4 MB) in 337 s against
/// 1.9 s without them.
pub const DERIVATIVE_BUDGET: usize = 25_000;

/// The largest rhs (in operations) whose batched form gets a lane-by-lane
/// copy. A bigger rhs has instruction-level parallelism of its own, and the
/// copy's vectorized loops cost gcc -O2 five times the rest of the file's
/// compile time (a 10-link chain, 1,493 operations: 0.7 s without, 3.3 s
/// with; 14 links, 2,863: 1.3 s and 8.2 s) and tens of KB of stack at 8
/// lanes, so its `rhs_batch` evaluates the states one after the other
/// (same signature, same bits). Every example model is under it.
pub const BATCH_LANES_BUDGET: usize = 500;

/// What became of the derivative functions of a program.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DerivativeStatus {
    Generated,
    /// [`Derivatives::Off`].
    NotRequested,
    /// [`Derivatives::Auto`] left them out: they would have taken
    /// `operations`, more than [`DERIVATIVE_BUDGET`] (counted, or estimated
    /// as NX times the rhs's when that is over four budgets).
    OverBudget {
        operations: usize,
        estimated: bool,
    },
}

impl DerivativeStatus {
    /// One line for the header, the manifest and `sinew emit`.
    pub fn describe(self) -> String {
        match self {
            DerivativeStatus::Generated => "generated".to_string(),
            DerivativeStatus::NotRequested => "left out on request".to_string(),
            DerivativeStatus::OverBudget {
                operations,
                estimated,
            } => format!(
                "left out: {}{operations} operations, over the budget of {DERIVATIVE_BUDGET} (ask for them with --derivatives on or Builder::derivatives(Derivatives::On))",
                if estimated { "about " } else { "" }
            ),
        }
    }
}

/// Relative pivot tolerance of the generated solve: M is declared singular
/// when a pivot falls below this fraction of its diagonal entry.
pub const PIVOT_TOLERANCE: f64 = 1e-12;

/// Return codes of the generated int functions.
pub const CODE_SINGULAR: i32 = 1;
pub const CODE_NON_FINITE: i32 = 2;
pub const CODE_INVALID_PARAMETERS: i32 = 3;

impl Program {
    /// Optimizes every function of `model`, the exact derivatives and the
    /// implicit form included unless they exceed [`DERIVATIVE_BUDGET`]
    /// ([`Derivatives::Auto`]).
    pub fn build(model: &Model) -> Program {
        lower::build(model, Derivatives::Auto, None)
    }

    /// [`Program::build`] with a choice of derivative functions (`jacobian`,
    /// `input_jacobian`, `residual` and its Jacobians): on long chains they
    /// are most of the generated code and of its compile time, and a
    /// simulation by an explicit method never calls them.
    pub fn build_with(model: &Model, derivatives: Derivatives) -> Program {
        lower::build(model, derivatives, None)
    }

    /// [`Program::build_with`] with the rhs's solve chosen rather than the
    /// shorter one: for comparing the two. The articulated solve needs a
    /// model derived by the recursive formulation; others keep the LDLᵀ.
    pub fn build_solving(model: &Model, derivatives: Derivatives, solve: RhsSolve) -> Program {
        lower::build(model, derivatives, Some(solve))
    }

    /// Whether the program has the derivative functions.
    pub fn has_derivatives(&self) -> bool {
        self.functions.iter().any(|f| f.kind == Kind::Jacobian)
    }

    /// Whether any function computes the sin and cos of one angle together
    /// (so the emitters need the trigonometric kernel: a lone sin or cos is
    /// libm's).
    pub fn uses_sin_cos(&self) -> bool {
        self.functions
            .iter()
            .any(|f| f.stmts.iter().any(|s| matches!(s, Stmt::SinCos { .. })))
    }

    /// Whether an expression of any function calls `func` (sin and cos
    /// computed together, [`Stmt::SinCos`], aside).
    pub fn calls(&self, func: Func) -> bool {
        self.any_expr(|x| matches!(x, Expr::Call(g, _) if *g == func))
    }

    /// Whether some function calls atan2 (and so carries its kernel).
    pub fn calls_atan2(&self) -> bool {
        self.any_expr(|x| matches!(x, Expr::Atan2(..)))
    }

    /// Whether `pred` holds for some expression of some function.
    fn any_expr(&self, pred: impl Fn(&Expr) -> bool) -> bool {
        self.functions
            .iter()
            .any(|f| f.stmts.iter().flat_map(Stmt::exprs).any(|e| e.any(&pred)))
    }

    /// The state's length, 2·NQ + NZ.
    pub fn nx(&self) -> usize {
        2 * self.nq + self.nz
    }

    /// The function `kind` (the derivative kinds exist only when the program
    /// was built with them, [`Program::has_derivatives`]).
    pub fn function(&self, kind: Kind) -> &Function {
        self.functions
            .iter()
            .find(|f| f.kind == kind)
            .expect("every kind is generated")
    }
}

impl Expr {
    /// Whether `pred` holds for this expression or any part of it (a
    /// traversal with its own stack: no recursion on depth).
    pub fn any(&self, mut pred: impl FnMut(&Expr) -> bool) -> bool {
        let mut stack = vec![self];
        while let Some(e) = stack.pop() {
            if pred(e) {
                return true;
            }
            match e {
                Expr::Input(_) | Expr::Var(_) | Expr::Lit(_) => {}
                Expr::Sum(ts) => stack.extend(ts.iter().map(|t| &t.1)),
                Expr::Mul(fs) => stack.extend(fs),
                Expr::Neg(a) | Expr::Sqrt(a) | Expr::Call(_, a) => stack.push(a),
                Expr::Div(a, b) | Expr::Atan2(a, b) | Expr::Powf(a, b) => {
                    stack.extend([&**a, &**b])
                }
                Expr::Select(c, a, b) => stack.extend([&**c, &**a, &**b]),
            }
        }
        false
    }
}

impl Stmt {
    /// The expressions the statement evaluates.
    pub fn exprs(&self) -> impl Iterator<Item = &Expr> {
        let (a, b) = match self {
            Stmt::Let { value, .. } | Stmt::Store { value, .. } => (Some(value), None),
            Stmt::SinCos { arg, .. } => (Some(arg), None),
            Stmt::RequirePivot { value, scale, .. }
            | Stmt::RequireCondition { value, scale, .. } => (Some(value), scale.as_ref()),
            Stmt::RequireFiniteOutputs { .. } => (None, None),
        };
        a.into_iter().chain(b)
    }

    /// The temporaries the statement reads, sorted, each once.
    pub fn vars_read(&self) -> Vec<u32> {
        let mut out = Vec::new();
        for e in self.exprs() {
            e.any(|x| {
                if let Expr::Var(v) = x {
                    out.push(*v);
                }
                false
            });
        }
        out.sort_unstable();
        out.dedup();
        out
    }
}

/// Every input a function reads, sorted and deduplicated.
pub fn inputs_used(f: &Function) -> Vec<Input> {
    let mut out = Vec::new();
    for e in f.stmts.iter().flat_map(Stmt::exprs) {
        e.any(|x| {
            if let Expr::Input(i) = x {
                out.push(*i);
            }
            false
        });
    }
    out.sort_unstable();
    out.dedup();
    out
}
