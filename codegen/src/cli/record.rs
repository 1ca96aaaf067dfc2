//! Where `sinew simulate`'s samples go as the run makes them: each grid
//! point's outputs and energy are evaluated at once and its CSV line is
//! written to a temporary file beside the final one (renamed into place
//! only when the run succeeds), the energy drift is accumulated, and a
//! thinned copy of at most [`KEPT`] points is kept for the plots. Memory is
//! bounded whatever the run's length.

use std::cell::RefCell;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use sinew_integrate::{self as integrate, Flow};

use super::backend::Functions;
use super::simulate::Inputs;

/// The most samples kept for the plots and the picture; a longer run keeps
/// every k-th, k doubling as the run grows, so the kept points stay evenly
/// spread over it.
pub(super) const KEPT: usize = 20_000;

/// The thinned samples the plots draw.
#[derive(Default)]
pub(super) struct Kept {
    pub t: Vec<f64>,
    pub x: Vec<Vec<f64>>,
    pub y: Vec<Vec<f64>>,
    pub energy: Vec<f64>,
    stride: usize,
    seen: usize,
    last: Option<(f64, Vec<f64>, Vec<f64>, f64)>,
}

impl Kept {
    fn push(&mut self, t: f64, x: &[f64], y: &[f64], e: f64) {
        let stride = self.stride.max(1);
        if self.seen % stride == 0 {
            self.t.push(t);
            self.x.push(x.to_vec());
            self.y.push(y.to_vec());
            self.energy.push(e);
            self.last = None;
            if self.t.len() >= KEPT {
                self.halve();
                // The newest may be among those dropped: keep it as the
                // last, so the plots still end at the run's last sample.
                if self.t.last() != Some(&t) {
                    self.last = Some((t, x.to_vec(), y.to_vec(), e));
                }
            }
        } else {
            self.last = Some((t, x.to_vec(), y.to_vec(), e));
        }
        self.seen += 1;
    }

    /// Every other kept point goes; the stride doubles.
    fn halve(&mut self) {
        fn every_other<T>(v: &mut Vec<T>) {
            let mut k = 0;
            v.retain(|_| {
                k += 1;
                k % 2 == 1
            });
        }
        every_other(&mut self.t);
        every_other(&mut self.x);
        every_other(&mut self.y);
        every_other(&mut self.energy);
        self.stride = self.stride.max(1) * 2;
    }

    /// Ends with the run's last sample, so the plots reach t_end.
    fn finish(&mut self) {
        if let Some((t, x, y, e)) = self.last.take() {
            self.t.push(t);
            self.x.push(x);
            self.y.push(y);
            self.energy.push(e);
        }
    }
}

/// The sink of a simulation's grid samples.
pub(super) struct Recorder<'a> {
    fns: &'a RefCell<Box<dyn Functions>>,
    c: &'a [f64],
    inputs: &'a Inputs,
    u: Vec<f64>,
    y: Vec<f64>,
    extra: Vec<f64>,
    csv: BufWriter<tempfile::NamedTempFile>,
    path: PathBuf,
    drift: integrate::Drift,
    pub kept: Kept,
    /// Why the last sample was refused; the run stops there.
    pub error: Option<String>,
}

impl<'a> Recorder<'a> {
    /// A recorder writing `path` (through a temporary file in its
    /// directory) with the header of these columns.
    pub(super) fn new(
        path: &Path,
        names: &[&str],
        extra_names: &[&str],
        fns: &'a RefCell<Box<dyn Functions>>,
        c: &'a [f64],
        inputs: &'a Inputs,
        ny: usize,
    ) -> Result<Recorder<'a>, String> {
        let dir = path.parent().unwrap_or(Path::new("."));
        let mut builder = tempfile::Builder::new();
        builder.prefix(".trajectory").suffix(".csv.tmp");
        // An ordinary file once renamed (the umask applies), not
        // tempfile's private 0600.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            builder.permissions(std::fs::Permissions::from_mode(0o666));
        }
        let tmp = builder
            .tempfile_in(dir)
            .map_err(|e| format!("{}: {e}", dir.display()))?;
        let mut csv = BufWriter::with_capacity(1 << 16, tmp);
        integrate::write_csv_header(&mut csv, names, extra_names)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Recorder {
            fns,
            c,
            inputs,
            u: vec![0.0; inputs.len()],
            y: vec![0.0; ny],
            extra: Vec::with_capacity(ny + 1),
            csv,
            path: path.to_path_buf(),
            drift: integrate::Drift::default(),
            kept: Kept::default(),
            error: None,
        })
    }

    fn record(&mut self, t: f64, x: &[f64]) -> Result<(), String> {
        self.inputs.at(t, &mut self.u);
        let e = {
            let mut fns = self.fns.borrow_mut();
            fns.outputs(x, &self.u, self.c, &mut self.y)
                .map_err(|_| format!("an output is not finite at t = {t}"))?;
            fns.energy(x, self.c)
                .map_err(|_| format!("the energy is not finite at t = {t}"))?
        };
        self.drift.push(e);
        self.extra.clear();
        self.extra.extend_from_slice(&self.y);
        self.extra.push(e);
        integrate::write_csv_row(&mut self.csv, t, x, &self.extra)
            .map_err(|e| format!("{}: {e}", self.path.display()))?;
        self.kept.push(t, x, &self.y, e);
        Ok(())
    }

    /// The relative energy drift over every sample so far.
    pub(super) fn drift(&self) -> f64 {
        self.drift.value()
    }

    /// Flushes the CSV and moves it into place; the kept samples are
    /// returned for the plots. Without this (an error, an interrupt) the
    /// temporary file is removed and nothing is left as if complete.
    pub(super) fn finish(mut self) -> Result<Kept, String> {
        let err = |e: std::io::Error| format!("{}: {e}", self.path.display());
        let tmp = self
            .csv
            .into_inner()
            .map_err(|e| format!("{}: {}", self.path.display(), e.error()))?;
        tmp.as_file().sync_all().map_err(err)?;
        tmp.persist(&self.path)
            .map_err(|e| format!("{}: {}", self.path.display(), e.error))?;
        self.kept.finish();
        Ok(self.kept)
    }
}

impl integrate::Samples for Recorder<'_> {
    fn push(&mut self, t: f64, x: &[f64]) -> Flow {
        if self.error.is_some() {
            return Flow::Stop;
        }
        match self.record(t, x) {
            Ok(()) => Flow::Continue,
            Err(e) => {
                self.error = Some(e);
                Flow::Stop
            }
        }
    }
}

static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

#[cfg(unix)]
extern "C" fn on_interrupt(sig: libc::c_int) {
    INTERRUPTED.store(true, std::sync::atomic::Ordering::Relaxed);
    // A second signal ends the process at once, as usual.
    // SAFETY: signal() is async-signal-safe.
    unsafe {
        libc::signal(sig, libc::SIG_DFL);
    }
}

/// From here on SIGINT and SIGTERM stop the run at its next step instead
/// of killing the process, so the temporary CSV is removed as for any
/// other failure and nothing half-written is left.
pub(super) fn catch_interrupts() {
    #[cfg(unix)]
    {
        let handler = on_interrupt as extern "C" fn(libc::c_int);
        // SAFETY: the handler only stores to an atomic and resets itself.
        unsafe {
            libc::signal(libc::SIGINT, handler as libc::sighandler_t);
            libc::signal(libc::SIGTERM, handler as libc::sighandler_t);
        }
    }
}

/// Whether SIGINT or SIGTERM arrived since [`catch_interrupts`].
pub(super) fn interrupted() -> bool {
    INTERRUPTED.load(std::sync::atomic::Ordering::Relaxed)
}

/// The bytes a CSV of `samples` lines of `columns` numbers may take (about
/// 24 characters a number at full precision), for refusing a run whose
/// output cannot fit before it starts.
pub(super) fn estimated_bytes(samples: f64, columns: usize) -> f64 {
    samples * (columns as f64 * 24.0 + 1.0)
}

/// The bytes free to an unprivileged writer on the file system that `dir`
/// is (or will be, once created) on: that of its nearest existing ancestor
/// (None where it cannot be asked).
pub(super) fn free_bytes(dir: &Path) -> Option<f64> {
    let absolute = std::path::absolute(dir).ok()?;
    let existing = absolute.ancestors().find(|p| p.exists())?;
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        let path = std::ffi::CString::new(existing.as_os_str().as_bytes()).ok()?;
        // SAFETY: statvfs writes into the zeroed struct it is given and
        // reads the NUL-terminated path, which outlives the call.
        let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
        let rc = unsafe { libc::statvfs(path.as_ptr(), &mut st) };
        (rc == 0).then_some(st.f_bavail as f64 * st.f_frsize as f64)
    }
    #[cfg(not(unix))]
    {
        let _ = existing;
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kept_samples_stay_bounded_and_evenly_spread() {
        let mut k = Kept::default();
        let n = 10 * KEPT + 7;
        for i in 0..n {
            k.push(i as f64, &[i as f64], &[], 0.0);
        }
        k.finish();
        assert!(k.t.len() <= KEPT + 1, "{}", k.t.len());
        assert!(k.t.len() > KEPT / 4);
        assert_eq!(k.t[0], 0.0);
        assert_eq!(*k.t.last().unwrap(), (n - 1) as f64);
        let gaps: Vec<f64> = k.t.windows(2).map(|w| w[1] - w[0]).collect();
        let g = gaps[0];
        assert!(gaps[..gaps.len() - 1].iter().all(|&d| d == g), "uneven");
    }

    #[test]
    fn the_kept_samples_end_at_the_last_one_whenever_the_run_ends() {
        for n in [
            KEPT - 1,
            KEPT,
            KEPT + 1,
            2 * KEPT - 1,
            2 * KEPT,
            2 * KEPT + 1,
        ] {
            let mut k = Kept::default();
            for i in 0..n {
                k.push(i as f64, &[i as f64], &[], 0.0);
            }
            k.finish();
            assert_eq!(*k.t.last().unwrap(), (n - 1) as f64, "{n} samples");
            assert!(k.t.windows(2).all(|w| w[0] < w[1]), "{n} samples");
        }
    }

    #[test]
    fn free_bytes_of_the_temporary_directory_is_known() {
        let tmp = std::env::temp_dir();
        let free = free_bytes(&tmp);
        #[cfg(unix)]
        assert!(free.is_some_and(|b| b > 0.0));
        // A folder not created yet is on its parent's file system.
        let later = free_bytes(&tmp.join("sinew-not-yet").join("deeper"));
        assert_eq!(later.is_some(), free.is_some());
    }
}
