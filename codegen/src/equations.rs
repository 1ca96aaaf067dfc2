//! The equations stage: M(q) q̈ = f(q, q̇) (SymPy's convention, f the full
//! forcing), T, V and the generalized forces of a [`System`], by the
//! recursive algorithms when it is a kinematic tree
//! ([`crate::mechanics::tree`]) and by Lagrange's method otherwise
//! ([`crate::lagrange`]), with the checks that make a model's equations
//! meaningful (an inertial frame, a rate for every state, inertia for every
//! coordinate, an M of the coordinates only).

use crate::expr::{Arena, ExprId, Symbol};
use crate::lagrange::{Equations, lagranges_equations, quadratic_form};
use crate::mechanics::system::System;
use crate::mechanics::tree::{Articulated, TreeInput};
use crate::mechanics::{FrameId, Mechanics, PointId, RigidBody};
use crate::model::Formulation;

/// Trees with fewer coordinates than this are derived both ways.
const COMPARE_BELOW: usize = 4;

/// What the derivation gives a `Model`.
#[derive(Clone, Debug)]
pub struct Derived {
    pub kinetic_energy: ExprId,
    pub potential_energy: ExprId,
    /// Q_i of the loads outside the tree (all loads, for Lagrange).
    pub generalized_forces: Vec<ExprId>,
    pub mass_matrix: Vec<ExprId>,
    pub forcing: Vec<ExprId>,
    /// ż, in the order of the states.
    pub state_rates: Vec<ExprId>,
    pub formulation: Formulation,
    /// Why that derivation was taken.
    pub reason: String,
    /// The tree joint by joint, when the recursive derivation was taken:
    /// the rhs may solve M q̈ = f by it instead of factoring M.
    pub articulated: Option<Articulated>,
}

/// Why a system has no equations, at the item it is about (`None`: the
/// model as a whole).
#[derive(Clone, Debug, PartialEq)]
pub struct EquationError<S> {
    pub at: Option<S>,
    pub message: String,
}

type R<T, S> = Result<T, EquationError<S>>;

fn at<S>(s: S, message: impl Into<String>) -> EquationError<S> {
    EquationError {
        at: Some(s),
        message: message.into(),
    }
}

fn whole<S>(message: impl Into<String>) -> EquationError<S> {
    EquationError {
        at: None,
        message: message.into(),
    }
}

/// The size of M and f that depends on the state: the nodes the step
/// functions compute (parameter-only ones go to `prepare`).
fn equation_cost(a: &Arena, eqs: &Equations) -> usize {
    let roots: Vec<ExprId> = eqs
        .mass_matrix
        .iter()
        .chain(&eqs.forcing)
        .copied()
        .collect();
    a.reachable(&roots)
        .into_iter()
        .filter(|&e| !a.is_parameter_only(e))
        .count()
}

/// Derives the system's equations in `mech` (whose arena holds its
/// expressions). Small trees are derived both ways and keep the shorter
/// equations; a model may ask for either way.
pub fn derive<S: Copy>(mech: &mut Mechanics, sys: &System<S>) -> R<Derived, S> {
    let nq = sys.nq();
    if nq == 0 {
        return Err(whole(
            "a model needs at least one generalized coordinate: `let q = coordinate(0.0, 0.0);`",
        ));
    }
    let needs_frame = sys
        .particles
        .first()
        .map(|p| p.2)
        .or(sys.bodies.first().map(|b| b.1))
        .or(sys.forces.first().map(|f| f.2));
    let n_frame = match (mech.inertial_frame(), needs_frame) {
        (Some(f), _) => Some(f),
        (None, Some(s)) => {
            return Err(at(
                s,
                "bodies and loads need an inertial frame: `let N = ReferenceFrame::inertial();`",
            ));
        }
        (None, None) => None,
    };
    let q = generalized_forces(mech, sys, n_frame)?;
    let (asked, asked_at) = match sys.formulation {
        Some((f, s)) => (f, Some(s)),
        None => (None, None),
    };
    // Lagrange's canonical forms can beat the recursion on a body or two
    // (a particle on a sphere), never on a chain.
    let before = (asked.is_none() && nq < COMPARE_BELOW).then(|| mech.clone());
    let tree = match (asked, n_frame) {
        (Some(Formulation::Lagrange), _) => Err("asked for by the model".to_string()),
        (_, None) => Err("the model has no bodies".to_string()),
        _ if !sys.kinetic.is_empty() => {
            Err("the model gives a kinetic energy of its own".to_string())
        }
        _ => {
            let particles: Vec<(PointId, ExprId)> =
                sys.particles.iter().map(|p| (p.0, p.1)).collect();
            let bodies: Vec<RigidBody> = sys.bodies.iter().map(|b| b.0.clone()).collect();
            let input = TreeInput {
                n: nq,
                particles: &particles,
                bodies: &bodies,
                gravity: sys.gravity.as_ref().map(|g| &g.0),
            };
            mech.tree_equations(&input).map_err(|e| e.0)
        }
    };
    let (t, v, eqs, formulation, reason, articulated) = match tree {
        Ok(tree) => {
            let a = &mut mech.arena;
            let v_user = a.add(&sys.potential);
            let mut forcing = Vec::with_capacity(nq);
            let mut articulated = tree.articulated;
            for (i, (&qi, &bias)) in q.iter().zip(&tree.bias).enumerate() {
                let dv = a.diff(v_user, Symbol::Coord(i as u32));
                let fi = a.sub(qi, dv);
                articulated.tau[i] = fi;
                forcing.push(a.add2(fi, bias));
            }
            let v = a.add2(v_user, tree.gravity_potential);
            let eqs = Equations {
                mass_matrix: tree.mass_matrix,
                forcing,
            };
            let tree_cost = equation_cost(&mech.arena, &eqs);
            let mut chosen = (
                tree.kinetic_energy,
                v,
                eqs,
                Formulation::Recursive,
                "a kinematic tree".to_string(),
                Some(articulated),
            );
            if let Some(before) = before {
                let tree_mech = std::mem::replace(mech, before);
                let lagrange = lagrange(mech, sys, n_frame, &q)
                    .ok()
                    .map(|l| (equation_cost(&mech.arena, &l.2), l));
                match lagrange {
                    Some((cost, (t, v, eqs))) if cost < tree_cost => {
                        let why = format!(
                            "a kinematic tree, but Lagrange's equations are shorter here ({cost} nodes against {tree_cost})"
                        );
                        chosen = (t, v, eqs, Formulation::Lagrange, why, None);
                    }
                    _ => *mech = tree_mech,
                }
            }
            chosen
        }
        Err(why) => {
            if let (Some(Formulation::Recursive), Some(s)) = (asked, asked_at) {
                return Err(at(
                    s,
                    format!("the recursive formulation needs a kinematic tree: {why}"),
                ));
            }
            let (t, v, eqs) = lagrange(mech, sys, n_frame, &q)?;
            (t, v, eqs, Formulation::Lagrange, why, None)
        }
    };
    check_values(mech, sys, &eqs, t, v)?;
    let mut state_rates = Vec::with_capacity(sys.states.len());
    for z in &sys.states {
        match z.rate {
            Some(r) => state_rates.push(r),
            None => {
                return Err(at(
                    z.at,
                    format!(
                        "the state `{}` has no rate: give one with `rate({}, …)` or `state(z0, rate)`",
                        z.state.name, z.state.name
                    ),
                ));
            }
        }
    }
    check_inertia(mech, sys, &eqs)?;
    Ok(Derived {
        kinetic_energy: t,
        potential_energy: v,
        generalized_forces: q,
        mass_matrix: eqs.mass_matrix,
        forcing: eqs.forcing,
        state_rates,
        formulation,
        reason,
        articulated,
    })
}

/// Q_i of the forces at points, torques, dampers, path forces and the
/// generalized forces given directly.
fn generalized_forces<S: Copy>(
    mech: &mut Mechanics,
    sys: &System<S>,
    n_frame: Option<FrameId>,
) -> R<Vec<ExprId>, S> {
    let nq = sys.nq();
    let mut q_terms: Vec<Vec<ExprId>> = vec![Vec::new(); nq];
    for (p, force, s) in &sys.forces {
        let n = n_frame.expect("a force implies a frame (checked)");
        let v = mech.vel(*p, n).map_err(|e| at(*s, e.0))?;
        for (i, qt) in q_terms.iter_mut().enumerate() {
            let pv = mech.partial(&v, Symbol::Speed(i as u32));
            qt.push(mech.dot(force, &pv));
        }
    }
    for (fr, torque, _) in &sys.torques {
        let n = n_frame.expect("a torque implies a frame");
        let w = mech.ang_vel(*fr, n);
        for (i, qt) in q_terms.iter_mut().enumerate() {
            let pw = mech.partial(&w, Symbol::Speed(i as u32));
            qt.push(mech.dot(torque, &pw));
        }
    }
    let a = &mut mech.arena;
    for &(c, len) in &sys.dampers {
        // Q_i = −c · L̇ · ∂L/∂q_i
        let ldot = a.time_derivative(len);
        for (i, qt) in q_terms.iter_mut().enumerate() {
            let dl = a.diff(len, Symbol::Coord(i as u32));
            let t = a.mul(&[c, ldot, dl]);
            qt.push(a.neg(t));
        }
    }
    for &(len, f) in &sys.path_forces {
        // Virtual work: Q_i = −F ∂L/∂q_i, exact for moving attachments and
        // moving obstacles alike.
        for (i, qt) in q_terms.iter_mut().enumerate() {
            let dl = a.diff(len, Symbol::Coord(i as u32));
            let t = a.mul2(f, dl);
            qt.push(a.neg(t));
        }
    }
    for &(i, f) in &sys.direct_forces {
        q_terms[i as usize].push(f);
    }
    Ok(q_terms.iter().map(|ts| a.add(ts)).collect())
}

/// T, V and the equations by Lagrange's method.
fn lagrange<S: Copy>(
    mech: &mut Mechanics,
    sys: &System<S>,
    n_frame: Option<FrameId>,
    q: &[ExprId],
) -> R<(ExprId, ExprId, Equations), S> {
    let mut t_terms = sys.kinetic.clone();
    let mut v_terms = sys.potential.clone();
    let centres = sys
        .particles
        .iter()
        .map(|&(p, m, s)| (p, m, s, None))
        .chain(
            sys.bodies
                .iter()
                .map(|(b, s)| (b.center, b.mass, *s, Some(b))),
        );
    for (p, m, s, body) in centres {
        let n = n_frame.expect("bodies imply a frame (checked)");
        let t = match body {
            None => mech.particle_kinetic_energy(p, m, n),
            Some(b) => mech.body_kinetic_energy(b, n),
        }
        .map_err(|e| at(s, e.0))?;
        t_terms.push(t);
        if let Some((g, gs)) = &sys.gravity {
            let r = mech.pos_from_fixed(p).map_err(|e| at(*gs, e.0))?;
            let gr = mech.dot(g, &r);
            let v = mech.arena.mul2(m, gr);
            v_terms.push(mech.arena.neg(v));
        }
    }
    let a = &mut mech.arena;
    let t = a.add(&t_terms);
    let t = quadratic_form(a, t, sys.nq());
    let v = a.add(&v_terms);
    let lag = a.sub(t, v);
    let eqs = lagranges_equations(a, lag, q);
    Ok((t, v, eqs))
}

/// Equations that have no value, a coordinate without inertia: mistakes in
/// the model.
fn check_values<S: Copy>(
    mech: &Mechanics,
    sys: &System<S>,
    eqs: &Equations,
    t: ExprId,
    v: ExprId,
) -> R<(), S> {
    let a = &mech.arena;
    let nq = sys.nq();
    // Differentiating can overflow a constant (`x.powf(1.5e308)` twice
    // differentiated): the equations then have no real value.
    if eqs
        .mass_matrix
        .iter()
        .chain(&eqs.forcing)
        .chain([&t, &v])
        .any(|&e| a.is_undefined(e))
    {
        return Err(whole(
            "the equations of motion have no real value: a constant overflows f64 (or divides by zero) when they are derived; check very large literals or exponents",
        ));
    }
    // A coordinate nothing with inertia moves has a zero row in M: its
    // acceleration is undefined at every state, a mistake in the model.
    for (i, (c, s)) in sys.coordinates.iter().enumerate() {
        if a.is_zero(eqs.mass_matrix[i * nq + i]) {
            let name = &c.name;
            return Err(at(
                *s,
                format!(
                    "`{name}` has no inertia: nothing with a mass or an inertia moves with it, so M is singular everywhere (attach a particle or a body that it moves, or give a `kinetic_energy` in `{name}.dt()`)"
                ),
            ));
        }
    }
    Ok(())
}

/// An M that depends on a state or an input: inertia must not.
fn check_inertia<S: Copy>(mech: &Mechanics, sys: &System<S>, eqs: &Equations) -> R<(), S> {
    let a = &mech.arena;
    let nq = sys.nq();
    if let Some(k) = eqs
        .mass_matrix
        .iter()
        .position(|&m| a.has_state_or_input(m))
    {
        return Err(at(
            sys.coordinates[k / nq].1,
            "the mass matrix depends on an input or a first-order state; inertia must depend on the coordinates only",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Coordinate;

    /// A pendulum built through the mechanics API, its items tagged with
    /// plain names instead of spans: the derivation needs no syntax.
    fn pendulum(mech: &mut Mechanics, with_bob: bool) -> System<&'static str> {
        let mut sys = System::default();
        let q = mech.arena.new_coord("q");
        sys.coordinates.push((
            Coordinate {
                name: "q".into(),
                initial_value: 0.1,
                initial_speed: 0.0,
            },
            "q's declaration",
        ));
        let n = mech.new_inertial_frame("N").unwrap();
        let nz = mech.unit_vector(n, 2);
        let b = mech.orient_axis(n, &nz, q).unwrap();
        let o = mech.new_fixed_point();
        let x = mech.unit_vector(b, 0);
        let p = mech.locate(o, x);
        if with_bob {
            let m = mech.arena.int(2);
            sys.particles.push((p, m, "the bob"));
        }
        let g = mech.arena.int(-10);
        let gy = mech.unit_vector(n, 1);
        sys.gravity = Some((mech.scale(&gy, g), "gravity"));
        sys
    }

    #[test]
    fn a_system_derives_without_syntax() {
        let mut mech = Mechanics::new();
        let sys = pendulum(&mut mech, true);
        let d = derive(&mut mech, &sys).unwrap();
        let ev = crate::expr::Evaluator::new(&mech.arena, &[d.mass_matrix[0], d.forcing[0]]);
        let v = ev.eval(&crate::expr::Inputs {
            q: &[0.3],
            qd: &[0.0],
            ..Default::default()
        });
        // M = m l², f = −m g l cos q (B.x from N.x by q about N.z).
        assert!((v[0] - 2.0).abs() < 1e-15, "{v:?}");
        assert!((v[1] + 20.0 * 0.3f64.cos()).abs() < 1e-14, "{v:?}");
    }

    #[test]
    fn errors_name_the_item_they_are_about() {
        let mut mech = Mechanics::new();
        let sys = pendulum(&mut mech, false);
        let e = derive(&mut mech, &sys).unwrap_err();
        assert_eq!(e.at, Some("q's declaration"));
        assert!(e.message.contains("has no inertia"), "{}", e.message);
        let e = derive(&mut Mechanics::new(), &System::<&str>::default()).unwrap_err();
        assert_eq!(e.at, None);
    }
}
