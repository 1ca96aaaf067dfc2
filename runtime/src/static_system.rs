//! The System functions on statically sized nalgebra types.
//!
//! Generated models implement [`StaticSystem`] with their sizes as const
//! parameters, so the shapes are checked by the compiler and nothing is
//! allocated: vectors and matrices live on the stack.

use nalgebra::{SMatrix, SVector};

use crate::{Error, Jacobians, System};

/// A [`System`] whose sizes are known at compile time: `NQ` coordinates,
/// `NX = 2·NQ + NZ` states, `NU` inputs, `NP` parameters, `NC` prepared
/// constants and `NY` outputs. Every function is provided on top of the
/// slice functions.
///
/// ```
/// use sinew::StaticSystem;
/// use sinew::nalgebra::SVector;
///
/// #[sinew::model]
/// fn pendulum() {
///     let q = coordinate(0.3, 0.0);
///     let l = parameter(1.0);
///     let m = parameter(2.0);
///     let g = parameter(9.81);
///     let N = ReferenceFrame::inertial();
///     let A = N.orient_axis(N.z, q);
///     let P = Point::fixed().locate(l * A.x);
///     particle(P, m);
///     gravity(-g * N.y);
///     constraint(l > 0);
/// }
///
/// let c = Pendulum::constants(&Pendulum::default_parameters())?;
/// let x = SVector::<f64, 2>::new(0.0, 0.0);
/// let xdot = Pendulum::rhs_at(0.0, &x, &SVector::zeros(), &c)?;
/// assert!((xdot[1] + 9.81).abs() < 1e-12); // q̈ = −g/l at q = 0
/// let m = Pendulum::mass_matrix_at(&SVector::<f64, 1>::new(0.0), &c)?;
/// assert_eq!(m[(0, 0)], 2.0);
/// // A negative length breaks the declared constraint.
/// let bad = SVector::<f64, 3>::new(-1.0, 2.0, 9.81);
/// assert!(matches!(Pendulum::constants(&bad), Err(sinew::Error::InvalidParameters { .. })));
/// # Ok::<(), sinew::Error>(())
/// ```
pub trait StaticSystem<
    const NQ: usize,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NC: usize,
    const NY: usize,
>: System
{
    /// The model's default parameters.
    fn default_parameters() -> SVector<f64, NP> {
        SVector::from_column_slice(Self::DEFAULTS)
    }

    /// [q; q̇] at the start of a simulation.
    fn initial_state() -> SVector<f64, NX> {
        SVector::from_column_slice(Self::INITIAL_STATE)
    }

    /// The parameter-only constants, after checking the parameter
    /// constraints.
    fn constants(p: &SVector<f64, NP>) -> Result<SVector<f64, NC>, Error> {
        let mut c = SVector::<f64, NC>::zeros();
        Self::prepare(p.as_slice(), c.as_mut_slice())?;
        Ok(c)
    }

    /// M(q).
    fn mass_matrix_at(
        q: &SVector<f64, NQ>,
        c: &SVector<f64, NC>,
    ) -> Result<SMatrix<f64, NQ, NQ>, Error> {
        let mut m = SMatrix::<f64, NQ, NQ>::zeros();
        // System writes row-major; nalgebra stores column-major.
        Self::mass_matrix(q.as_slice(), c.as_slice(), m.as_mut_slice())?;
        m.transpose_mut();
        Ok(m)
    }

    /// The inputs' defaults.
    fn default_inputs() -> SVector<f64, NU> {
        SVector::from_column_slice(Self::INPUT_DEFAULTS)
    }

    /// f(x, u), with M q̈ = f.
    fn forcing_at(
        x: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
        c: &SVector<f64, NC>,
    ) -> Result<SVector<f64, NQ>, Error> {
        let mut f = SVector::<f64, NQ>::zeros();
        Self::forcing(x.as_slice(), u.as_slice(), c.as_slice(), f.as_mut_slice())?;
        Ok(f)
    }

    /// ẋ = [q̇; M⁻¹ f; ż].
    fn rhs_at(
        t: f64,
        x: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
        c: &SVector<f64, NC>,
    ) -> Result<SVector<f64, NX>, Error> {
        let mut xdot = SVector::<f64, NX>::zeros();
        Self::rhs(
            t,
            x.as_slice(),
            u.as_slice(),
            c.as_slice(),
            xdot.as_mut_slice(),
        )?;
        Ok(xdot)
    }

    /// T + V.
    fn energy_at(x: &SVector<f64, NX>, c: &SVector<f64, NC>) -> Result<f64, Error> {
        Self::energy(x.as_slice(), c.as_slice())
    }

    /// The named outputs.
    fn outputs_at(
        x: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
        c: &SVector<f64, NC>,
    ) -> Result<SVector<f64, NY>, Error> {
        let mut y = SVector::<f64, NY>::zeros();
        Self::outputs(x.as_slice(), u.as_slice(), c.as_slice(), y.as_mut_slice())?;
        Ok(y)
    }
}

/// The exact derivatives of a [`Jacobians`] model on statically sized
/// nalgebra types (the sparse residual Jacobians stay in CSR slices:
/// [`Jacobians::residual_jacobian_x`]).
///
/// ```
/// use sinew::StaticJacobians;
/// use sinew::nalgebra::{SMatrix, SVector};
///
/// #[sinew::model]
/// fn motor() {
///     let q = coordinate(0.0, 0.0);
///     let tau = state(0.0);
///     let u = input("u", 0.0);
///     rate(tau, (u - tau) / 0.1);
///     kinetic_energy(q.dt().powi(2));
///     generalized_force(q, tau);
/// }
///
/// let c = Motor::prepare(&Motor::DEFAULTS);
/// let c = SVector::<f64, { Motor::NC }>::from_column_slice(&c);
/// let x = SVector::<f64, 3>::zeros();
/// let u = SVector::<f64, 1>::new(1.0);
/// let a: SMatrix<f64, 3, 3> = Motor::jacobian_at(0.0, &x, &u, &c)?;
/// let b: SMatrix<f64, 3, 1> = Motor::input_jacobian_at(0.0, &x, &u, &c)?;
/// // q̈ = τ/2 (M = 2), τ̇ = (u − τ)/0.1.
/// assert_eq!(a[(1, 2)], 0.5);
/// assert_eq!(a[(2, 2)], -10.0);
/// assert_eq!(b[(2, 0)], 10.0);
/// # Ok::<(), sinew::Error>(())
/// ```
pub trait StaticJacobians<const NX: usize, const NU: usize, const NC: usize>: Jacobians {
    /// ∂ẋ/∂x.
    fn jacobian_at(
        t: f64,
        x: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
        c: &SVector<f64, NC>,
    ) -> Result<SMatrix<f64, NX, NX>, Error> {
        let mut j = SMatrix::<f64, NX, NX>::zeros();
        // Jacobians writes row-major; nalgebra stores column-major.
        Self::jacobian(
            t,
            x.as_slice(),
            u.as_slice(),
            c.as_slice(),
            j.as_mut_slice(),
        )?;
        j.transpose_mut();
        Ok(j)
    }

    /// ∂ẋ/∂u.
    fn input_jacobian_at(
        t: f64,
        x: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
        c: &SVector<f64, NC>,
    ) -> Result<SMatrix<f64, NX, NU>, Error> {
        // Row-major NX × NU is column-major NU × NX.
        let mut bt = SMatrix::<f64, NU, NX>::zeros();
        Self::input_jacobian(
            t,
            x.as_slice(),
            u.as_slice(),
            c.as_slice(),
            bt.as_mut_slice(),
        )?;
        Ok(bt.transpose())
    }

    /// r(x, ẋ, u) = [q̇ − v; M v̇ − f; ż − g].
    fn residual_at(
        t: f64,
        x: &SVector<f64, NX>,
        xdot: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
        c: &SVector<f64, NC>,
    ) -> Result<SVector<f64, NX>, Error> {
        let mut r = SVector::<f64, NX>::zeros();
        Self::residual(
            t,
            x.as_slice(),
            xdot.as_slice(),
            u.as_slice(),
            c.as_slice(),
            r.as_mut_slice(),
        )?;
        Ok(r)
    }
}
