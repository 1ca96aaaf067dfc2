//! A derived model: names, defaults, energies, outputs, constraints and the
//! equations of motion, all as expressions in one arena.

use crate::expr::{Arena, Evaluator, ExprId, Inputs};

#[derive(Clone, Debug)]
pub struct Coordinate {
    pub name: String,
    pub initial_value: f64,
    pub initial_speed: f64,
}

#[derive(Clone, Debug)]
pub struct Parameter {
    pub name: String,
    pub default: f64,
}

#[derive(Clone, Debug)]
pub struct Output {
    pub name: String,
    pub expr: ExprId,
}

/// A condition `expr > 0`, `expr ≥ 0` or `expr = 0`, for constraints. It
/// lives with the model, below the language that writes it and the
/// optimizer that checks it, so neither reaches into the other.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CondKind {
    Positive,
    NonNegative,
    Zero,
}

/// A condition the model's inputs must satisfy: declared with `constraint`,
/// or implied by a wrapping point that is on its surface only for some
/// parameter values.
#[derive(Clone, Debug)]
pub struct Constraint {
    /// What it says, for error messages (`R > 0`, `TA on sphere`).
    pub description: String,
    pub expr: ExprId,
    pub kind: CondKind,
    /// For `Zero`: the tolerance scale, |expr| ≤ 1e-9·max(1, |scale|).
    pub scale: Option<ExprId>,
}

/// What a picture of the model shows, as expressions of the parameters and
/// coordinates, in components of the inertial frame from the fixed point:
/// the wrapping surfaces, and the straight distances and geodesics the model
/// measures (a muscle path is their sum). Only pictures use it; nothing in
/// the equations depends on it.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    pub surfaces: Vec<SceneSurface>,
    /// Every endpoint of a segment or an arc, with the name it is bound to.
    pub points: Vec<(String, [ExprId; 3])>,
    /// Straight distances `A.pos_from(B).magnitude()`, as point indices.
    pub segments: Vec<(usize, usize)>,
    /// Geodesics `surface.geodesic_length(A, B)`: surface, from, to.
    pub arcs: Vec<(usize, usize, usize)>,
    /// The surface parts of wrapped paths (their straight parts are
    /// segments).
    pub wraps: Vec<SceneWrap>,
}

/// The arc of a wrapped path from tangent point `t1` to `t2` (point
/// indices): it turns by `sweep` radians about the unit `axis` through
/// `center`, rising uniformly along it (a helix on a cylinder, a great
/// circle on a sphere); `sweep` is 0 while the path is straight.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneWrap {
    pub t1: usize,
    pub t2: usize,
    pub center: [ExprId; 3],
    pub axis: [ExprId; 3],
    pub sweep: ExprId,
}

/// A wrapping surface of a [`Scene`].
#[derive(Clone, Debug, PartialEq)]
pub enum SceneSurface {
    Sphere {
        center: [ExprId; 3],
        radius: ExprId,
    },
    /// An infinite cylinder about the unit `axis` through `center`.
    Cylinder {
        center: [ExprId; 3],
        axis: [ExprId; 3],
        radius: ExprId,
    },
}

/// How M and f were derived.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Formulation {
    /// Lagrange's method: derivatives of L = T − V.
    Lagrange,
    /// The composite rigid-body algorithm for M and Newton–Euler for the
    /// bias forces, over the model's kinematic tree.
    Recursive,
}

impl Formulation {
    /// The name the model language, `show` and the manifest use.
    pub fn name(self) -> &'static str {
        match self {
            Formulation::Lagrange => "lagrange",
            Formulation::Recursive => "recursive",
        }
    }
}

/// The equations of motion of one model.
#[derive(Clone, Debug)]
pub struct Model {
    pub name: String,
    pub file: String,
    pub arena: Arena,
    pub coordinates: Vec<Coordinate>,
    /// First-order states z (x = [q; q̇; z]), in declaration order.
    pub states: Vec<State>,
    /// ż_i, one per state.
    pub state_rates: Vec<ExprId>,
    /// Inputs u, in declaration order.
    pub inputs: Vec<ModelInput>,
    pub parameters: Vec<Parameter>,
    pub outputs: Vec<Output>,
    pub constraints: Vec<Constraint>,
    pub kinetic_energy: ExprId,
    pub potential_energy: ExprId,
    pub generalized_forces: Vec<ExprId>,
    /// n×n, row-major.
    pub mass_matrix: Vec<ExprId>,
    pub forcing: Vec<ExprId>,
    pub scene: Scene,
    /// The derivation M and f came from, and why (for `show` and the manifest).
    pub formulation: Formulation,
    pub formulation_reason: String,
    /// The kinematic tree joint by joint, for the rhs's articulated-body
    /// solve (set when the recursive derivation was taken).
    pub articulated: Option<crate::mechanics::tree::Articulated>,
}

/// A first-order state of a model.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    pub name: String,
    /// At the default parameters and the initial coordinates.
    pub initial_value: f64,
    /// Set when the initial value is defined by an equation, not given: a
    /// muscle's fiber state in equilibrium, or one matching a given fiber
    /// length. A caller that changes parameters, coordinates or inputs
    /// solves it again ([`Model::initial_states_at`]).
    pub defined_by: Option<InitialRoot>,
}

/// z_i is the zero of `residual` in `bracket` (the first sign change of a
/// scan, refined by bisection), at the initial coordinates with zero speeds
/// and the states before it at their own initial values.
#[derive(Clone, Debug, PartialEq)]
pub struct InitialRoot {
    pub residual: ExprId,
    pub bracket: (f64, f64),
    /// What it solves, for an error: "the equilibrium fiber length of `m`".
    pub what: String,
}

/// The first sign change of `f` in [lo, hi], by a scan of 400 steps and
/// then bisection to the last bit; None without one.
pub fn bisect(mut f: impl FnMut(f64) -> f64, lo: f64, hi: f64) -> Option<f64> {
    let n = 400;
    let mut prev: Option<(f64, f64)> = None;
    for k in 0..=n {
        let x = lo + (hi - lo) * k as f64 / n as f64;
        let y = f(x);
        if !y.is_finite() {
            prev = None;
            continue;
        }
        if y == 0.0 {
            return Some(x);
        }
        if let Some((px, py)) = prev
            && (py < 0.0) != (y < 0.0)
        {
            let (mut a, mut b, mut fa) = (px, x, py);
            for _ in 0..200 {
                let m = 0.5 * (a + b);
                if m <= a || m >= b {
                    break;
                }
                let fm = f(m);
                if !fm.is_finite() {
                    return None;
                }
                if (fm < 0.0) == (fa < 0.0) {
                    a = m;
                    fa = fm;
                } else {
                    b = m;
                }
            }
            return Some(0.5 * (a + b));
        }
        prev = Some((x, y));
    }
    None
}

/// An input of a model (an excitation, a torque).
#[derive(Clone, Debug, PartialEq)]
pub struct ModelInput {
    pub name: String,
    pub default: f64,
}

/// Everything [`Model::evaluate`] computes at one state.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// Row-major n×n.
    pub mass_matrix: Vec<f64>,
    pub forcing: Vec<f64>,
    pub qdd: Vec<f64>,
    pub kinetic_energy: f64,
    pub potential_energy: f64,
    pub outputs: Vec<f64>,
    /// ż, the first-order states' rates.
    pub zdot: Vec<f64>,
}

/// Why a model could not be evaluated at some input.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EvalError {
    #[error("expected {expected} values for {what}, got {got}")]
    WrongLength {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("constraint violated: {0}")]
    Constraint(String),
    #[error("the mass matrix is singular at this state")]
    SingularMassMatrix,
    #[error("{0} is not finite at this state")]
    NonFinite(String),
}

impl Model {
    pub fn nq(&self) -> usize {
        self.coordinates.len()
    }

    pub fn nz(&self) -> usize {
        self.states.len()
    }

    pub fn nu(&self) -> usize {
        self.inputs.len()
    }

    /// The states' initial values.
    pub fn initial_states(&self) -> Vec<f64> {
        self.states.iter().map(|s| s.initial_value).collect()
    }

    /// The initial first-order states at these parameters, coordinates and
    /// inputs: the given ones as declared, those defined by an equation
    /// (a muscle's equilibrium) solved again, in declaration order (each
    /// with the states before it at their new values). At the defaults it
    /// is [`Model::initial_states`].
    pub fn initial_states_at(
        &self,
        params: &[f64],
        q: &[f64],
        u: &[f64],
    ) -> Result<Vec<f64>, String> {
        let mut z = self.initial_states();
        let qd = vec![0.0; q.len()];
        for i in 0..z.len() {
            let Some(root) = &self.states[i].defined_by else {
                continue;
            };
            let ev = Evaluator::new(&self.arena, &[root.residual]);
            let mut zs = z.clone();
            let found = bisect(
                |zi| {
                    zs[i] = zi;
                    ev.eval(&Inputs {
                        params,
                        q,
                        qd: &qd,
                        qdd: &[],
                        z: &zs,
                        u,
                    })[0]
                },
                root.bracket.0,
                root.bracket.1,
            );
            z[i] = found.ok_or_else(|| {
                format!(
                    "{} has no solution in [{}, {}] at these parameters",
                    root.what, root.bracket.0, root.bracket.1
                )
            })?;
        }
        Ok(z)
    }

    /// The inputs' default values.
    pub fn default_inputs(&self) -> Vec<f64> {
        self.inputs.iter().map(|u| u.default).collect()
    }

    pub fn default_params(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.default).collect()
    }

    pub fn parameter_index(&self, name: &str) -> Option<usize> {
        self.parameters.iter().position(|p| p.name == name)
    }

    /// Total count of distinct expression nodes.
    pub fn node_count(&self) -> usize {
        self.arena.len()
    }

    /// The state-dependent switching functions of the equations of motion:
    /// the conditions of every `piecewise` (a path's contact, its side),
    /// the arguments of every `abs`, and sin(π u) for every ⌊u⌋ (an angle
    /// reduced by whole turns jumps where u crosses an integer) that M or f
    /// reach. Where one changes sign the equations change formula, so
    /// integrators stop there and restart (`sinew simulate` locates them as
    /// events). They live in a copy of the model's arena, which the floors'
    /// sines are added to.
    pub fn switching_functions(&self) -> (crate::expr::Arena, Vec<ExprId>) {
        use crate::expr::{Func, Node};
        let mut arena = self.arena.clone();
        let mut roots = self.mass_matrix.clone();
        roots.extend(&self.forcing);
        let mut floors = Vec::new();
        let mut out: Vec<ExprId> = arena
            .reachable(&roots)
            .into_iter()
            .filter_map(|e| match arena.node(e) {
                Node::Select(c, _, _) => Some(*c),
                Node::Func(Func::Abs, x) => Some(*x),
                Node::Func(Func::Floor, x) => {
                    floors.push(*x);
                    None
                }
                _ => None,
            })
            .filter(|&c| !arena.is_parameter_only(c))
            .collect();
        for u in floors {
            if arena.is_parameter_only(u) {
                continue;
            }
            let pi = arena.float(std::f64::consts::PI);
            let arg = arena.mul2(pi, u);
            out.push(arena.func(Func::Sin, arg));
        }
        out.sort_unstable();
        out.dedup();
        (arena, out)
    }

    /// A compiled evaluator for repeated numeric evaluation.
    pub fn evaluator(&self) -> ModelEvaluator {
        let mut roots = self.mass_matrix.clone();
        roots.extend(&self.forcing);
        roots.push(self.kinetic_energy);
        roots.push(self.potential_energy);
        roots.extend(self.outputs.iter().map(|o| o.expr));
        roots.extend(&self.state_rates);
        let mut croots = Vec::new();
        for c in &self.constraints {
            croots.push(c.expr);
            croots.push(c.scale.unwrap_or(c.expr));
        }
        ModelEvaluator {
            n: self.nq(),
            np: self.parameters.len(),
            ny: self.outputs.len(),
            z0: self.initial_states(),
            u0: self.default_inputs(),
            main: Evaluator::new(&self.arena, &roots),
            constraints: Evaluator::new(&self.arena, &croots),
            constraint_info: self
                .constraints
                .iter()
                .map(|c| (c.description.clone(), c.kind))
                .collect(),
        }
    }

    /// Evaluates everything at one state (a convenience over [`Model::evaluator`]),
    /// first-order states at their initial values and inputs at their defaults.
    pub fn evaluate(&self, params: &[f64], q: &[f64], qd: &[f64]) -> Result<Evaluation, EvalError> {
        self.evaluator().evaluate(params, q, qd)
    }
}

/// Evaluates a model's M, f, energies and outputs numerically.
#[derive(Clone, Debug)]
pub struct ModelEvaluator {
    n: usize,
    np: usize,
    ny: usize,
    z0: Vec<f64>,
    u0: Vec<f64>,
    main: Evaluator,
    constraints: Evaluator,
    constraint_info: Vec<(String, CondKind)>,
}

impl ModelEvaluator {
    /// Everything at (q, q̇), with first-order states at their initial
    /// values and inputs at their defaults.
    pub fn evaluate(&self, params: &[f64], q: &[f64], qd: &[f64]) -> Result<Evaluation, EvalError> {
        self.evaluate_with(params, q, qd, &self.z0, &self.u0)
    }

    /// Everything at (q, q̇, z) under inputs u.
    pub fn evaluate_with(
        &self,
        params: &[f64],
        q: &[f64],
        qd: &[f64],
        z: &[f64],
        u: &[f64],
    ) -> Result<Evaluation, EvalError> {
        let n = self.n;
        for (what, expected, got) in [
            ("parameters", self.np, params.len()),
            ("q", n, q.len()),
            ("qd", n, qd.len()),
            ("z", self.z0.len(), z.len()),
            ("u", self.u0.len(), u.len()),
        ] {
            if expected != got {
                return Err(EvalError::WrongLength {
                    what,
                    expected,
                    got,
                });
            }
        }
        let inputs = Inputs {
            params,
            q,
            qd,
            qdd: &[],
            z,
            u,
        };
        let cv = self.constraints.eval(&inputs);
        for (i, (desc, kind)) in self.constraint_info.iter().enumerate() {
            let (x, scale) = (cv[2 * i], cv[2 * i + 1]);
            let ok = match kind {
                CondKind::Positive => x > 0.0,
                CondKind::NonNegative => x >= 0.0,
                CondKind::Zero => x.abs() <= 1e-9 * scale.abs().max(1.0),
            };
            if !ok {
                return Err(EvalError::Constraint(desc.clone()));
            }
        }
        let v = self.main.eval(&inputs);
        let (m, rest) = v.split_at(n * n);
        let (f, rest) = rest.split_at(n);
        let (t, vv, rest) = (rest[0], rest[1], &rest[2..]);
        let (outputs, zdot) = rest.split_at(self.ny);
        for (what, xs) in [
            ("the mass matrix", m),
            ("the forcing", f),
            ("a state's rate", zdot),
        ] {
            if xs.iter().any(|x| !x.is_finite()) {
                return Err(EvalError::NonFinite(what.into()));
            }
        }
        let qdd = solve_symmetric(m, f, n).ok_or(EvalError::SingularMassMatrix)?;
        Ok(Evaluation {
            mass_matrix: m.to_vec(),
            forcing: f.to_vec(),
            qdd,
            kinetic_energy: t,
            potential_energy: vv,
            outputs: outputs.to_vec(),
            zdot: zdot.to_vec(),
        })
    }
}

/// Solves M x = f for a symmetric M by LU with partial pivoting (nalgebra);
/// `None` when M is singular to working precision.
fn solve_symmetric(m: &[f64], f: &[f64], n: usize) -> Option<Vec<f64>> {
    let mm = nalgebra::DMatrix::from_row_slice(n, n, m);
    let scale = m.iter().fold(0.0f64, |s, x| s.max(x.abs()));
    let lu = mm.lu();
    let u_min = (0..n)
        .map(|i| lu.u()[(i, i)].abs())
        .fold(f64::INFINITY, f64::min);
    if u_min.is_nan() || u_min <= 1e-13 * scale {
        return None;
    }
    let x = lu.solve(&nalgebra::DVector::from_column_slice(f))?;
    let x: Vec<f64> = x.iter().copied().collect();
    x.iter().all(|v| v.is_finite()).then_some(x)
}
