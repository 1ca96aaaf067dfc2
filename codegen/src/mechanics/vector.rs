//! Vectors as sums of components in frames, like SymPy's `Vector`: a vector
//! keeps each part in the frame it was written in, and is re-expressed only
//! when an operation needs a common frame. That keeps body-fixed terms short.

use crate::expr::ExprId;

use super::FrameId;

/// Σ over frames F of c_F · (F.x, F.y, F.z). Terms are kept sorted by frame
/// and merged, so a frame appears at most once.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Vector {
    pub(crate) terms: Vec<(FrameId, [ExprId; 3])>,
}

impl Vector {
    pub fn zero() -> Vector {
        Vector::default()
    }

    pub fn in_frame(f: FrameId, c: [ExprId; 3]) -> Vector {
        Vector {
            terms: vec![(f, c)],
        }
    }

    pub fn is_zero_vector(&self) -> bool {
        self.terms.is_empty()
    }

    /// Every component expression, frame by frame.
    pub fn components(&self) -> impl Iterator<Item = ExprId> + '_ {
        self.terms.iter().flat_map(|(_, c)| c.iter().copied())
    }
}
