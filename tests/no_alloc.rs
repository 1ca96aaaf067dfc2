//! The generated hot functions do not allocate: a counting global
//! allocator around rhs, mass_matrix, forcing, energy, outputs and the
//! derivative functions of every
//! example model (fixed-size arrays in, fixed-size arrays out).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator, counting calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: the caller's contract, forwarded.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract, forwarded.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

macro_rules! no_allocation {
    ($ty:ty, $nq:expr) => {{
        let c = <$ty>::prepare(&<$ty>::DEFAULTS);
        let x = <$ty>::INITIAL_STATE;
        let q: [f64; $nq] = x[..$nq].try_into().unwrap();
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        let mut acc = 0.0;
        for _ in 0..100 {
            acc += <$ty>::rhs(0.0, &x, &[], &c).unwrap()[0];
            acc += <$ty>::mass_matrix(&q, &c).unwrap()[0];
            acc += <$ty>::forcing(&x, &[], &c).unwrap()[0];
            acc += <$ty>::energy(&x, &c).unwrap();
            acc += <$ty>::outputs(&x, &[], &c)
                .map(|y| y.iter().sum::<f64>())
                .unwrap();
            let xd = <$ty>::rhs(0.0, &x, &[], &c).unwrap();
            acc += <$ty>::jacobian(0.0, &x, &[], &c).unwrap()[0];
            acc += <$ty>::input_jacobian(0.0, &x, &[], &c).unwrap().len() as f64;
            acc += <$ty>::residual(0.0, &x, &xd, &[], &c).unwrap()[0];
            acc += <$ty>::residual_jacobian_x(0.0, &x, &xd, &[], &c).unwrap()[0];
            acc += <$ty>::residual_jacobian_xdot(0.0, &x, &xd, &[], &c).unwrap()[0];
        }
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        assert!(acc.is_finite());
        assert_eq!(after - before, 0, "{} allocated", stringify!($ty));
    }};
}

#[test]
fn generated_hot_functions_do_not_allocate() {
    use sinew_examples::*;
    // The counter is live: an allocation is seen.
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let v = std::hint::black_box(vec![1u8; 16]);
    assert!(ALLOCATIONS.load(Ordering::SeqCst) > before && v.len() == 16);
    no_allocation!(sphere_muscle::SphereMuscle, 2);
    no_allocation!(double_pendulum::DoublePendulum, 2);
    no_allocation!(cylinder_muscle::CylinderMuscle, 2);
    no_allocation!(rigid_body_3d::RigidBody3d, 3);
    no_allocation!(kitchen_sink::KitchenSink, 2);
}
