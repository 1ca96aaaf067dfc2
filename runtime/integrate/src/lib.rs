//! Integrators for ẋ = f(t, x): fixed-step RK4, and adaptive Dormand–Prince
//! 5(4) and DOP853 with Hairer's PI step-size control and dense output.
//!
//! Work arrays are allocated once per run, never per step. The right-hand
//! side is any `FnMut(t, x, ẋ) -> Result<(), E>`, so generated models, the
//! CLI's tape and hand-written systems all plug in, each with its own error
//! type. For stiff muscle dynamics, `implicit::bdf` (feature `diffsol`)
//! is a function of the same shape on diffsol's BDF method. Re-exported by
//! the runtime as `sinew::integrate`.

use std::fmt;

#[cfg(feature = "diffsol")]
pub mod implicit;
mod trajectory;

pub use trajectory::{Trajectory, energy_drift};

/// Tolerances and limits of an adaptive run.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    pub rtol: f64,
    pub atol: f64,
    /// Absolute tolerances per component, overriding `atol` when given (its
    /// length must be the state's).
    pub atol_each: Option<Vec<f64>>,
    /// Initial step; estimated from the problem when `None`.
    pub first_step: Option<f64>,
    pub max_step: f64,
    pub max_steps: usize,
    /// Compute the method's own dense output (DOP853 spends three extra
    /// stages per step on it). When off, a step is interpolated by the cubic
    /// Hermite polynomial of its end points and derivatives.
    pub dense_output: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            rtol: 1e-10,
            atol: 1e-10,
            atol_each: None,
            first_step: None,
            max_step: f64::INFINITY,
            max_steps: 1_000_000,
            dense_output: true,
        }
    }
}

/// What an observer tells the integrator after a step: `()` means go on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flow {
    Continue,
    /// End the run after this step (an event was found, say).
    Stop,
}

impl From<()> for Flow {
    fn from(_: ()) -> Flow {
        Flow::Continue
    }
}

/// Counters of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    pub accepted: usize,
    pub rejected: usize,
    pub rhs_evaluations: usize,
    /// Exact Jacobians evaluated (implicit methods given one).
    pub jacobian_evaluations: usize,
}

/// Why a run stopped early.
#[derive(Clone, Debug, PartialEq)]
pub enum IntegrateError<E> {
    /// The right-hand side failed (a singular mass matrix, a non-finite value).
    Rhs { t: f64, state: Vec<f64>, error: E },
    /// The step size fell below what the time's precision can resolve.
    StepSizeUnderflow { t: f64, h: f64 },
    /// `max_steps` steps were not enough.
    TooManySteps { t: f64, steps: usize },
    /// Invalid input: a non-finite or inconsistent argument.
    InvalidInput(&'static str),
    /// The implicit solver gave up (its own message): the Newton iteration
    /// kept failing, or its step size collapsed.
    SolverFailed(String),
}

impl<E: fmt::Display> fmt::Display for IntegrateError<E> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IntegrateError::Rhs { t, state, error } => {
                write!(f, "{error} at t = {t} (state {state:?})")
            }
            IntegrateError::StepSizeUnderflow { t, h } => {
                write!(f, "step size underflow at t = {t} (h = {h:e})")
            }
            IntegrateError::TooManySteps { t, steps } => {
                write!(f, "too many steps ({steps}) before t = {t}")
            }
            IntegrateError::InvalidInput(what) => write!(f, "invalid input: {what}"),
            IntegrateError::SolverFailed(why) => write!(f, "the implicit solver failed: {why}"),
        }
    }
}

impl<E: fmt::Display + fmt::Debug> std::error::Error for IntegrateError<E> {}

/// Storage for a state: `Vec<f64>` when the size is known at run time,
/// `[f64; N]` when it is known at compile time (the loops then unroll).
pub trait State:
    Clone
    + AsRef<[f64]>
    + AsMut<[f64]>
    + std::ops::Index<usize, Output = f64>
    + std::ops::IndexMut<usize>
{
    fn zeros(n: usize) -> Self;
}

impl State for Vec<f64> {
    fn zeros(n: usize) -> Self {
        vec![0.0; n]
    }
}

impl<const N: usize> State for [f64; N] {
    fn zeros(_: usize) -> Self {
        [0.0; N]
    }
}

/// x > 0, and false for NaN.
fn positive(x: f64) -> bool {
    x > 0.0
}

fn call<F, E>(
    f: &mut F,
    t: f64,
    x: &[f64],
    out: &mut [f64],
    stats: &mut Stats,
) -> Result<(), IntegrateError<E>>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
{
    stats.rhs_evaluations += 1;
    f(t, x, out).map_err(|error| IntegrateError::Rhs {
        t,
        state: x.to_vec(),
        error,
    })
}

/// Classic fourth-order Runge–Kutta with fixed step `h` from `t0` to `t_end`
/// (the last step shortened to land on `t_end`). `observe(t, x)` sees the
/// initial state and every step.
pub fn rk4<F, O, R, E>(
    mut f: F,
    t0: f64,
    x0: &[f64],
    t_end: f64,
    h: f64,
    mut observe: O,
) -> Result<Stats, IntegrateError<E>>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    O: FnMut(f64, &[f64]) -> R,
    R: Into<Flow>,
{
    if !positive(h) || !t0.is_finite() || !t_end.is_finite() || t_end < t0 {
        return Err(IntegrateError::InvalidInput(
            "rk4 needs h > 0 and t0 ≤ t_end",
        ));
    }
    let n = x0.len();
    let mut x = x0.to_vec();
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
    );
    let mut stats = Stats::default();
    let mut t = t0;
    observe(t, &x);
    // A hair under, so that a span of exactly k steps is not k + 1.
    let steps = ((t_end - t0) / h * (1.0 - 1e-12)).ceil() as usize;
    for i in 0..steps {
        let hh = if i + 1 == steps { t_end - t } else { h };
        call(&mut f, t, &x, &mut k1, &mut stats)?;
        for j in 0..n {
            tmp[j] = x[j] + 0.5 * hh * k1[j];
        }
        call(&mut f, t + 0.5 * hh, &tmp, &mut k2, &mut stats)?;
        for j in 0..n {
            tmp[j] = x[j] + 0.5 * hh * k2[j];
        }
        call(&mut f, t + 0.5 * hh, &tmp, &mut k3, &mut stats)?;
        for j in 0..n {
            tmp[j] = x[j] + hh * k3[j];
        }
        call(&mut f, t + hh, &tmp, &mut k4, &mut stats)?;
        for j in 0..n {
            x[j] += hh / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        }
        t = if i + 1 == steps {
            t_end
        } else {
            t0 + (i + 1) as f64 * h
        };
        stats.accepted += 1;
        if observe(t, &x).into() == Flow::Stop {
            return Ok(stats);
        }
    }
    Ok(stats)
}

/// Hairer's PI step-size controller, shared by the adaptive methods:
/// h_new = h · clamp(safe · err^(−expo1) · err_old^β, 1/facc1, 1/facc2).
/// ln(1e-4), Hairer's floor of the remembered error.
const LN_1E_4: f64 = -9.210340371976182;

struct StepControl {
    safe: f64,
    facc1: f64,
    facc2: f64,
    beta: f64,
    expo1: f64,
    /// facold^β, Hairer's memory of the last accepted error.
    facold_beta: f64,
    last_rejected: bool,
}

impl StepControl {
    /// `fac1`, `fac2` bound the step ratio (h_new/h ∈ [fac1, fac2]).
    fn new(expo1: f64, beta: f64, fac1: f64, fac2: f64) -> StepControl {
        StepControl {
            safe: 0.9,
            facc1: 1.0 / fac1,
            facc2: 1.0 / fac2,
            beta,
            expo1,
            facold_beta: (beta * LN_1E_4).exp(),
            last_rejected: false,
        }
    }

    /// A step whose error could not be computed: shrink hard.
    fn failed(&mut self, h: f64) -> f64 {
        self.last_rejected = true;
        0.1 * h
    }

    /// `Ok(next h)` when a step of size `h` with scaled error `e` is
    /// accepted, `Err(retry h)` when it is rejected.
    ///
    /// The powers go through one logarithm and exponentials rather than
    /// `powf`, whose correctly rounded result a step-size heuristic does not
    /// need: two `powf` per step were a sixth of DOP853's own time.
    fn decide(&mut self, e: f64, h: f64) -> Result<f64, f64> {
        let ln_e = e.ln();
        let fac11 = (self.expo1 * ln_e).exp();
        if e <= 1.0 {
            let fac = (fac11 / self.facold_beta / self.safe).clamp(self.facc2, self.facc1);
            self.facold_beta = (self.beta * ln_e.max(LN_1E_4)).exp();
            let mut hnew = h / fac;
            if self.last_rejected {
                hnew = hnew.min(h);
            }
            self.last_rejected = false;
            Ok(hnew)
        } else {
            self.last_rejected = true;
            Err(h / self.facc1.min(fac11 / self.safe))
        }
    }
}

/// The Dormand–Prince 5(4) tableau (Hairer, Nørsett & Wanner, *Solving ODEs I*).
pub mod dopri5_tableau {
    pub const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
    pub const A: [[f64; 6]; 7] = [
        [0.0; 6],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
        [
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
            0.0,
            0.0,
        ],
        [
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
            0.0,
        ],
        [
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ];
    /// The fifth-order weights (the last row of A: the method is FSAL).
    pub const B: [f64; 7] = [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
        0.0,
    ];
    /// The fourth-order embedded weights.
    pub const B_HAT: [f64; 7] = [
        5179.0 / 57600.0,
        0.0,
        7571.0 / 16695.0,
        393.0 / 640.0,
        -92097.0 / 339200.0,
        187.0 / 2100.0,
        1.0 / 40.0,
    ];
    /// Dense output (Hairer's `dopri5` continuous extension).
    pub const D: [f64; 7] = [
        -12715105075.0 / 11282082432.0,
        0.0,
        87487479700.0 / 32700410799.0,
        -10690763975.0 / 1880347072.0,
        701980252875.0 / 199316789632.0,
        -1453857185.0 / 822651844.0,
        69997945.0 / 29380423.0,
    ];
}

/// The state between two accepted steps, as Hairer's dense output: a
/// polynomial in θ = (t − t₀)/h accurate to the method's order (4 for
/// Dormand–Prince 5(4), 7 for DOP853).
#[derive(Clone, Debug)]
pub struct DenseStep {
    pub t0: f64,
    pub h: f64,
    kind: DenseKind,
    /// Dopri5: Hairer's rcont1..5. Dop853: the state at t0, then F₁..F₇.
    r: Vec<Vec<f64>>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum DenseKind {
    Dopri5,
    Dop853,
}

impl DenseStep {
    fn new(kind: DenseKind, t0: f64, n: usize) -> DenseStep {
        let rows = if kind == DenseKind::Dopri5 { 5 } else { 8 };
        DenseStep {
            t0,
            h: 0.0,
            kind,
            r: vec![vec![0.0; n]; rows],
        }
    }

    pub fn t1(&self) -> f64 {
        self.t0 + self.h
    }

    /// The first time in this step where `g(t, x(t))` changes sign, to
    /// within `tol` in time, or `None`. `buf` holds a state. Bisection on
    /// the dense output: robust, and ~40 evaluations reach 1e-12 on a unit step.
    pub fn locate_sign_change<G>(&self, buf: &mut [f64], tol: f64, mut g: G) -> Option<f64>
    where
        G: FnMut(f64, &[f64]) -> f64,
    {
        let (mut a, mut b) = (self.t0, self.t1());
        self.eval(a, buf);
        let ga = g(a, buf);
        self.eval(b, buf);
        let gb = g(b, buf);
        if ga == 0.0 {
            return Some(a);
        }
        if !(ga.signum() != gb.signum() || gb == 0.0) || ga.is_nan() || gb.is_nan() {
            return None;
        }
        let sa = ga.signum();
        while b - a > tol.max(f64::EPSILON * b.abs()) {
            let m = 0.5 * (a + b);
            self.eval(m, buf);
            let gm = g(m, buf);
            if gm == 0.0 {
                return Some(m);
            }
            if gm.signum() == sa { a = m } else { b = m }
        }
        Some(b)
    }

    /// x(t) for t in [t0, t0 + h], written into `out`.
    pub fn eval(&self, t: f64, out: &mut [f64]) {
        let th = (t - self.t0) / self.h;
        let th1 = 1.0 - th;
        let r = &self.r;
        match self.kind {
            DenseKind::Dopri5 => {
                for (i, o) in out.iter_mut().enumerate() {
                    *o =
                        r[0][i] + th * (r[1][i] + th1 * (r[2][i] + th * (r[3][i] + th1 * r[4][i])));
                }
            }
            DenseKind::Dop853 => {
                // y0 + θ(F1 + (1−θ)(F2 + θ(F3 + (1−θ)(F4 + …)))), innermost first.
                for (i, o) in out.iter_mut().enumerate() {
                    let mut acc = 0.0;
                    for (k, f) in r[1..].iter().rev().enumerate() {
                        acc += f[i];
                        acc *= if k % 2 == 0 { th } else { th1 };
                    }
                    *o = r[0][i] + acc;
                }
            }
        }
    }
}

impl Options {
    /// The absolute tolerance of component `j`.
    #[inline]
    fn atol(&self, j: usize) -> f64 {
        match &self.atol_each {
            Some(v) => v[j],
            None => self.atol,
        }
    }

    /// Checks the tolerances against a state of `n` components.
    fn check(&self, n: usize) -> Result<(), &'static str> {
        if !positive(self.rtol) || self.atol.is_nan() || self.atol < 0.0 || !positive(self.max_step)
        {
            return Err("the integrator needs rtol > 0, atol ≥ 0 and max_step > 0");
        }
        if let Some(v) = &self.atol_each
            && (v.len() != n || v.iter().any(|a| a.is_nan() || *a < 0.0))
        {
            return Err("atol_each needs one tolerance ≥ 0 per state component");
        }
        Ok(())
    }
}

/// Weighted RMS norm with the scale atol_j + rtol·max(|a_j|, |b_j|).
fn error_norm(err: &[f64], a: &[f64], b: &[f64], o: &Options) -> f64 {
    let n = err.len().max(1) as f64;
    let s: f64 = err
        .iter()
        .zip(a.iter().zip(b))
        .enumerate()
        .map(|(j, (e, (x, y)))| {
            let sk = o.atol(j) + o.rtol * x.abs().max(y.abs());
            (e / sk) * (e / sk)
        })
        .sum();
    (s / n).sqrt()
}

/// The checks every adaptive method makes before its first step; `span`
/// is its message for a bad time span.
fn check_run(
    opts: &Options,
    t0: f64,
    x0: &[f64],
    t_end: f64,
    span: &'static str,
) -> Result<(), &'static str> {
    opts.check(x0.len())?;
    if !t0.is_finite() || !t_end.is_finite() || t_end < t0 {
        return Err(span);
    }
    if x0.iter().any(|v| !v.is_finite()) {
        return Err("the initial state is not finite");
    }
    Ok(())
}

/// Adaptive Dormand–Prince 5(4) from `t0` to `t_end`. `observe` receives
/// every accepted step as a [`DenseStep`], so callers sample the solution
/// wherever they like (a fixed output grid, event location).
pub fn dopri5<F, O, R, E>(
    mut f: F,
    t0: f64,
    x0: &[f64],
    t_end: f64,
    opts: &Options,
    mut observe: O,
) -> Result<Stats, IntegrateError<E>>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    O: FnMut(&DenseStep, &[f64]) -> R,
    R: Into<Flow>,
{
    use dopri5_tableau::{A, B, B_HAT, C, D};
    check_run(opts, t0, x0, t_end, "dopri5 needs finite t0 ≤ t_end")
        .map_err(IntegrateError::InvalidInput)?;
    let n = x0.len();
    let mut stats = Stats::default();
    let mut x = x0.to_vec();
    let mut xnew = vec![0.0; n];
    let mut tmp = vec![0.0; n];
    let mut err = vec![0.0; n];
    let mut k: [Vec<f64>; 7] = std::array::from_fn(|_| vec![0.0; n]);
    let mut dense = DenseStep::new(DenseKind::Dopri5, t0, n);
    call(&mut f, t0, &x, &mut k[0], &mut stats)?;
    if t_end == t0 {
        return Ok(stats);
    }
    let mut h = match opts.first_step {
        Some(h) if h > 0.0 => h,
        _ => initial_step(
            &mut f,
            t0,
            &x,
            &k[0],
            t_end - t0,
            opts,
            &mut stats,
            &mut tmp,
            &mut xnew,
        )?,
    }
    .min(opts.max_step)
    .min(t_end - t0);
    // Hairer's DOPRI5 defaults: β = 0.04, step ratio in [0.2, 10].
    let mut ctl = StepControl::new(0.2 - 0.04 * 0.75, 0.04, 0.2, 10.0);
    let mut t = t0;
    // A trial stage whose rhs failed (a non-finite value past a stiff
    // step, say) rejects the step; it is the run's error only when the
    // step size cannot shrink further.
    let mut stage_error: Option<IntegrateError<E>> = None;
    'steps: loop {
        if stats.accepted + stats.rejected >= opts.max_steps {
            return Err(IntegrateError::TooManySteps {
                t,
                steps: opts.max_steps,
            });
        }
        if 0.1 * h.abs() <= t.abs() * f64::EPSILON {
            return Err(stage_error
                .take()
                .unwrap_or(IntegrateError::StepSizeUnderflow { t, h }));
        }
        let last = t + 1.01 * h >= t_end;
        if last {
            h = t_end - t;
        }
        for s in 1..7 {
            for j in 0..n {
                let mut acc = 0.0;
                for (r, kr) in k.iter().take(s).enumerate() {
                    acc += A[s][r] * kr[j];
                }
                tmp[j] = x[j] + h * acc;
            }
            let (_, rest) = k.split_at_mut(s);
            if let Err(e) = call(&mut f, t + C[s] * h, &tmp, &mut rest[0], &mut stats) {
                stage_error = Some(e);
                h = ctl.failed(h);
                stats.rejected += 1;
                continue 'steps;
            }
        }
        // The last stage's argument is the fifth-order solution (FSAL).
        xnew.copy_from_slice(&tmp);
        for j in 0..n {
            let mut acc = 0.0;
            for r in 0..7 {
                acc += (B[r] - B_HAT[r]) * k[r][j];
            }
            err[j] = h * acc;
        }
        let e = error_norm(&err, &x, &xnew, opts);
        if !e.is_finite() {
            h = ctl.failed(h);
            stats.rejected += 1;
            continue;
        }
        let hnew = match ctl.decide(e, h) {
            Ok(hnew) => hnew,
            Err(retry) => {
                stats.rejected += 1;
                h = retry;
                continue;
            }
        };
        stats.accepted += 1;
        stage_error = None;
        // Dense output from the accepted step.
        for j in 0..n {
            let ydiff = xnew[j] - x[j];
            let bspl = h * k[0][j] - ydiff;
            dense.r[0][j] = x[j];
            dense.r[1][j] = ydiff;
            dense.r[2][j] = bspl;
            dense.r[3][j] = ydiff - h * k[6][j] - bspl;
            let mut acc = 0.0;
            for r in 0..7 {
                acc += D[r] * k[r][j];
            }
            dense.r[4][j] = h * acc;
        }
        dense.t0 = t;
        dense.h = h;
        t = if last { t_end } else { t + h };
        x.copy_from_slice(&xnew);
        let (first, rest) = k.split_at_mut(1);
        first[0].copy_from_slice(&rest[5]);
        if observe(&dense, &x).into() == Flow::Stop || last {
            return Ok(stats);
        }
        h = hnew.min(opts.max_step);
    }
}

pub mod dop853_tableau;

/// Adaptive Dormand–Prince 8(5,3) (Hairer's DOP853): 12 stages per step, an
/// error estimate combining the 5th- and 3rd-order embedded solutions, PI
/// step control, and a 7th-order dense output (3 more stages per accepted
/// step). The method of choice at tight tolerances.
pub fn dop853<F, O, R, E>(
    f: F,
    t0: f64,
    x0: &[f64],
    t_end: f64,
    opts: &Options,
    observe: O,
) -> Result<Stats, IntegrateError<E>>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    O: FnMut(&DenseStep, &[f64]) -> R,
    R: Into<Flow>,
{
    dop853_with::<Vec<f64>, F, O, R, E>(f, t0, x0, t_end, opts, observe)
}

/// [`dop853`] for a state size known at compile time: the stage loops run
/// over `[f64; N]` and unroll, which matters for small models where the
/// integrator's arithmetic is comparable to the rhs.
pub fn dop853_fixed<const N: usize, F, O, R, E>(
    f: F,
    t0: f64,
    x0: &[f64; N],
    t_end: f64,
    opts: &Options,
    observe: O,
) -> Result<Stats, IntegrateError<E>>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    O: FnMut(&DenseStep, &[f64]) -> R,
    R: Into<Flow>,
{
    dop853_with::<[f64; N], F, O, R, E>(f, t0, x0, t_end, opts, observe)
}

fn dop853_with<V: State, F, O, R, E>(
    mut f: F,
    t0: f64,
    x0: &[f64],
    t_end: f64,
    opts: &Options,
    mut observe: O,
) -> Result<Stats, IntegrateError<E>>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    O: FnMut(&DenseStep, &[f64]) -> R,
    R: Into<Flow>,
{
    use dop853_tableau::{A, B, C, D, E3, E5};
    check_run(opts, t0, x0, t_end, "dop853 needs finite t0 ≤ t_end")
        .map_err(IntegrateError::InvalidInput)?;
    let n = x0.len();
    let mut stats = Stats::default();
    let mut x = V::zeros(n);
    x.as_mut().copy_from_slice(x0);
    let mut xnew = V::zeros(n);
    let mut tmp = V::zeros(n);
    // 12 stages, the derivative at the new point (13th), 3 dense-output stages.
    let mut k: Vec<V> = (0..16).map(|_| V::zeros(n)).collect();
    let mut dense = DenseStep::new(DenseKind::Dop853, t0, n);
    call(&mut f, t0, x.as_ref(), k[0].as_mut(), &mut stats)?;
    if t_end == t0 {
        return Ok(stats);
    }
    let mut h = match opts.first_step {
        Some(h) if h > 0.0 => h,
        _ => initial_step(
            &mut f,
            t0,
            x.as_ref(),
            k[0].clone().as_ref(),
            t_end - t0,
            opts,
            &mut stats,
            tmp.as_mut(),
            xnew.as_mut(),
        )?,
    }
    .min(opts.max_step)
    .min(t_end - t0);
    // Hairer's DOP853 step ratio bounds [0.333, 6], with β = 0.04 for PI control.
    let mut ctl = StepControl::new(1.0 / 8.0 - 0.04 * 0.2, 0.04, 0.333, 6.0);
    let mut t = t0;
    // The tableau's nonzero entries, once: most of A, B and D are zeros.
    let nonzero = |row: &[f64]| -> Vec<(usize, f64)> {
        row.iter()
            .enumerate()
            .filter(|(_, a)| **a != 0.0)
            .map(|(r, a)| (r, *a))
            .collect()
    };
    let a_rows: Vec<Vec<(usize, f64)>> = A.iter().map(|r| nonzero(r)).collect();
    let d_rows: Vec<Vec<(usize, f64)>> = D.iter().map(|r| nonzero(r)).collect();
    let atol: Vec<f64> = (0..n).map(|j| opts.atol(j)).collect();
    // x + h Σ a_sr k_r, as Hairer writes it: one rounding of h per component.
    let stage = |s: usize, k: &[V], x: &V, h: f64, tmp: &mut V| {
        combine(tmp.as_mut(), x.as_ref(), h, &a_rows[s], k);
    };
    // A trial stage whose rhs failed (a non-finite value past a stiff
    // step, say) rejects the step; it is the run's error only when the
    // step size cannot shrink further.
    let mut stage_error: Option<IntegrateError<E>> = None;
    'steps: loop {
        if stats.accepted + stats.rejected >= opts.max_steps {
            return Err(IntegrateError::TooManySteps {
                t,
                steps: opts.max_steps,
            });
        }
        if 0.1 * h.abs() <= t.abs() * f64::EPSILON {
            return Err(stage_error
                .take()
                .unwrap_or(IntegrateError::StepSizeUnderflow { t, h }));
        }
        let last = t + 1.01 * h >= t_end;
        if last {
            h = t_end - t;
        }
        // Stages 1..11 with the tableau's rows as constants, so that each
        // sum is unrolled over its nonzero coefficients only.
        macro_rules! stages {
            ($($s:literal)*) => {$(
                {
                    let ks: &[V; 16] = k.as_slice().try_into().expect("16 stages");
                    stage_const::<V, $s>(tmp.as_mut(), x.as_ref(), h, ks);
                }
                if let Err(e) = call(&mut f, t + C[$s] * h, tmp.as_ref(), k[$s].as_mut(), &mut stats) {
                    stage_error = Some(e);
                    h = ctl.failed(h);
                    stats.rejected += 1;
                    continue 'steps;
                }
            )*};
        }
        stages!(1 2 3 4 5 6 7 8 9 10 11);
        {
            let ks: &[V; 16] = k.as_slice().try_into().expect("16 stages");
            combine_const::<V, 12>(xnew.as_mut(), x.as_ref(), h, &B, ks);
        }
        if let Err(e) = call(&mut f, t + h, xnew.as_ref(), k[12].as_mut(), &mut stats) {
            stage_error = Some(e);
            h = ctl.failed(h);
            stats.rejected += 1;
            continue 'steps;
        }
        // err = |h| · ‖e5‖² / sqrt(n (‖e5‖² + 0.01 ‖e3‖²)), in the scaled norm.
        let (mut e5, mut e3) = (0.0, 0.0);
        let ks: &[V; 16] = k.as_slice().try_into().expect("16 stages");
        for j in 0..n {
            let sk = atol[j] + opts.rtol * x[j].abs().max(xnew[j].abs());
            let (a5, a3) = (dot_const(&E5, ks, j), dot_const(&E3, ks, j));
            let inv = 1.0 / sk;
            let (s5, s3) = (a5 * inv, a3 * inv);
            e5 += s5 * s5;
            e3 += s3 * s3;
        }
        let denom = e5 + 0.01 * e3;
        let e = if denom > 0.0 {
            h.abs() * e5 / (denom * n.max(1) as f64).sqrt()
        } else {
            0.0
        };
        if !e.is_finite() {
            h = ctl.failed(h);
            stats.rejected += 1;
            continue;
        }
        let hnew = match ctl.decide(e, h) {
            Ok(hnew) => hnew,
            Err(retry) => {
                stats.rejected += 1;
                h = retry;
                continue;
            }
        };
        stats.accepted += 1;
        stage_error = None;
        // The three extra stages and the 7th-order interpolant, or the
        // cubic Hermite one (F₄.. zero) when dense output is off.
        if opts.dense_output {
            for s in 13..16 {
                stage(s, &k, &x, h, &mut tmp);
                call(
                    &mut f,
                    t + C[s] * h,
                    tmp.as_ref(),
                    k[s].as_mut(),
                    &mut stats,
                )?;
            }
        }
        for j in 0..n {
            let dy = xnew[j] - x[j];
            dense.r[0][j] = x[j];
            dense.r[1][j] = dy;
            dense.r[2][j] = h * k[0][j] - dy;
            dense.r[3][j] = 2.0 * dy - h * (k[12][j] + k[0][j]);
            // Without dense output the higher rows stay zero from the start.
            if opts.dense_output {
                for (m, drow) in d_rows.iter().enumerate() {
                    dense.r[4 + m][j] = h * drow.iter().map(|&(r, c)| c * k[r][j]).sum::<f64>();
                }
            }
        }
        dense.t0 = t;
        dense.h = h;
        t = if last { t_end } else { t + h };
        x.as_mut().copy_from_slice(xnew.as_ref());
        let (first, rest) = k.split_at_mut(1);
        first[0].as_mut().copy_from_slice(rest[11].as_ref());
        if observe(&dense, x.as_ref()).into() == Flow::Stop || last {
            return Ok(stats);
        }
        h = hnew.min(opts.max_step);
    }
}

/// Σ_r c_r k_r[j] over a constant row `c` of 13 (unrolled, zeros dropped).
#[inline(always)]
fn dot_const<V: State>(c: &[f64; 13], k: &[V; 16], j: usize) -> f64 {
    let mut acc = 0.0;
    for r in 0..13 {
        if c[r] != 0.0 {
            acc += c[r] * k[r][j];
        }
    }
    acc
}

/// out = x + h Σ_r A[S][r] k_r for DOP853 stage `S`.
#[inline(always)]
fn stage_const<V: State, const S: usize>(out: &mut [f64], x: &[f64], h: f64, k: &[V; 16]) {
    combine_const::<V, S>(out, x, h, &dop853_tableau::A[S], k);
}

/// out = x + h Σ_{r<R} c_r k_r with `c` a constant row: the loop over r
/// has a constant trip count and constant coefficients, so the compiler
/// unrolls it and drops the zeros.
#[inline(always)]
fn combine_const<V: State, const R: usize>(
    out: &mut [f64],
    x: &[f64],
    h: f64,
    c: &[f64],
    k: &[V; 16],
) {
    out.fill(0.0);
    for r in 0..R {
        let cr = c[r];
        if cr != 0.0 {
            for (o, kr) in out.iter_mut().zip(k[r].as_ref()) {
                *o += cr * kr;
            }
        }
    }
    for (o, xj) in out.iter_mut().zip(x) {
        *o = xj + h * *o;
    }
}

/// out = x + h Σ c_r k_r over the nonzero coefficients, as Hairer writes
/// it; the sum runs over whole vectors so that it vectorizes.
#[inline(always)]
fn combine<V: State>(out: &mut [f64], x: &[f64], h: f64, coefs: &[(usize, f64)], k: &[V]) {
    out.fill(0.0);
    for &(r, c) in coefs {
        for (o, kr) in out.iter_mut().zip(k[r].as_ref()) {
            *o += c * kr;
        }
    }
    for (o, xj) in out.iter_mut().zip(x) {
        *o = xj + h * *o;
    }
}

/// Hairer's starting step: from the sizes of x, f and an estimate of ẍ.
#[allow(clippy::too_many_arguments)]
fn initial_step<F, E>(
    f: &mut F,
    t0: f64,
    x0: &[f64],
    f0: &[f64],
    span: f64,
    o: &Options,
    stats: &mut Stats,
    x1: &mut [f64],
    f1: &mut [f64],
) -> Result<f64, IntegrateError<E>>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
{
    let n = x0.len().max(1) as f64;
    let norm = |v: &[f64]| -> f64 {
        (v.iter()
            .zip(x0)
            .enumerate()
            .map(|(j, (a, x))| (a / (o.atol(j) + o.rtol * x.abs())).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    };
    let (d0, d1) = (norm(x0), norm(f0));
    let h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    }
    .min(span);
    for j in 0..x0.len() {
        x1[j] = x0[j] + h0 * f0[j];
    }
    let xcopy = x1.to_vec();
    call(f, t0 + h0, &xcopy, f1, stats)?;
    let diff: Vec<f64> = f1.iter().zip(f0).map(|(a, b)| a - b).collect();
    let d2 = norm(&diff) / h0;
    let h1 = if d1.max(d2) <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / d1.max(d2)).powf(0.2)
    };
    Ok((100.0 * h0).min(h1).min(span))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dopri5_tableau_is_consistent() {
        use dopri5_tableau::*;
        for s in 0..7 {
            let row: f64 = A[s].iter().sum();
            assert!((row - C[s]).abs() < 1e-15, "row {s}");
        }
        assert!((B.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!((B_HAT.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        // Order conditions up to 5 for B, up to 4 for B_HAT (the bushy trees).
        for q in 1..=5 {
            let s: f64 = (0..7).map(|i| B[i] * C[i].powi(q - 1)).sum();
            assert!((s - 1.0 / q as f64).abs() < 1e-14, "B, Σ b c^{}", q - 1);
        }
        for q in 1..=4 {
            let s: f64 = (0..7).map(|i| B_HAT[i] * C[i].powi(q - 1)).sum();
            assert!((s - 1.0 / q as f64).abs() < 1e-14, "B_HAT, Σ b c^{}", q - 1);
        }
        // Σ b_i a_ij c_j = 1/6 (a non-bushy third-order condition).
        let s: f64 = (0..7)
            .map(|i| B[i] * (0..6).map(|j| A[i][j] * C[j]).sum::<f64>())
            .sum();
        assert!((s - 1.0 / 6.0).abs() < 1e-14);
    }

    /// The rhs error of the tests.
    #[derive(Debug, PartialEq)]
    struct Singular;

    fn oscillator(_t: f64, x: &[f64], d: &mut [f64]) -> Result<(), Singular> {
        d[0] = x[1];
        d[1] = -x[0];
        Ok(())
    }

    #[test]
    fn rk4_converges_with_order_four() {
        let err = |h: f64| {
            let mut last = vec![0.0; 2];
            rk4(oscillator, 0.0, &[1.0, 0.0], 2.0, h, |_, x| {
                last = x.to_vec()
            })
            .unwrap();
            (last[0] - 2.0f64.cos()).abs()
        };
        let order = (err(0.02) / err(0.01)).log2();
        assert!((order - 4.0).abs() < 0.1, "order {order}");
    }

    /// |x(t_end) − cos(t_end)| with fixed steps h: tolerances so loose
    /// that every step is accepted, so the error shows the method's order.
    fn fixed_step_error(dop853_method: bool, h: f64, t_end: f64) -> f64 {
        let o = Options {
            rtol: 1e3,
            atol: 1e3,
            first_step: Some(h),
            max_step: h,
            ..Options::default()
        };
        let mut last = vec![0.0; 2];
        let keep = |_: &DenseStep, x: &[f64]| last = x.to_vec();
        if dop853_method {
            dop853(oscillator, 0.0, &[1.0, 0.0], t_end, &o, keep).unwrap();
        } else {
            dopri5(oscillator, 0.0, &[1.0, 0.0], t_end, &o, keep).unwrap();
        }
        (last[0] - t_end.cos()).abs()
    }

    #[test]
    fn dopri5_converges_with_order_five() {
        let order =
            (fixed_step_error(false, 0.04, 2.0) / fixed_step_error(false, 0.02, 2.0)).log2();
        assert!((order - 5.0).abs() < 0.2, "order {order}");
    }

    #[test]
    fn dopri5_meets_its_tolerance_and_dense_output_interpolates() {
        let o = Options {
            rtol: 1e-10,
            atol: 1e-12,
            ..Options::default()
        };
        let mut worst: f64 = 0.0;
        let mut buf = [0.0; 2];
        let stats = dopri5(oscillator, 0.0, &[1.0, 0.0], 10.0, &o, |d, _| {
            for k in 0..=4 {
                let t = d.t0 + d.h * k as f64 / 4.0;
                d.eval(t, &mut buf);
                worst = worst.max((buf[0] - t.cos()).abs());
            }
        })
        .unwrap();
        assert!(worst < 1e-8, "dense output error {worst}");
        assert!(
            stats.accepted > 10
                && stats.rhs_evaluations == 6 * (stats.accepted + stats.rejected) + 2
        );
    }

    #[test]
    fn a_failing_rhs_stops_with_its_time_and_state() {
        let r = dopri5(
            |t, _x: &[f64], d: &mut [f64]| {
                d[0] = 1.0;
                if t > 0.5 { Err(Singular) } else { Ok(()) }
            },
            0.0,
            &[0.0],
            1.0,
            &Options::default(),
            |_, _| {},
        );
        match r {
            Err(IntegrateError::Rhs { t, error, .. }) => {
                assert!(t > 0.5);
                assert_eq!(error, Singular);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn dop853_tableau_is_consistent() {
        use dop853_tableau::*;
        for s in 0..16 {
            let row: f64 = A[s].iter().sum();
            assert!((row - C[s]).abs() < 1e-13, "row {s}: {row} vs {}", C[s]);
        }
        for q in 1..=8 {
            let sum: f64 = (0..12).map(|i| B[i] * C[i].powi(q - 1)).sum();
            assert!((sum - 1.0 / q as f64).abs() < 1e-13, "Σ b c^{}", q - 1);
        }
    }

    #[test]
    fn dop853_converges_with_order_eight() {
        let order = (fixed_step_error(true, 0.4, 4.0) / fixed_step_error(true, 0.2, 4.0)).log2();
        assert!((order - 8.0).abs() < 0.5, "order {order}");
    }

    #[test]
    fn fixed_and_dynamic_sizes_take_the_same_steps() {
        let o = Options {
            rtol: 1e-9,
            atol: 1e-9,
            ..Options::default()
        };
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let sa = dop853(oscillator, 0.0, &[1.0, 0.0], 5.0, &o, |d, x| {
            a.push((d.t1(), x.to_vec()))
        })
        .unwrap();
        let sb = dop853_fixed(oscillator, 0.0, &[1.0, 0.0], 5.0, &o, |d, x| {
            b.push((d.t1(), x.to_vec()))
        })
        .unwrap();
        assert_eq!(sa, sb);
        assert_eq!(a, b);
    }

    #[test]
    fn dop853_dense_output_is_accurate() {
        let o = Options {
            rtol: 1e-12,
            atol: 1e-12,
            ..Options::default()
        };
        let mut worst: f64 = 0.0;
        let mut buf = [0.0; 2];
        dop853(oscillator, 0.0, &[1.0, 0.0], 10.0, &o, |d, _| {
            for k in 0..=8 {
                let t = d.t0 + d.h * k as f64 / 8.0;
                d.eval(t, &mut buf);
                worst = worst
                    .max((buf[0] - t.cos()).abs())
                    .max((buf[1] + t.sin()).abs());
            }
        })
        .unwrap();
        assert!(worst < 1e-10, "dense output error {worst}");
    }

    #[test]
    fn an_event_is_located_to_1e_12_and_can_stop_the_run() {
        // x = cos t crosses zero first at π/2.
        let o = Options {
            rtol: 1e-12,
            atol: 1e-12,
            ..Options::default()
        };
        let mut found = None;
        let mut buf = [0.0; 2];
        let mut last_t = 0.0;
        dop853(oscillator, 0.0, &[1.0, 0.0], 10.0, &o, |d, _| {
            last_t = d.t1();
            match d.locate_sign_change(&mut buf, 1e-13, |_, x| x[0]) {
                Some(t) => {
                    found = Some(t);
                    Flow::Stop
                }
                None => Flow::Continue,
            }
        })
        .unwrap();
        let t = found.expect("an event");
        assert!((t - std::f64::consts::FRAC_PI_2).abs() < 1e-12, "{t}");
        assert!(last_t < 3.0, "the run stopped at the event's step");
    }

    #[test]
    fn per_component_tolerances_are_used_and_checked() {
        let loose = Options {
            rtol: 1e-13,
            atol: 1e-6,
            ..Options::default()
        };
        let mixed = Options {
            atol_each: Some(vec![1e-12, 1e-6]),
            ..loose.clone()
        };
        let steps = |o: &Options| {
            dop853(oscillator, 0.0, &[1.0, 0.0], 10.0, o, |_, _| {})
                .unwrap()
                .accepted
        };
        assert!(steps(&mixed) > steps(&loose));
        let wrong = Options {
            atol_each: Some(vec![1e-9]),
            ..loose
        };
        assert!(matches!(
            dopri5(oscillator, 0.0, &[1.0, 0.0], 1.0, &wrong, |_, _| {}),
            Err(IntegrateError::InvalidInput(_))
        ));
    }

    #[test]
    fn too_many_steps_is_an_error() {
        let o = Options {
            max_steps: 3,
            rtol: 1e-12,
            atol: 1e-12,
            ..Options::default()
        };
        let r = dopri5(oscillator, 0.0, &[1.0, 0.0], 100.0, &o, |_, _| {});
        assert!(
            matches!(r, Err(IntegrateError::TooManySteps { .. })),
            "{r:?}"
        );
    }
}
