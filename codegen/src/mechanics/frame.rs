//! Reference frames: a tree of orientations with direction cosine matrices
//! and angular velocities, SymPy's conventions.

// Matrix code reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use crate::expr::{Arena, ExprId};

/// A 3×3 matrix of expressions, row-major.
pub type Mat3 = [[ExprId; 3]; 3];

#[derive(Copy, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct FrameId(pub(crate) u32);

#[derive(Clone, Debug)]
pub(crate) struct Frame {
    pub name: String,
    pub parent: Option<FrameId>,
    /// C^{parent←self}: column j holds this frame's j-th unit vector in the
    /// parent's components (SymPy's `parent.dcm(self)`).
    pub dcm: Mat3,
    /// ω of this frame relative to its parent, in the parent's components.
    pub omega: [ExprId; 3],
    /// The rotation that made it from its parent: the unit axis (in the
    /// parent's components, which equal this frame's) and the angle.
    pub rotation: Option<([ExprId; 3], ExprId)>,
}

pub(crate) fn identity(a: &mut Arena) -> Mat3 {
    let (z, o) = (a.zero(), a.one());
    [[o, z, z], [z, o, z], [z, z, o]]
}

pub(crate) fn matmul(a: &mut Arena, x: &Mat3, y: &Mat3) -> Mat3 {
    let z = a.zero();
    let mut out = [[z; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, cell) in row.iter_mut().enumerate() {
            let terms: Vec<ExprId> = (0..3).map(|k| a.mul2(x[i][k], y[k][j])).collect();
            *cell = a.add(&terms);
        }
    }
    out
}

pub(crate) fn transpose(m: &Mat3) -> Mat3 {
    let mut t = *m;
    for (i, row) in t.iter_mut().enumerate() {
        for (j, cell) in row.iter_mut().enumerate() {
            *cell = m[j][i];
        }
    }
    t
}

pub(crate) fn matvec(a: &mut Arena, m: &Mat3, v: &[ExprId; 3]) -> [ExprId; 3] {
    let mut out = [a.zero(); 3];
    for (i, o) in out.iter_mut().enumerate() {
        let terms: Vec<ExprId> = (0..3).map(|k| a.mul2(m[i][k], v[k])).collect();
        *o = a.add(&terms);
    }
    out
}

/// The rotation by `angle` about the unit axis `k`, Rodrigues' formula:
/// C = cos·I + (1 − cos)·k kᵀ + sin·[k]×. Its columns are the rotated
/// frame's unit vectors in the parent frame, as in SymPy's `orient_axis`.
pub(crate) fn axis_rotation(a: &mut Arena, k: &[ExprId; 3], angle: ExprId) -> Mat3 {
    use crate::expr::Func;
    let c = a.func(Func::Cos, angle);
    let s = a.func(Func::Sin, angle);
    let one = a.one();
    let omc = a.sub(one, c);
    let z = a.zero();
    let cross = [
        [z, a.neg(k[2]), k[1]],
        [k[2], z, a.neg(k[0])],
        [a.neg(k[1]), k[0], z],
    ];
    let mut m = [[z; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            let diag = if i == j { c } else { z };
            let outer = a.mul(&[omc, k[i], k[j]]);
            let skew = a.mul2(s, cross[i][j]);
            m[i][j] = a.add(&[diag, outer, skew]);
        }
    }
    m
}
