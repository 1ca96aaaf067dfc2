//! Dense output between accepted steps, and locating events in it.

/// The state between two accepted steps, as Hairer's dense output: a
/// polynomial in θ = (t − t₀)/h accurate to the method's order (4 for
/// Dormand–Prince 5(4), 7 for DOP853).
#[derive(Clone, Debug)]
pub struct DenseStep {
    pub t0: f64,
    pub h: f64,
    pub(crate) kind: DenseKind,
    /// Dopri5: Hairer's rcont1..5. Dop853: the state at t0, then F₁..F₇.
    pub(crate) r: Vec<Vec<f64>>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum DenseKind {
    Dopri5,
    Dop853,
}

impl DenseStep {
    pub(crate) fn new(kind: DenseKind, t0: f64, n: usize) -> DenseStep {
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
