//! The fixed output grid sampled from the integrators' dense output, the
//! sinks its samples go to (kept in memory by [`Trajectory`], or streamed by
//! the caller through [`Samples`]), CSV writing and the relative energy
//! drift, computed as the samples pass ([`Drift`]).

use std::io::Write;

use crate::{DenseStep, Flow};

/// Where grid samples go. A sink that cannot take one (a full disk, an
/// output that is not finite) returns [`Flow::Stop`] and keeps its reason;
/// the grid then stops sampling and the observer stops the run.
pub trait Samples {
    fn push(&mut self, t: f64, x: &[f64]) -> Flow;
}

/// The output grid t = 0, Δt, 2Δt, …, t_end (the last point exactly t_end),
/// and how far it has been sampled. It holds one state buffer and nothing
/// per sample, so a run of any length samples in bounded memory.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Grid {
    dt: f64,
    t_end: f64,
    n_points: usize,
    taken: usize,
    buf: Vec<f64>,
    stopped: bool,
}

impl Grid {
    /// The grid from 0 to `t_end` by `dt`, for states of `n` components.
    ///
    /// A grid too fine to count in a `usize` (`t_end / dt` of 1e600) is
    /// clamped rather than overflowing; callers that write it out should
    /// bound [`Grid::points`] first, as `sinew simulate` does.
    pub fn new(n: usize, dt: f64, t_end: f64) -> Grid {
        Grid {
            dt,
            t_end,
            n_points: Self::points(dt, t_end),
            taken: 0,
            buf: vec![0.0; n],
            stopped: false,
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

    /// How many grid points have gone to the sink.
    pub fn taken(&self) -> usize {
        self.taken
    }

    /// Whether every grid point has been taken.
    pub fn is_complete(&self) -> bool {
        self.taken >= self.n_points
    }

    fn at(&self, k: usize) -> f64 {
        if k + 1 == self.n_points {
            self.t_end
        } else {
            k as f64 * self.dt
        }
    }

    fn slack(&self) -> f64 {
        1e-12 * self.t_end.abs().max(1.0)
    }

    fn give(&mut self, t: f64, sink: &mut impl Samples) -> Flow {
        self.taken += 1;
        if let Flow::Stop = sink.push(t, &self.buf) {
            self.stopped = true;
            return Flow::Stop;
        }
        Flow::Continue
    }

    /// The first point, the initial state at t = 0.
    pub fn start(&mut self, x0: &[f64], sink: &mut impl Samples) -> Flow {
        if self.taken > 0 || self.stopped {
            return self.flow();
        }
        self.buf.copy_from_slice(x0);
        self.give(0.0, sink)
    }

    fn flow(&self) -> Flow {
        if self.stopped {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }

    /// Sends the grid points inside an accepted step; use it as (or in) an
    /// integrator's observer.
    pub fn sample(&mut self, step: &DenseStep, sink: &mut impl Samples) -> Flow {
        self.sample_until(step, step.t1(), sink)
    }

    /// Sends the grid points of a step up to `t_stop` (an event inside the
    /// step, after which the run restarts).
    pub fn sample_until(&mut self, step: &DenseStep, t_stop: f64, sink: &mut impl Samples) -> Flow {
        while !self.stopped && !self.is_complete() {
            let tk = self.at(self.taken);
            if tk > t_stop + self.slack() {
                break;
            }
            step.eval(tk, &mut self.buf);
            self.give(tk, sink);
        }
        self.flow()
    }

    /// Sends the grid points in (t0, t1] by linear interpolation between
    /// two states (for methods without a dense output).
    pub fn sample_linear(
        &mut self,
        t0: f64,
        x0: &[f64],
        t1: f64,
        x1: &[f64],
        sink: &mut impl Samples,
    ) -> Flow {
        while !self.stopped && !self.is_complete() {
            let tk = self.at(self.taken);
            if tk > t1 + self.slack() {
                break;
            }
            let w = if t1 > t0 {
                ((tk - t0) / (t1 - t0)).clamp(0.0, 1.0)
            } else {
                1.0
            };
            for ((b, a), c) in self.buf.iter_mut().zip(x0).zip(x1) {
                *b = a + w * (c - a);
            }
            self.give(tk, sink);
        }
        self.flow()
    }

    /// Sends a state at time `t` when it is on the grid (for fixed-step
    /// methods whose steps divide the output interval).
    pub fn record(&mut self, t: f64, x: &[f64], sink: &mut impl Samples) -> Flow {
        if !self.stopped
            && !self.is_complete()
            && (t - self.at(self.taken)).abs() <= 1e-9 * self.dt.max(f64::MIN_POSITIVE)
        {
            self.buf.copy_from_slice(x);
            let tk = self.at(self.taken);
            self.give(tk, sink);
        }
        self.flow()
    }
}

/// A sampled trajectory kept in memory: the grid's points, for runs whose
/// length the caller knows to be modest (stream long runs through
/// [`Samples`] instead).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    pub t: Vec<f64>,
    pub x: Vec<Vec<f64>>,
    grid: Grid,
}

struct Stored<'a>(&'a mut Vec<f64>, &'a mut Vec<Vec<f64>>);

impl Samples for Stored<'_> {
    fn push(&mut self, t: f64, x: &[f64]) -> Flow {
        self.0.push(t);
        self.1.push(x.to_vec());
        Flow::Continue
    }
}

impl Trajectory {
    /// An empty trajectory for the grid from `t0 = 0` to `t_end` by `dt`,
    /// holding `x0` as its first point.
    pub fn new(x0: &[f64], dt: f64, t_end: f64) -> Trajectory {
        let mut tr = Trajectory {
            t: Vec::new(),
            x: Vec::new(),
            grid: Grid::new(x0.len(), dt, t_end),
        };
        tr.grid.start(x0, &mut Stored(&mut tr.t, &mut tr.x));
        tr
    }

    /// Records the grid points inside an accepted step.
    pub fn sample(&mut self, step: &DenseStep) -> Flow {
        self.grid
            .sample(step, &mut Stored(&mut self.t, &mut self.x))
    }

    /// Records the grid points of a step up to `t_stop`.
    pub fn sample_until(&mut self, step: &DenseStep, t_stop: f64) -> Flow {
        self.grid
            .sample_until(step, t_stop, &mut Stored(&mut self.t, &mut self.x))
    }

    /// Records the grid points in (t0, t1] by linear interpolation.
    pub fn sample_linear(&mut self, t0: f64, x0: &[f64], t1: f64, x1: &[f64]) {
        self.grid
            .sample_linear(t0, x0, t1, x1, &mut Stored(&mut self.t, &mut self.x));
    }

    /// Records a state at time `t` when it is on the grid.
    pub fn record(&mut self, t: f64, x: &[f64]) {
        self.grid
            .record(t, x, &mut Stored(&mut self.t, &mut self.x));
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
        write_csv_header(&mut w, names, extra_names)?;
        for (k, (t, x)) in self.t.iter().zip(&self.x).enumerate() {
            write_csv_row(&mut w, *t, x, &extra(k))?;
        }
        Ok(())
    }
}

/// The CSV header `t,<names…>,<extra names…>`.
pub fn write_csv_header<W: Write>(
    mut w: W,
    names: &[&str],
    extra_names: &[&str],
) -> std::io::Result<()> {
    let mut header = vec!["t"];
    header.extend_from_slice(names);
    header.extend_from_slice(extra_names);
    writeln!(w, "{}", header.join(","))
}

/// One CSV line: t, the state, then `extra`, each at full precision (the
/// shortest text that reads back to the same f64).
pub fn write_csv_row<W: Write>(mut w: W, t: f64, x: &[f64], extra: &[f64]) -> std::io::Result<()> {
    write!(w, "{t:?}")?;
    for v in x.iter().chain(extra) {
        write!(w, ",{v:?}")?;
    }
    writeln!(w)
}

/// The relative energy drift max |E − E₀| / |E₀|, accumulated one energy
/// at a time (relative to the largest |E| when the run starts at zero
/// energy, a model driven from rest).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Drift {
    e0: Option<f64>,
    max_change: f64,
    max_abs: f64,
}

impl Drift {
    pub fn push(&mut self, e: f64) {
        let e0 = *self.e0.get_or_insert(e);
        self.max_change = self.max_change.max((e - e0).abs());
        self.max_abs = self.max_abs.max(e.abs());
    }

    pub fn value(&self) -> f64 {
        let Some(e0) = self.e0 else {
            return 0.0;
        };
        let scale = if e0 != 0.0 { e0.abs() } else { self.max_abs };
        if scale == 0.0 || !scale.is_finite() {
            return 0.0;
        }
        self.max_change / scale
    }
}

/// max |E − E₀| / |E₀| over a series of energies.
pub fn energy_drift(energies: &[f64]) -> f64 {
    let mut d = Drift::default();
    for &e in energies {
        d.push(e);
    }
    d.value()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Options, dop853};

    /// x'' = −x as a first-order system.
    fn oscillator(_t: f64, x: &[f64], d: &mut [f64]) -> Result<(), ()> {
        d[0] = x[1];
        d[1] = -x[0];
        Ok(())
    }

    #[test]
    fn samples_the_grid_from_the_dense_output() {
        let mut tr = Trajectory::new(&[1.0, 0.0], 0.25, 2.0);
        dop853(
            oscillator,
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

    /// A sink that takes `limit` samples, then refuses.
    struct Counting {
        n: usize,
        limit: usize,
        last_t: f64,
    }

    impl Samples for Counting {
        fn push(&mut self, t: f64, _x: &[f64]) -> Flow {
            if self.n == self.limit {
                return Flow::Stop;
            }
            self.n += 1;
            self.last_t = t;
            Flow::Continue
        }
    }

    #[test]
    fn a_grid_streams_any_number_of_samples_and_stops_when_its_sink_does() {
        let run = |limit: usize| {
            let mut grid = Grid::new(2, 1e-4, 20.0);
            let mut sink = Counting {
                n: 0,
                limit,
                last_t: f64::NAN,
            };
            grid.start(&[1.0, 0.0], &mut sink);
            let mut steps = 0;
            dop853(
                oscillator,
                0.0,
                &[1.0, 0.0],
                20.0,
                &Options::default(),
                |s, _| {
                    steps += 1;
                    grid.sample(s, &mut sink)
                },
            )
            .unwrap();
            (sink.n, sink.last_t, grid.is_complete(), steps)
        };
        let (n, last, complete, all_steps) = run(usize::MAX);
        assert_eq!((n, last, complete), (200_001, 20.0, true));
        let (n, _, complete, steps) = run(1000);
        assert_eq!((n, complete), (1000, false));
        assert!(steps < all_steps / 10, "{steps} of {all_steps} steps");
    }

    #[test]
    fn drift_accumulates_as_the_series_does() {
        let mut d = Drift::default();
        assert_eq!(d.value(), 0.0);
        for e in [0.0, 1.0, -3.0, 2.0] {
            d.push(e);
        }
        assert_eq!(d.value(), 1.0);
        assert_eq!(energy_drift(&[0.0, 1.0, -3.0, 2.0]), 1.0);
    }

    #[test]
    fn drift_is_relative_to_the_first_energy() {
        assert!((energy_drift(&[2.0, 2.0, 2.2, 1.9]) - 0.1).abs() < 1e-15);
        assert_eq!(energy_drift(&[]), 0.0);
    }
}
