//! Values the model language computes with.

use crate::expr::ExprId;
use crate::mechanics::pathway::{Obstacle, Path};
use crate::mechanics::{FrameId, Mat3, PointId, Vector, wrapping::Geometry};
use proc_macro2::Span;

pub use crate::model::CondKind;

#[derive(Clone, Debug)]
pub enum Value {
    Scalar(ExprId),
    Vector(Vector),
    /// Three components with no frame yet (`[1, 2, 3]`, a vector parameter).
    Triple([ExprId; 3]),
    Frame(FrameId),
    Point(PointId),
    /// A wrapping surface, with the side a path must pass it on, if set.
    Geometry(Box<Obstacle>),
    /// A path between two points (`LinearPathway::new`, `obstacle.wrap`,
    /// `Pathway::new(A)…to(B)`).
    Path(Box<Path>),
    /// `Pathway::new(A)` and its `via`/`around` calls so far.
    PathBuilder(Box<PathBuilder>),
    /// An activation model (`FirstOrderActivationDeGroote2016::…`).
    Activation(Box<super::muscles::Activation>),
    /// A musculotendon being configured (`MusculotendonDeGroote2016::…`).
    Muscle(Box<super::muscles::Muscle>),
    Inertia(FrameId, Mat3),
    Condition(ExprId, CondKind),
    Str(String),
    Tuple(Vec<Value>),
    Unit,
    /// The value of a `let` whose right-hand side had an error: using it
    /// fails silently, so one mistake is reported once.
    Poisoned,
}

impl Value {
    /// The kind's name, as error messages say it.
    pub fn kind(&self) -> &'static str {
        match self {
            Value::Scalar(_) => "a scalar",
            Value::Vector(_) => "a vector",
            Value::Triple(_) => "a 3-tuple of components (no frame)",
            Value::Frame(_) => "a reference frame",
            Value::Point(_) => "a point",
            Value::Path(_) => "a path",
            Value::PathBuilder(_) => "an unfinished pathway (end it with `.to(B)`)",
            Value::Activation(_) => "an activation model",
            Value::Muscle(_) => "a musculotendon",
            Value::Geometry(g) => match g.geometry {
                Geometry::Sphere { .. } => "a WrappingSphere",
                Geometry::Cylinder { .. } => "a WrappingCylinder",
            },
            Value::Inertia(..) => "an inertia dyadic",
            Value::Condition(..) => "a condition",
            Value::Str(_) => "a string",
            Value::Tuple(_) => "a tuple",
            Value::Unit => "nothing (a statement)",
            Value::Poisoned => "an erroneous value",
        }
    }
}

/// A chain of via points and obstacles being built, from its first point.
#[derive(Clone, Debug)]
pub struct PathBuilder {
    /// The finished stretches so far.
    pub parts: Vec<Path>,
    /// Where the next stretch starts.
    pub last: PointId,
    /// An obstacle the next stretch wraps, and where it was given.
    pub pending: Option<(Obstacle, Span)>,
}
