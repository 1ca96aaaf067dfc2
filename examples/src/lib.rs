//! A downstream crate using sinew the build.rs way: `build.rs` runs
//! `sinew_codegen::Builder` over `models/*.rs`, and this crate includes the
//! generated Rust and links the generated C.
#![deny(warnings)]

/// The seed: a muscle over a spherical bone.
pub mod sphere_muscle {
    include!(concat!(env!("OUT_DIR"), "/sphere_muscle.rs"));
}

/// The seed generated with libm's sin and cos instead of sinew's kernel
/// (`Builder::trig(Trig::Libm)`), for the benchmarks.
pub mod sphere_muscle_libm {
    include!(concat!(env!("OUT_DIR"), "/libm/sphere_muscle.rs"));
}

/// Two rigid links, a spring muscle and dampers.
pub mod double_pendulum {
    include!(concat!(env!("OUT_DIR"), "/double_pendulum.rs"));
}

/// A muscle over a cylinder.
pub mod cylinder_muscle {
    include!(concat!(env!("OUT_DIR"), "/cylinder_muscle.rs"));
}

/// The same models' generated C, compiled by build.rs with the cc crate and
/// linked statically. The declarations mirror `<model>.h`.
pub mod c {
    macro_rules! c_model {
        ($prepare:ident, $mass:ident, $forcing:ident, $rhs:ident, $energy:ident, $outputs:ident, $check:ident, $abi:ident) => {
            unsafe extern "C" {
                pub fn $abi() -> u32;
                pub fn $prepare(p: *const f64, c: *mut f64);
                pub fn $mass(q: *const f64, c: *const f64, m: *mut f64) -> i32;
                pub fn $forcing(x: *const f64, u: *const f64, c: *const f64, f: *mut f64) -> i32;
                pub fn $rhs(
                    t: f64,
                    x: *const f64,
                    u: *const f64,
                    c: *const f64,
                    xdot: *mut f64,
                ) -> i32;
                pub fn $energy(x: *const f64, c: *const f64, e: *mut f64) -> i32;
                pub fn $outputs(x: *const f64, u: *const f64, c: *const f64, y: *mut f64) -> i32;
                pub fn $check(p: *const f64, violated: *mut i32) -> i32;
            }
        };
    }
    c_model!(
        sphere_muscle_prepare,
        sphere_muscle_mass_matrix,
        sphere_muscle_forcing,
        sphere_muscle_rhs,
        sphere_muscle_energy,
        sphere_muscle_outputs,
        sphere_muscle_check_parameters,
        sphere_muscle_abi_version
    );
    c_model!(
        double_pendulum_prepare,
        double_pendulum_mass_matrix,
        double_pendulum_forcing,
        double_pendulum_rhs,
        double_pendulum_energy,
        double_pendulum_outputs,
        double_pendulum_check_parameters,
        double_pendulum_abi_version
    );
    c_model!(
        rigid_body_3d_prepare,
        rigid_body_3d_mass_matrix,
        rigid_body_3d_forcing,
        rigid_body_3d_rhs,
        rigid_body_3d_energy,
        rigid_body_3d_outputs,
        rigid_body_3d_check_parameters,
        rigid_body_3d_abi_version
    );
    /// The exact derivatives and the implicit form (ABI 4).
    macro_rules! c_derivatives {
        ($jac:ident, $input_jac:ident, $residual:ident, $rjx:ident, $rjxd:ident) => {
            unsafe extern "C" {
                pub fn $jac(
                    t: f64,
                    x: *const f64,
                    u: *const f64,
                    c: *const f64,
                    j: *mut f64,
                ) -> i32;
                pub fn $input_jac(
                    t: f64,
                    x: *const f64,
                    u: *const f64,
                    c: *const f64,
                    b: *mut f64,
                ) -> i32;
                pub fn $residual(
                    t: f64,
                    x: *const f64,
                    xdot: *const f64,
                    u: *const f64,
                    c: *const f64,
                    r: *mut f64,
                ) -> i32;
                pub fn $rjx(
                    t: f64,
                    x: *const f64,
                    xdot: *const f64,
                    u: *const f64,
                    c: *const f64,
                    dr_dx: *mut f64,
                ) -> i32;
                pub fn $rjxd(
                    t: f64,
                    x: *const f64,
                    xdot: *const f64,
                    u: *const f64,
                    c: *const f64,
                    dr_dxdot: *mut f64,
                ) -> i32;
            }
        };
    }
    c_derivatives!(
        sphere_muscle_jacobian,
        sphere_muscle_input_jacobian,
        sphere_muscle_residual,
        sphere_muscle_residual_jacobian_x,
        sphere_muscle_residual_jacobian_xdot
    );
    c_derivatives!(
        driven_pendulum_jacobian,
        driven_pendulum_input_jacobian,
        driven_pendulum_residual,
        driven_pendulum_residual_jacobian_x,
        driven_pendulum_residual_jacobian_xdot
    );
    c_derivatives!(
        elbow_muscles_jacobian,
        elbow_muscles_input_jacobian,
        elbow_muscles_residual,
        elbow_muscles_residual_jacobian_x,
        elbow_muscles_residual_jacobian_xdot
    );
    unsafe extern "C" {
        /// The seed's batched rhs (ABI 5), for the benchmarks.
        pub fn sphere_muscle_rhs_batch(
            n: usize,
            t: f64,
            x: *const f64,
            u: *const f64,
            c: *const f64,
            xdot: *mut f64,
            failed: *mut usize,
        ) -> i32;
        pub fn driven_pendulum_prepare(p: *const f64, c: *mut f64);
        pub fn elbow_muscles_prepare(p: *const f64, c: *mut f64);
    }
    c_model!(
        cylinder_muscle_prepare,
        cylinder_muscle_mass_matrix,
        cylinder_muscle_forcing,
        cylinder_muscle_rhs,
        cylinder_muscle_energy,
        cylinder_muscle_outputs,
        cylinder_muscle_check_parameters,
        cylinder_muscle_abi_version
    );
}

/// A rigid body on a pivot: body-fixed angles, full inertia, loads.
pub mod rigid_body_3d {
    include!(concat!(env!("OUT_DIR"), "/rigid_body_3d.rs"));
}

/// Every function of the model language in one model (compiled and linted).
pub mod kitchen_sink {
    include!(concat!(env!("OUT_DIR"), "/kitchen_sink.rs"));
}

/// A mass on a spring, with no parameters and no outputs.
pub mod spring {
    include!(concat!(env!("OUT_DIR"), "/spring.rs"));
}

/// An arm whose flexor and extensor wrap a sphere and a cylinder.
pub mod elbow_wrap {
    include!(concat!(env!("OUT_DIR"), "/elbow_wrap.rs"));
}

/// The seed's muscle with true tangent points.
pub mod sphere_muscle_wrapped {
    include!(concat!(env!("OUT_DIR"), "/sphere_muscle_wrapped.rs"));
}

/// A pendulum driven through a lagging motor torque (an input and a state).
pub mod driven_pendulum {
    include!(concat!(env!("OUT_DIR"), "/driven_pendulum.rs"));
}

/// A forearm lifted by a flexor and an extensor: De Groote musculotendons.
pub mod elbow_muscles {
    include!(concat!(env!("OUT_DIR"), "/elbow_muscles.rs"));
}

/// The directory build.rs generated into (for tests that compile the C again).
pub const OUT_DIR: &str = env!("OUT_DIR");
