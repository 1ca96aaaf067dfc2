//! The mechanics layer: frames, vectors, points, bodies and loads, built on
//! the expression arena, with SymPy mechanics' definitions.
//!
//! **Invariant:** this layer knows nothing about the model language's syntax;
//! its errors are plain messages that the language attaches to a source span.

// Matrix code reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

pub mod biomechanics;
mod frame;
pub mod pathway;
mod scene;
pub mod system;
pub mod tree;
mod vector;
pub mod wrapping;

use std::collections::HashMap;

use crate::expr::{Arena, ExprId, Func, Symbol};

pub(crate) use frame::Frame;
pub use frame::{FrameId, Mat3};
pub use vector::Vector;

#[derive(Copy, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct PointId(pub(crate) u32);

#[derive(Clone, Debug)]
struct PointData {
    name: String,
    /// The point this one is located from, and the vector from it.
    parent: Option<(PointId, Vector)>,
    /// Fixed points are roots of the point tree, at rest in the inertial frame.
    fixed: bool,
}

/// A rigid body: mass at a centre, inertia about the centre in a body frame.
#[derive(Clone, Debug)]
pub struct RigidBody {
    pub mass: ExprId,
    pub center: PointId,
    pub frame: FrameId,
    /// Inertia dyadic about the centre, in `frame`'s components.
    pub inertia: Mat3,
}

/// An error of the mechanics layer, as a sentence.
#[derive(Clone, Debug, PartialEq)]
pub struct MechError(pub String);

pub type MechResult<T> = Result<T, MechError>;

/// How an orientation was composed: (base frame, unit axis, summed angle).
type Composition = (FrameId, [ExprId; 3], ExprId);

/// All frames and points of one model, with the arena their expressions live in.
#[derive(Clone, Debug, Default)]
pub struct Mechanics {
    pub arena: Arena,
    frames: Vec<Frame>,
    points: Vec<PointData>,
    dcm_cache: HashMap<(FrameId, FrameId), Mat3>,
    /// C^{N←F} and how it was composed: (base frame, axis, summed angle)
    /// with C^{N←F} = C^{N←base} · Rot(axis, angle).
    absolute: HashMap<FrameId, (Mat3, Option<Composition>)>,
    inertial: Option<FrameId>,
}

impl Mechanics {
    pub fn new() -> Mechanics {
        Mechanics::default()
    }

    // ----- frames -----

    pub fn inertial_frame(&self) -> Option<FrameId> {
        self.inertial
    }

    pub fn new_inertial_frame(&mut self, name: &str) -> MechResult<FrameId> {
        if let Some(f) = self.inertial {
            return Err(MechError(format!(
                "the model already has an inertial frame `{}`; orient other frames from it",
                self.frame_name(f)
            )));
        }
        let id = FrameId(self.frames.len() as u32);
        let dcm = frame::identity(&mut self.arena);
        let z = self.arena.zero();
        self.frames.push(Frame {
            name: name.to_string(),
            parent: None,
            dcm,
            omega: [z; 3],
            rotation: None,
        });
        self.inertial = Some(id);
        Ok(id)
    }

    pub fn frame_name(&self, f: FrameId) -> &str {
        &self.frames[f.0 as usize].name
    }

    pub fn set_frame_name(&mut self, f: FrameId, name: &str) {
        let fr = &mut self.frames[f.0 as usize];
        if fr.name.is_empty() {
            fr.name = name.to_string();
        }
    }

    /// A new frame rotated from `parent` by `angle` about `axis` (right-hand
    /// rule), as SymPy's `child.orient_axis(parent, axis, angle)`.
    pub fn orient_axis(
        &mut self,
        parent: FrameId,
        axis: &Vector,
        angle: ExprId,
    ) -> MechResult<FrameId> {
        if axis.is_zero_vector() {
            return Err(MechError("the rotation axis is the zero vector".into()));
        }
        let k = self.express(axis, parent);
        if !k.iter().all(|&c| self.arena.is_parameter_only(c)) {
            // An axis that moves in the parent would need more than q̇·k for ω.
            return Err(MechError(format!(
                "the rotation axis must be fixed in the parent frame `{}`",
                self.frame_name(parent)
            )));
        }
        let k = self.unit_components(k)?;
        let dcm = frame::axis_rotation(&mut self.arena, &k, angle);
        let rate = self.arena.time_derivative(angle);
        let omega = k.map(|c| self.arena.mul2(rate, c));
        let id = FrameId(self.frames.len() as u32);
        self.frames.push(Frame {
            name: String::new(),
            parent: Some(parent),
            dcm,
            omega,
            rotation: Some((k, angle)),
        });
        Ok(id)
    }

    /// Body-fixed rotations: about the parent's first axis, then the new
    /// frame's second, then the newer frame's third (`"XYZ"`, `"ZXZ"`, …).
    pub fn orient_body_fixed(
        &mut self,
        parent: FrameId,
        angles: [ExprId; 3],
        order: &str,
    ) -> MechResult<FrameId> {
        let axes: Vec<usize> = order
            .chars()
            .map(|c| match c.to_ascii_uppercase() {
                'X' | '1' => Ok(0),
                'Y' | '2' => Ok(1),
                'Z' | '3' => Ok(2),
                _ => Err(MechError(format!(
                    "rotation order `{order}` must use the letters X, Y, Z or digits 1, 2, 3"
                ))),
            })
            .collect::<MechResult<_>>()?;
        if axes.len() != 3 || axes[0] == axes[1] || axes[1] == axes[2] {
            return Err(MechError(format!(
                "rotation order `{order}` must name three axes with no axis twice in a row"
            )));
        }
        let mut f = parent;
        for (axis, angle) in axes.into_iter().zip(angles) {
            let (z, o) = (self.arena.zero(), self.arena.one());
            let mut c = [z; 3];
            c[axis] = o;
            let v = Vector::in_frame(f, c);
            f = self.orient_axis(f, &v, angle)?;
        }
        Ok(f)
    }

    /// The unit vectors x, y, z of a frame.
    pub fn unit_vector(&mut self, f: FrameId, axis: usize) -> Vector {
        let (z, o) = (self.arena.zero(), self.arena.one());
        let mut c = [z; 3];
        c[axis] = o;
        Vector::in_frame(f, c)
    }

    fn ancestors(&self, f: FrameId) -> Vec<FrameId> {
        let mut out = vec![f];
        let mut cur = f;
        while let Some(p) = self.frames[cur.0 as usize].parent {
            out.push(p);
            cur = p;
        }
        out
    }

    /// C^{root←f} along the path from `f` up to `root` (an ancestor of `f`).
    fn dcm_to_ancestor(&mut self, f: FrameId, root: FrameId) -> Mat3 {
        let mut m = frame::identity(&mut self.arena);
        let mut cur = f;
        while cur != root {
            let fr = self.frames[cur.0 as usize].clone();
            m = frame::matmul(&mut self.arena, &fr.dcm, &m);
            cur = fr.parent.expect("root is an ancestor");
        }
        m
    }

    /// C^{N←f}, the orientation of `f` in the inertial frame, composed from
    /// the root down so that the frames of a chain share their products
    /// (each entry a [`Arena::group`]). A rotation about the same axis as
    /// its parent's composes with it into one rotation by the summed angle,
    /// so a planar chain of relative angles costs one sin/cos pair a link.
    pub fn absolute_rotation(&mut self, f: FrameId) -> Mat3 {
        if let Some((m, _)) = self.absolute.get(&f) {
            return *m;
        }
        let mut path = self.ancestors(f);
        path.reverse();
        for g in path {
            if self.absolute.contains_key(&g) {
                continue;
            }
            let fr = self.frames[g.0 as usize].clone();
            let (Some(p), Some((k, theta))) = (fr.parent, fr.rotation) else {
                let id = frame::identity(&mut self.arena);
                self.absolute.insert(g, (id, None));
                continue;
            };
            let (base, angle) = match self.absolute[&p].1 {
                Some((b, kp, tp)) if kp == k => {
                    let s = self.arena.add2(tp, theta);
                    (b, self.arena.group(s))
                }
                _ => (p, theta),
            };
            let r = frame::axis_rotation(&mut self.arena, &k, angle);
            let rb = self.absolute[&base].0;
            let m = frame::matmul(&mut self.arena, &rb, &r);
            let m = m.map(|row| row.map(|c| self.arena.group(c)));
            self.absolute.insert(g, (m, Some((base, k, angle))));
        }
        self.absolute[&f].0
    }

    /// C^{to←from}: multiplies `from`-components into `to`-components.
    pub fn dcm(&mut self, to: FrameId, from: FrameId) -> Mat3 {
        if to == from {
            return frame::identity(&mut self.arena);
        }
        if let Some(m) = self.dcm_cache.get(&(to, from)) {
            return *m;
        }
        if Some(to) == self.inertial {
            let m = self.absolute_rotation(from);
            self.dcm_cache.insert((to, from), m);
            return m;
        }
        let up_from = self.ancestors(from);
        let up_to = self.ancestors(to);
        // Frames all descend from the one inertial frame, so a common
        // ancestor always exists.
        let common = *up_from
            .iter()
            .find(|f| up_to.contains(f))
            .expect("frames share a root");
        let c_from = self.dcm_to_ancestor(from, common);
        let c_to = self.dcm_to_ancestor(to, common);
        let m = frame::matmul(&mut self.arena, &frame::transpose(&c_to), &c_from);
        self.dcm_cache.insert((to, from), m);
        m
    }

    /// The components of `v` in frame `f`.
    pub fn express(&mut self, v: &Vector, f: FrameId) -> [ExprId; 3] {
        let z = self.arena.zero();
        let mut acc = [vec![], vec![], vec![]];
        for (g, c) in v.terms.clone() {
            let m = self.dcm(f, g);
            let r = frame::matvec(&mut self.arena, &m, &c);
            for k in 0..3 {
                acc[k].push(r[k]);
            }
        }
        let mut out = [z; 3];
        for k in 0..3 {
            out[k] = self.arena.add(&acc[k]);
        }
        out
    }

    /// ω of frame `f` relative to frame `rel`.
    pub fn ang_vel(&mut self, f: FrameId, rel: FrameId) -> Vector {
        let absolute = |m: &mut Mechanics, g: FrameId| -> Vector {
            let mut v = Vector::zero();
            let mut cur = g;
            while let Some(p) = m.frames[cur.0 as usize].parent {
                let w = Vector::in_frame(p, m.frames[cur.0 as usize].omega);
                v = m.add(&v, &w);
                cur = p;
            }
            v
        };
        let wf = absolute(self, f);
        let wr = absolute(self, rel);
        self.sub(&wf, &wr)
    }

    // ----- vector algebra -----

    /// The vector with components `c` in frame `f` (zero parts dropped).
    pub fn vector_in(&mut self, f: FrameId, c: [ExprId; 3]) -> Vector {
        self.normalize_terms(vec![(f, c)])
    }

    /// An inertia dyadic given in frame `from`, re-expressed in frame `to`:
    /// Cᵀ I C with C = C^{from←to}.
    pub fn inertia_in(&mut self, m: &Mat3, from: FrameId, to: FrameId) -> Mat3 {
        let c = self.dcm(from, to);
        let ct = frame::transpose(&c);
        let t = frame::matmul(&mut self.arena, &ct, m);
        frame::matmul(&mut self.arena, &t, &c)
    }

    fn normalize_terms(&mut self, mut terms: Vec<(FrameId, [ExprId; 3])>) -> Vector {
        terms.sort_by_key(|t| t.0);
        let mut out: Vec<(FrameId, [ExprId; 3])> = Vec::new();
        for (f, c) in terms {
            match out.last_mut() {
                Some((g, acc)) if *g == f => {
                    for k in 0..3 {
                        acc[k] = self.arena.add2(acc[k], c[k]);
                    }
                }
                _ => out.push((f, c)),
            }
        }
        out.retain(|(_, c)| c.iter().any(|&x| !self.arena.is_zero(x)));
        Vector { terms: out }
    }

    pub fn add(&mut self, a: &Vector, b: &Vector) -> Vector {
        let terms = a.terms.iter().chain(&b.terms).cloned().collect();
        self.normalize_terms(terms)
    }

    pub fn sub(&mut self, a: &Vector, b: &Vector) -> Vector {
        let nb = self.neg(b);
        self.add(a, &nb)
    }

    pub fn neg(&mut self, a: &Vector) -> Vector {
        let m1 = self.arena.int(-1);
        self.scale(a, m1)
    }

    pub fn scale(&mut self, a: &Vector, s: ExprId) -> Vector {
        let terms = a
            .terms
            .iter()
            .map(|(f, c)| (*f, c.map(|x| self.arena.mul2(s, x))))
            .collect();
        self.normalize_terms(terms)
    }

    pub fn dot(&mut self, a: &Vector, b: &Vector) -> ExprId {
        let (na, nb) = (a.terms.len(), b.terms.len());
        if let Some(n) = self.inertial
            && na * nb > na + nb + 2
        {
            // Vectors spread over many frames (a chain's tip from its root):
            // one common frame costs na + nb re-expressions, not na·nb.
            let ca = self.express(a, n);
            let cb = self.express(b, n);
            let terms: Vec<ExprId> = (0..3).map(|k| self.arena.mul2(ca[k], cb[k])).collect();
            return self.arena.add(&terms);
        }
        let mut terms = Vec::new();
        for (fa, ca) in a.terms.clone() {
            let cb = self.express(b, fa);
            for k in 0..3 {
                terms.push(self.arena.mul2(ca[k], cb[k]));
            }
        }
        self.arena.add(&terms)
    }

    pub fn cross(&mut self, a: &Vector, b: &Vector) -> Vector {
        let mut terms = Vec::new();
        for (fa, x) in a.terms.clone() {
            let y = self.express(b, fa);
            let ar = &mut self.arena;
            let c = |ar: &mut Arena, i: usize, j: usize| {
                let p = ar.mul2(x[i], y[j]);
                let q = ar.mul2(x[j], y[i]);
                ar.sub(p, q)
            };
            let comps = [c(ar, 1, 2), c(ar, 2, 0), c(ar, 0, 1)];
            terms.push((fa, comps));
        }
        self.normalize_terms(terms)
    }

    pub fn magnitude(&mut self, a: &Vector) -> ExprId {
        let d = self.dot(a, a);
        self.arena.sqrt(d)
    }

    pub fn normalize(&mut self, a: &Vector) -> MechResult<Vector> {
        if a.is_zero_vector() {
            return Err(MechError("cannot normalize the zero vector".into()));
        }
        let m = self.magnitude(a);
        let r = self.arena.recip(m);
        Ok(self.scale(a, r))
    }

    fn unit_components(&mut self, k: [ExprId; 3]) -> MechResult<[ExprId; 3]> {
        let sq: Vec<ExprId> = k.iter().map(|&x| self.arena.powi(x, 2)).collect();
        let n2 = self.arena.add(&sq);
        if self.arena.is_zero(n2) {
            return Err(MechError("the rotation axis is the zero vector".into()));
        }
        if n2 == self.arena.one() {
            return Ok(k);
        }
        let n = self.arena.sqrt(n2);
        let r = self.arena.recip(n);
        Ok(k.map(|x| self.arena.mul2(x, r)))
    }

    /// The time derivative of `v` as seen from frame `f`:
    /// Σ (ċ in its frame G) + ω_G/f × (c in G).
    pub fn dt(&mut self, v: &Vector, f: FrameId) -> Vector {
        let mut out = Vector::zero();
        for (g, c) in v.terms.clone() {
            let cd = c.map(|x| self.arena.time_derivative(x));
            let part = Vector::in_frame(g, cd);
            out = self.add(&out, &part);
            if g != f {
                let w = self.ang_vel(g, f);
                if !w.is_zero_vector() {
                    let cv = Vector::in_frame(g, c);
                    let rot = self.cross(&w, &cv);
                    out = self.add(&out, &rot);
                }
            }
        }
        out
    }

    /// ∂v/∂s componentwise (frames held fixed), e.g. a partial velocity.
    pub fn partial(&mut self, v: &Vector, s: Symbol) -> Vector {
        let terms = v
            .terms
            .iter()
            .map(|(f, c)| (*f, c.map(|x| self.arena.diff(x, s))))
            .collect();
        self.normalize_terms(terms)
    }

    // ----- points -----

    pub fn new_fixed_point(&mut self) -> PointId {
        self.push_point(PointData {
            name: String::new(),
            parent: None,
            fixed: true,
        })
    }

    /// A point whose location is set later with `set_pos`.
    pub fn new_free_point(&mut self) -> PointId {
        self.push_point(PointData {
            name: String::new(),
            parent: None,
            fixed: false,
        })
    }

    fn push_point(&mut self, p: PointData) -> PointId {
        let id = PointId(self.points.len() as u32);
        self.points.push(p);
        id
    }

    pub fn point_name(&self, p: PointId) -> &str {
        &self.points[p.0 as usize].name
    }

    pub fn set_point_name(&mut self, p: PointId, name: &str) {
        let pd = &mut self.points[p.0 as usize];
        if pd.name.is_empty() {
            pd.name = name.to_string();
        }
    }

    /// A new point at `from + v`.
    pub fn locate(&mut self, from: PointId, v: Vector) -> PointId {
        self.push_point(PointData {
            name: String::new(),
            parent: Some((from, v)),
            fixed: false,
        })
    }

    /// Places a free point at `from + v` (SymPy's `set_pos`).
    pub fn set_pos(&mut self, p: PointId, from: PointId, v: Vector) -> MechResult<()> {
        if p == from {
            return Err(MechError("a point cannot be located from itself".into()));
        }
        let pd = &self.points[p.0 as usize];
        if pd.fixed {
            return Err(MechError(format!(
                "`{}` is a fixed point; it cannot be moved",
                pd.name
            )));
        }
        if pd.parent.is_some() {
            return Err(MechError(format!("`{}` is already located", pd.name)));
        }
        if self.point_path(from).contains(&p) {
            return Err(MechError(
                "locating this point would make a cycle of locations".into(),
            ));
        }
        self.points[p.0 as usize].parent = Some((from, v));
        Ok(())
    }

    fn point_path(&self, p: PointId) -> Vec<PointId> {
        let mut out = vec![p];
        let mut cur = p;
        while let Some((q, _)) = &self.points[cur.0 as usize].parent {
            out.push(*q);
            cur = *q;
        }
        out
    }

    fn pos_to_ancestor(&mut self, p: PointId, anc: PointId) -> Vector {
        let mut v = Vector::zero();
        let mut cur = p;
        while cur != anc {
            let (q, w) = self.points[cur.0 as usize]
                .parent
                .clone()
                .expect("ancestor on path");
            v = self.add(&v, &w);
            cur = q;
        }
        v
    }

    /// The position of `p` relative to `from`.
    pub fn pos_from(&mut self, p: PointId, from: PointId) -> MechResult<Vector> {
        let up_p = self.point_path(p);
        let up_q = self.point_path(from);
        let Some(common) = up_p.iter().find(|x| up_q.contains(x)).copied() else {
            let root = |m: &Mechanics, path: &[PointId]| {
                let r = *path.last().expect("path holds the point");
                let pd = &m.points[r.0 as usize];
                if pd.fixed {
                    String::new()
                } else {
                    format!(" (`{}` was never located)", m.point_name(r))
                }
            };
            return Err(MechError(format!(
                "no path of locations joins `{}` and `{}`{}{}",
                self.point_name(p),
                self.point_name(from),
                root(self, &up_p),
                root(self, &up_q)
            )));
        };
        let a = self.pos_to_ancestor(p, common);
        let b = self.pos_to_ancestor(from, common);
        Ok(self.sub(&a, &b))
    }

    /// The fixed point `p` is located from, if any.
    fn fixed_root(&self, p: PointId) -> MechResult<PointId> {
        let r = *self.point_path(p).last().expect("path holds the point");
        if self.points[r.0 as usize].fixed {
            Ok(r)
        } else {
            Err(MechError(format!(
                "`{}` has no path to a fixed point (`{}` was never located)",
                self.point_name(p),
                self.point_name(r)
            )))
        }
    }

    /// The velocity of `p` in the inertial frame, by differentiating its
    /// position from a fixed point.
    pub fn vel(&mut self, p: PointId, f: FrameId) -> MechResult<Vector> {
        if Some(f) != self.inertial {
            return Err(MechError(format!(
                "velocities are taken in the inertial frame; for frame `{}` use `pos_from(..).dt({})`",
                self.frame_name(f),
                self.frame_name(f)
            )));
        }
        let root = self.fixed_root(p)?;
        let r = self.pos_from(p, root)?;
        Ok(self.dt(&r, f))
    }

    /// The position of `p` from the fixed point it hangs from.
    pub fn pos_from_fixed(&mut self, p: PointId) -> MechResult<Vector> {
        let root = self.fixed_root(p)?;
        self.pos_from(p, root)
    }

    // ----- energies -----

    /// ½ m v·v in the inertial frame.
    pub fn particle_kinetic_energy(
        &mut self,
        p: PointId,
        m: ExprId,
        n: FrameId,
    ) -> MechResult<ExprId> {
        let v = self.vel(p, n)?;
        let v2 = self.dot(&v, &v);
        let h = self.arena.rational(crate::expr::Rational::HALF);
        Ok(self.arena.mul(&[h, m, v2]))
    }

    /// ½ m v·v + ½ ω·(I ω), ω in the body frame.
    pub fn body_kinetic_energy(&mut self, b: &RigidBody, n: FrameId) -> MechResult<ExprId> {
        let trans = self.particle_kinetic_energy(b.center, b.mass, n)?;
        let w = self.ang_vel(b.frame, n);
        let wc = self.express(&w, b.frame);
        let iw = frame::matvec(&mut self.arena, &b.inertia, &wc);
        let terms: Vec<ExprId> = (0..3).map(|k| self.arena.mul2(wc[k], iw[k])).collect();
        let wiw = self.arena.add(&terms);
        let h = self.arena.rational(crate::expr::Rational::HALF);
        let rot = self.arena.mul2(h, wiw);
        Ok(self.arena.add2(trans, rot))
    }

    pub fn func(&mut self, f: Func, x: ExprId) -> ExprId {
        self.arena.func(f, x)
    }
}
