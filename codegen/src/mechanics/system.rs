//! What a model is made of, as SymPy's `System` holds it: its coordinates,
//! first-order states and inputs, bodies, energies and loads, parameters,
//! outputs and constraints, and what the picture may draw. The language
//! fills it statement by statement; [`crate::equations`] derives M and f
//! from it; the `Model` is assembled from it.
//!
//! `S` is where each item was declared (a source span, for the language):
//! it is carried so that a derivation error can point at the item, and the
//! mechanics never look inside it.

use super::pathway::Path;
use super::wrapping::Geometry;
use super::{FrameId, PointId, RigidBody, Vector};
use crate::expr::ExprId;
use crate::model::{Constraint, Coordinate, Formulation, ModelInput, Output, Parameter, State};

/// The model's parts, in declaration order.
#[derive(Clone, Debug)]
pub struct System<S> {
    /// Generalized coordinates q_i (symbol index i), where each was declared.
    pub coordinates: Vec<(Coordinate, S)>,
    /// First-order states z_i with their rates ż_i (once given).
    pub states: Vec<StateDecl<S>>,
    pub inputs: Vec<ModelInput>,
    pub parameters: Vec<Parameter>,
    pub outputs: Vec<Output>,
    pub constraints: Vec<Constraint>,
    /// Particles: (point, mass).
    pub particles: Vec<(PointId, ExprId, S)>,
    pub bodies: Vec<(RigidBody, S)>,
    /// Kinetic and potential energy terms the model gives directly.
    pub kinetic: Vec<ExprId>,
    pub potential: Vec<ExprId>,
    /// Uniform gravity (an acceleration vector).
    pub gravity: Option<(Vector, S)>,
    /// Forces at points, torques on frames.
    pub forces: Vec<(PointId, Vector, S)>,
    pub torques: Vec<(FrameId, Vector, S)>,
    /// Linear dampers: (coefficient, length).
    pub dampers: Vec<(ExprId, ExprId)>,
    /// Generalized forces given directly: (coordinate index, Q).
    pub direct_forces: Vec<(u32, ExprId)>,
    /// Forces along paths (muscles, `path_force`): (length, tension).
    pub path_forces: Vec<(ExprId, ExprId)>,
    /// The derivation asked for (`None` inside: automatic), where.
    pub formulation: Option<(Option<Formulation>, S)>,
    /// What the picture draws.
    pub scene: SceneLog,
}

impl<S> Default for System<S> {
    fn default() -> Self {
        System {
            coordinates: Vec::new(),
            states: Vec::new(),
            inputs: Vec::new(),
            parameters: Vec::new(),
            outputs: Vec::new(),
            constraints: Vec::new(),
            particles: Vec::new(),
            bodies: Vec::new(),
            kinetic: Vec::new(),
            potential: Vec::new(),
            gravity: None,
            forces: Vec::new(),
            torques: Vec::new(),
            dampers: Vec::new(),
            direct_forces: Vec::new(),
            path_forces: Vec::new(),
            formulation: None,
            scene: SceneLog::default(),
        }
    }
}

/// A first-order state, its rate once given, and where it was declared.
#[derive(Clone, Debug)]
pub struct StateDecl<S> {
    pub state: State,
    pub rate: Option<ExprId>,
    pub at: S,
}

/// The geometry a model made or measured, kept for its picture.
#[derive(Clone, Debug, Default)]
pub struct SceneLog {
    /// Every muscle path made.
    pub paths: Vec<Path>,
    /// Wrapping surfaces made.
    pub surfaces: Vec<Geometry>,
    /// `pos_from` results, to recognise their magnitudes as distances.
    pub pos_from: Vec<(Vector, PointId, PointId)>,
    /// Distances measured (straight segments).
    pub segments: Vec<(PointId, PointId)>,
    /// Geodesics measured on a surface.
    pub arcs: Vec<(Geometry, PointId, PointId)>,
}

impl<S> System<S> {
    /// The number of generalized coordinates.
    pub fn nq(&self) -> usize {
        self.coordinates.len()
    }
}
