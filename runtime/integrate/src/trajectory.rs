//! A trajectory sampled on a fixed output grid from the integrators' dense
//! output, with CSV writing and the relative energy drift.

use std::io::Write;

use crate::{DenseStep, Flow};

/// States at t = 0, Δt, 2Δt, …, t_end (the last point exactly t_end).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    pub t: Vec<f64>,
    pub x: Vec<Vec<f64>>,
    dt: f64,
    t_end: f64,
    n_points: usize,
}

impl Trajectory {
    /// An empty trajectory for the grid from `t0 = 0` to `t_end` by `dt`,
    /// holding `x0` as its first point. Room for every point is reserved
    /// now, so sampling during the run does not reallocate.
    ///
    /// A grid too fine to count in a `usize` (`t_end / dt` of 1e600) is
    /// clamped rather than overflowing; callers that write it out should
    /// bound [`Trajectory::points`] first, as `sinew simulate` does.
    pub fn new(x0: &[f64], dt: f64, t_end: f64) -> Trajectory {
        let n_points = Self::points(dt, t_end);
        // Reserve what is sure to be used soon, not a grid of 1e13 points.
        let reserve = n_points.min(1 << 16);
        let mut x = Vec::with_capacity(reserve);
        x.push(x0.to_vec());
        let mut t = Vec::with_capacity(reserve);
        t.push(0.0);
        Trajectory {
            t,
            x,
            dt,
            t_end,
            n_points,
        }
    }

    /// The number of grid points from 0 to `t_end` by `dt` (at least one;
    /// clamped to `usize::MAX / 2` for grids that do not fit).
    pub fn points(dt: f64, t_end: f64) -> usize {
        if dt.is_nan() || dt <= 0.0 {
            return 1;
        }
        let k = (t_end / dt).round();
        if k.is_finite() && k >= 0.0 && k < (usize::MAX / 2) as f64 {
            k as usize + 1
        } else if k.is_finite() && k < 0.0 {
            1
        } else {
            usize::MAX / 2
        }
    }

    fn grid(&self, k: usize) -> f64 {
        if k + 1 == self.n_points {
            self.t_end
        } else {
            k as f64 * self.dt
        }
    }

    /// Records the grid points inside an accepted step; use it as (or in)
    /// an integrator's observer.
    pub fn sample(&mut self, step: &DenseStep) -> Flow {
        self.sample_until(step, step.t1())
    }

    /// Records the grid points of a step up to `t_stop` (an event inside
    /// the step, after which the run restarts).
    pub fn sample_until(&mut self, step: &DenseStep, t_stop: f64) -> Flow {
        let n = self.x[0].len();
        while self.t.len() < self.n_points {
            let tk = self.grid(self.t.len());
            if tk > t_stop + 1e-12 * self.t_end.abs().max(1.0) {
                break;
            }
            let mut v = vec![0.0; n];
            step.eval(tk, &mut v);
            self.t.push(tk);
            self.x.push(v);
        }
        Flow::Continue
    }

    /// Records the grid points in (t0, t1] by linear interpolation between
    /// two states (for methods without a dense output).
    pub fn sample_linear(&mut self, t0: f64, x0: &[f64], t1: f64, x1: &[f64]) {
        while self.t.len() < self.n_points {
            let tk = self.grid(self.t.len());
            if tk > t1 + 1e-12 * self.t_end.abs().max(1.0) {
                break;
            }
            let w = if t1 > t0 {
                ((tk - t0) / (t1 - t0)).clamp(0.0, 1.0)
            } else {
                1.0
            };
            let v: Vec<f64> = x0.iter().zip(x1).map(|(a, b)| a + w * (b - a)).collect();
            self.t.push(tk);
            self.x.push(v);
        }
    }

    /// Records a state at time `t` when it is on the grid (for fixed-step
    /// methods whose steps divide the output interval).
    pub fn record(&mut self, t: f64, x: &[f64]) {
        if self.t.len() < self.n_points
            && (t - self.grid(self.t.len())).abs() <= 1e-9 * self.dt.max(f64::MIN_POSITIVE)
        {
            self.t.push(self.grid(self.t.len()));
            self.x.push(x.to_vec());
        }
    }

    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Writes a CSV: a header `t,<names…>,<extra names…>`, then one line
    /// per point with the state and `extra(k)`'s values, full precision.
    pub fn write_csv<W: Write>(
        &self,
        mut w: W,
        names: &[&str],
        extra_names: &[&str],
        mut extra: impl FnMut(usize) -> Vec<f64>,
    ) -> std::io::Result<()> {
        let mut header = vec!["t"];
        header.extend_from_slice(names);
        header.extend_from_slice(extra_names);
        writeln!(w, "{}", header.join(","))?;
        for (k, (t, x)) in self.t.iter().zip(&self.x).enumerate() {
            let mut line = format!("{t:?}");
            for v in x.iter().chain(&extra(k)) {
                line.push(',');
                line.push_str(&format!("{v:?}"));
            }
            writeln!(w, "{line}")?;
        }
        Ok(())
    }
}

/// max |E − E₀| / |E₀| over a series of energies.
pub fn energy_drift(energies: &[f64]) -> f64 {
    let Some(&e0) = energies.first() else {
        return 0.0;
    };
    // Relative to the initial energy, or to the largest one when the run
    // starts at zero energy (a model driven from rest).
    let scale = if e0 != 0.0 {
        e0.abs()
    } else {
        energies.iter().fold(0.0f64, |m, e| m.max(e.abs()))
    };
    if scale == 0.0 || !scale.is_finite() {
        return 0.0;
    }
    energies
        .iter()
        .map(|e| (e - e0).abs() / scale)
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Options, dop853};

    #[test]
    fn samples_the_grid_from_the_dense_output() {
        let mut tr = Trajectory::new(&[1.0, 0.0], 0.25, 2.0);
        dop853(
            |_t, x: &[f64], d: &mut [f64]| {
                d[0] = x[1];
                d[1] = -x[0];
                Ok::<(), ()>(())
            },
            0.0,
            &[1.0, 0.0],
            2.0,
            &Options {
                rtol: 1e-12,
                atol: 1e-12,
                ..Options::default()
            },
            |s, _| tr.sample(s),
        )
        .unwrap();
        assert_eq!(tr.len(), 9);
        assert_eq!(tr.t[8], 2.0);
        for (t, x) in tr.t.iter().zip(&tr.x) {
            assert!((x[0] - t.cos()).abs() < 1e-11);
        }
        let mut out = Vec::new();
        tr.write_csv(&mut out, &["x", "v"], &["e"], |k| {
            vec![tr.x[k][0].powi(2) + tr.x[k][1].powi(2)]
        })
        .unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.starts_with("t,x,v,e\n0.0,1.0,0.0,1.0\n"), "{text}");
        assert_eq!(text.lines().count(), 10);
    }

    #[test]
    fn drift_is_relative_to_the_first_energy() {
        assert!((energy_drift(&[2.0, 2.0, 2.2, 1.9]) - 0.1).abs() < 1e-15);
        assert_eq!(energy_drift(&[]), 0.0);
    }
}
