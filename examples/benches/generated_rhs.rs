//! The generated Rust on a ring of 1024 varied states, prepare hoisted (as a
//! simulation uses it) and prepare on every evaluation, and once with libm's
//! sin and cos in place of sinew's kernel. The C side and the
//! peers (SymPy, CasADi) are measured by tests/peers/rhs_bench.py.

use criterion::{Criterion, criterion_group, criterion_main};
use sinew_examples::sphere_muscle::SphereMuscle;

fn ring() -> Vec<[f64; 4]> {
    // A small deterministic generator; θ away from the poles.
    let mut s: u64 = 0x2545_F491_4F6C_DD1D;
    let mut u = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..1024)
        .map(|_| {
            [
                0.3 + 2.5 * u(),
                -3.0 + 6.0 * u(),
                -2.0 + 4.0 * u(),
                -2.0 + 4.0 * u(),
            ]
        })
        .collect()
}

fn rhs(c: &mut Criterion) {
    let xs = ring();
    let p = SphereMuscle::DEFAULTS;
    let consts = SphereMuscle::prepare(&p);
    c.bench_function("sphere_muscle/rhs (1024 states, prepare hoisted)", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for x in &xs {
                let xd = SphereMuscle::rhs(0.0, std::hint::black_box(x), &[], &consts).unwrap();
                acc += xd[2] + xd[3];
            }
            acc
        })
    });
    let libm = sinew_examples::sphere_muscle_libm::SphereMuscle::prepare(&p);
    c.bench_function(
        "sphere_muscle/rhs with libm sin, cos (1024 states, prepare hoisted)",
        |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for x in &xs {
                    let xd = sinew_examples::sphere_muscle_libm::SphereMuscle::rhs(
                        0.0,
                        std::hint::black_box(x),
                        &[],
                        &libm,
                    )
                    .unwrap();
                    acc += xd[2] + xd[3];
                }
                acc
            })
        },
    );
    c.bench_function("sphere_muscle/prepare+rhs (1024 states)", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for x in &xs {
                let consts = SphereMuscle::prepare(std::hint::black_box(&p));
                let xd = SphereMuscle::rhs(0.0, std::hint::black_box(x), &[], &consts).unwrap();
                acc += xd[2] + xd[3];
            }
            acc
        })
    });
    c.bench_function("sphere_muscle/mass_matrix+forcing (1024 states)", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for x in &xs {
                let q = [x[0], x[1]];
                let m = SphereMuscle::mass_matrix(std::hint::black_box(&q), &consts).unwrap();
                let f = SphereMuscle::forcing(x, &[], &consts).unwrap();
                acc += m[3] + f[1];
            }
            acc
        })
    });
}

/// elbow_wrap: two joints, a flexor over a sphere and a cylinder with via
/// points, an extensor over the cylinder; states across the contact changes.
fn wrapped(c: &mut Criterion) {
    use sinew_examples::elbow_wrap::ElbowWrap;
    let xs: Vec<[f64; 4]> = ring()
        .iter()
        .map(|x| [x[0] * 0.3 - 0.3, x[0], x[2], x[3]])
        .collect();
    let consts = ElbowWrap::prepare(&ElbowWrap::DEFAULTS);
    c.bench_function("elbow_wrap/rhs (1024 states, prepare hoisted)", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for x in &xs {
                let xd = ElbowWrap::rhs(0.0, std::hint::black_box(x), &[], &consts).unwrap();
                acc += xd[2] + xd[3];
            }
            acc
        })
    });
    c.bench_function("elbow_wrap/outputs (1024 states)", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for x in &xs {
                let y = ElbowWrap::outputs(std::hint::black_box(x), &[], &consts).unwrap();
                acc += y[1] + y[5];
            }
            acc
        })
    });
}

/// The batched rhs on the same 1024 states in structure-of-arrays layout,
/// in Rust and in the C that build.rs compiled (cc's flags: -O3 here,
/// nothing target-specific), against the one-state C rhs on them.
fn batch(c: &mut Criterion) {
    let xs = ring();
    let n = xs.len();
    let soa: Vec<f64> = (0..4).flat_map(|i| xs.iter().map(move |x| x[i])).collect();
    let consts = SphereMuscle::prepare(&SphereMuscle::DEFAULTS);
    let mut xdot = vec![0.0; 4 * n];
    c.bench_function("sphere_muscle/rhs_batch (1024 states)", |b| {
        b.iter(|| {
            SphereMuscle::rhs_batch(0.0, std::hint::black_box(&soa), &[], &consts, &mut xdot)
                .unwrap();
            xdot[2 * n] + xdot[4 * n - 1]
        })
    });
    c.bench_function("sphere_muscle/C rhs_batch (1024 states)", |b| {
        b.iter(|| {
            let mut failed = 0usize;
            // SAFETY: the arrays have the lengths the header asks for.
            let rc = unsafe {
                sinew_examples::c::sphere_muscle_rhs_batch(
                    n,
                    0.0,
                    std::hint::black_box(soa.as_ptr()),
                    std::ptr::null(),
                    consts.as_ptr(),
                    xdot.as_mut_ptr(),
                    &mut failed,
                )
            };
            assert_eq!(rc, 0);
            xdot[2 * n] + xdot[4 * n - 1]
        })
    });
    c.bench_function("sphere_muscle/C rhs (1024 states, one at a time)", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            let mut xd = [0.0; 4];
            for x in &xs {
                // SAFETY: as above.
                let rc = unsafe {
                    sinew_examples::c::sphere_muscle_rhs(
                        0.0,
                        std::hint::black_box(x.as_ptr()),
                        std::ptr::null(),
                        consts.as_ptr(),
                        xd.as_mut_ptr(),
                    )
                };
                assert_eq!(rc, 0);
                acc += xd[2] + xd[3];
            }
            acc
        })
    });
}

criterion_group!(benches, rhs, wrapped, batch);
criterion_main!(benches);
