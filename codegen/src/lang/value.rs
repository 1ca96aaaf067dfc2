//! Values the model language computes with.

use crate::expr::ExprId;
use crate::mechanics::{FrameId, Mat3, PointId, Vector, wrapping::Geometry};

/// A condition `expr > 0`, `expr ≥ 0` or `expr = 0`, for constraints.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CondKind {
    Positive,
    NonNegative,
    Zero,
}

#[derive(Clone, Debug)]
pub enum Value {
    Scalar(ExprId),
    Vector(Vector),
    /// Three components with no frame yet (`[1, 2, 3]`, a vector parameter).
    Triple([ExprId; 3]),
    Frame(FrameId),
    Point(PointId),
    Geometry(Box<Geometry>),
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
            Value::Geometry(g) => match **g {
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
