//! A parameter-study use of the batched rhs: the seed's ẋ over 10⁶ states
//! (a 1000 × 1000 grid of θ and φ, fixed speeds) through
//! `SphereMuscle::rhs_batch`, in blocks of 4096 states in structure-of-arrays
//! layout, first on one thread, then on every core (std's scoped threads,
//! one contiguous share of the blocks each). Both runs give the same bits;
//! it prints the time per state of each and the largest |θ̈|.
//!
//!     cargo run --release -p sinew-examples --bin sweep_batch [-- SIDE]

use std::time::Instant;

use sinew_examples::sphere_muscle::SphereMuscle;

const BLOCK: usize = 4096;

/// State `i` of the grid of `side × side` points.
fn state(i: usize, side: usize) -> [f64; 4] {
    let (a, b) = (i / side, i % side);
    let theta = 0.3 + 2.5 * a as f64 / (side - 1) as f64;
    let phi = -3.0 + 6.0 * b as f64 / (side - 1) as f64;
    [theta, phi, 0.5, -0.8]
}

/// Evaluates states `range` of the grid, block by block, and returns the
/// largest |θ̈| (its bits do not depend on how the range is split).
fn sweep(range: std::ops::Range<usize>, side: usize, c: &[f64; SphereMuscle::NC]) -> f64 {
    let mut x = vec![0.0; 4 * BLOCK];
    let mut xdot = vec![0.0; 4 * BLOCK];
    let mut largest: f64 = 0.0;
    let mut start = range.start;
    while start < range.end {
        let n = BLOCK.min(range.end - start);
        for k in 0..n {
            let s = state(start + k, side);
            for (i, v) in s.iter().enumerate() {
                x[i * n + k] = *v;
            }
        }
        SphereMuscle::rhs_batch(0.0, &x[..4 * n], &[], c, &mut xdot[..4 * n])
            .unwrap_or_else(|e| panic!("state {}: {}", start + e.state, e.error));
        for v in &xdot[2 * n..3 * n] {
            largest = largest.max(v.abs());
        }
        start += n;
    }
    largest
}

fn main() {
    let side: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1000);
    let total = side * side;
    let c = SphereMuscle::prepare(&SphereMuscle::DEFAULTS);

    let t0 = Instant::now();
    let one = sweep(0..total, side, &c);
    let serial = t0.elapsed().as_secs_f64();

    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let t0 = Instant::now();
    let share = total.div_ceil(threads);
    let all = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let range = (t * share).min(total)..((t + 1) * share).min(total);
                let c = &c;
                s.spawn(move || sweep(range, side, c))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a sweep thread panicked"))
            .fold(0.0, f64::max)
    });
    let parallel = t0.elapsed().as_secs_f64();
    assert_eq!(one.to_bits(), all.to_bits(), "the split changed the result");
    println!(
        "{total} states: {:.2} ns/state on one thread, {:.2} ns/state on {threads} threads; max |theta''| = {one:e}",
        serial * 1e9 / total as f64,
        parallel * 1e9 / total as f64,
    );
}
