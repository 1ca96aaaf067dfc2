//! Muscle pathways: straight segments, true wraps over spheres and
//! cylinders (tangent points, contact switching, a prescribed side) and
//! chains of via points, all as closed-form expressions.
//!
//! **Invariant:** every expression built here is total: for any finite
//! state each operation gets a valid argument (no square root of a
//! negative, no 0/0, in the branch taken or not, nor in any derivative),
//! so generated code never raises an FP exception from a branch a `select`
//! discards. Arguments that are only meaningful in one branch are guarded
//! by [`Mechanics::guarded`] (a harmless 1 elsewhere) rather than relying on
//! lazy evaluation.

use crate::expr::{ExprId, Func};

use super::wrapping::Geometry;
use super::{MechError, MechResult, Mechanics, PointId, Vector};

/// An obstacle a path wraps: a surface and, optionally, the side it must
/// pass on (OpenSim's quadrant).
#[derive(Clone, Debug, PartialEq)]
pub struct Obstacle {
    pub geometry: Geometry,
    /// The path may not cross the half-line (half-plane through the axis,
    /// for a cylinder) from the centre in the direction −`side`: it wraps
    /// round the side `side` points to. `None`: the shorter side.
    pub side: Option<Vector>,
}

/// A path from one point to another: what a muscle or a path force
/// follows.
#[derive(Clone, Debug)]
pub struct Path {
    pub length: ExprId,
    pub pieces: Vec<Piece>,
}

/// One stretch of a [`Path`].
#[derive(Clone, Debug)]
pub enum Piece {
    Straight(PointId, PointId),
    Wrap(Box<Wrap>),
}

/// The shortest path between two points that does not enter an obstacle.
#[derive(Clone, Debug)]
pub struct Wrap {
    pub obstacle: Obstacle,
    pub from: PointId,
    pub to: PointId,
    pub length: ExprId,
    /// The tangent points, T1 nearest `from`; while the path is straight
    /// both are the point of the segment nearest the centre (the axis).
    pub t1: PointId,
    pub t2: PointId,
    /// 1 while in contact, 0 while straight.
    pub wraps: ExprId,
    /// The length on the surface (0 while straight).
    pub arc_length: ExprId,
    /// For pictures: the arc from T1 to T2 turns by `sweep` radians about
    /// the unit `axis` through the centre (0 while straight).
    pub axis: Vector,
    pub sweep: ExprId,
}

impl Path {
    pub fn wraps(&self) -> impl Iterator<Item = &Wrap> {
        self.pieces.iter().filter_map(|p| match p {
            Piece::Wrap(w) => Some(&**w),
            Piece::Straight(..) => None,
        })
    }
}

impl Mechanics {
    /// `x` where `cond > 0`, else 1: an argument made safe for the branch
    /// in which it is not used.
    pub fn guarded(&mut self, cond: ExprId, x: ExprId) -> ExprId {
        let one = self.arena.one();
        self.arena.select(cond, x, one)
    }

    /// √x for x > 0, else 0; its derivatives are finite everywhere too.
    pub fn guarded_sqrt(&mut self, x: ExprId) -> ExprId {
        // √(k x²) is √k |x|: no root, and |x| is finite with its derivative.
        let plain = self.arena.sqrt(x);
        if !matches!(self.arena.node(plain), crate::expr::Node::Pow(..)) {
            return plain;
        }
        let g = self.guarded(x, x);
        let r = self.arena.sqrt(g);
        let z = self.arena.zero();
        self.arena.select(x, r, z)
    }

    /// |v|, with zero (and zero derivatives) at v = 0 instead of 0/0.
    pub fn guarded_magnitude(&mut self, v: &Vector) -> ExprId {
        let vv = self.dot(v, v);
        self.guarded_sqrt(vv)
    }

    /// A positive condition for `a > 0 and b > 0`.
    fn both_positive(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.arena.select(a, b, a)
    }

    /// ±1: the sign of `x`, −1 at 0.
    fn sign(&mut self, x: ExprId) -> ExprId {
        let one = self.arena.one();
        let m1 = self.arena.int(-1);
        self.arena.select(x, one, m1)
    }

    /// The straight path from `a` to `b`.
    pub fn straight_path(&mut self, a: PointId, b: PointId) -> MechResult<Path> {
        let d = self.pos_from(b, a)?;
        Ok(Path {
            length: self.guarded_magnitude(&d),
            pieces: vec![Piece::Straight(a, b)],
        })
    }

    /// Joins paths end to end (each ends where the next begins).
    pub fn chain_paths(&mut self, parts: Vec<Path>) -> Path {
        let lengths: Vec<ExprId> = parts.iter().map(|p| p.length).collect();
        Path {
            length: self.arena.add(&lengths),
            pieces: parts.into_iter().flat_map(|p| p.pieces).collect(),
        }
    }

    /// The shortest path from `a` to `b` that does not enter `obstacle`,
    /// in closed form: the straight segment while it misses the obstacle
    /// (or an end is inside it), else two tangent segments joined by the
    /// surface geodesic.
    pub fn wrap_path(&mut self, obstacle: &Obstacle, a: PointId, b: PointId) -> MechResult<Path> {
        let wrap = match obstacle.geometry.clone() {
            Geometry::Sphere { radius, center } => {
                self.wrap_sphere(obstacle, radius, center, a, b)?
            }
            Geometry::Cylinder {
                radius,
                center,
                axis,
            } => self.wrap_cylinder(obstacle, radius, center, &axis, a, b)?,
        };
        Ok(Path {
            length: wrap.length,
            pieces: vec![Piece::Wrap(Box::new(wrap))],
        })
    }

    fn wrap_sphere(
        &mut self,
        obstacle: &Obstacle,
        radius: ExprId,
        center: PointId,
        pa: PointId,
        pb: PointId,
    ) -> MechResult<Wrap> {
        let n_frame = self.inertial_frame().ok_or_else(|| {
            MechError(
                "wrapping needs an inertial frame: `let N = ReferenceFrame::inertial();`".into(),
            )
        })?;
        let a = self.pos_from(pa, center)?;
        let b = self.pos_from(pb, center)?;
        let aa = self.dot(&a, &a);
        let bb = self.dot(&b, &b);
        let ab = self.dot(&a, &b);
        let rr = self.arena.powi(radius, 2);
        let da = self.arena.sub(aa, rr);
        let db = self.arena.sub(bb, rr);
        let outside = self.both_positive(da, db);
        // Tangent segment lengths and the angles they subtend at the centre.
        let la = self.guarded_sqrt(da);
        let lb = self.guarded_sqrt(db);
        let alpha = self.arena.atan2(la, radius);
        let beta = self.arena.atan2(lb, radius);
        // The plane of A, B and the centre: normal m = a × b.
        let m = self.cross(&a, &b);
        let mm = self.dot(&m, &m);
        let n = self.guarded_sqrt(mm);
        let ab_g = self.guarded(outside, ab);
        let gamma = self.arena.atan2(n, ab_g);
        let m_hat = self.plane_normal(&m, mm, n, &a, n_frame);
        // The angle swept from a to b, and its direction about m̂.
        let (sweep_abs, direction) = match &obstacle.side {
            None => (gamma, self.arena.one()),
            Some(s) => {
                // In-plane angles measured from the side vector, about m̂:
                // the admissible way round never crosses ψ = ±π.
                let psi = |me: &mut Mechanics, x: &Vector| {
                    let sx = me.cross(s, x);
                    let y = me.dot(&sx, &m_hat);
                    let xx = me.dot(s, x);
                    me.arena.atan2(y, xx)
                };
                let pa_ = psi(self, &a);
                let pb_ = psi(self, &b);
                let d = self.arena.sub(pb_, pa_);
                let abs_d = self.arena.func(Func::Abs, d);
                let dir = self.sign(d);
                // A side vector normal to the plane says nothing: shorter side.
                let ss = self.dot(s, s);
                let sm = self.dot(s, &m_hat);
                let sm2 = self.arena.powi(sm, 2);
                let in_plane = self.arena.sub(ss, sm2);
                let tol = self.arena.float(1e-24);
                let tol_ss = self.arena.mul2(tol, ss);
                let ok = self.arena.sub(in_plane, tol_ss);
                let one = self.arena.one();
                (
                    self.arena.select(ok, abs_d, gamma),
                    self.arena.select(ok, dir, one),
                )
            }
        };
        let ab_sum = self.arena.add2(alpha, beta);
        let wrapped_angle = self.arena.sub(sweep_abs, ab_sum);
        let m1 = self.arena.int(-1);
        let contact = self.arena.select(outside, wrapped_angle, m1);
        let arc = self.arena.mul2(radius, wrapped_angle);
        let wrap_len = self.arena.add(&[la, lb, arc]);
        let d = self.sub(&b, &a);
        let straight = self.guarded_magnitude(&d);
        let length = self.arena.select(contact, wrap_len, straight);
        let zero = self.arena.zero();
        let one = self.arena.one();
        let arc_length = self.arena.select(contact, arc, zero);
        let wraps = self.arena.select(contact, one, zero);
        // Tangent points: T1 = C + (R²/|a|²) a + σ (R l_a/|a|²) m̂ × a, and
        // T2 likewise from b turning back; the nearest point of the segment
        // to the centre while straight.
        let axis = self.scale(&m_hat, direction);
        let aa_g = self.guarded(outside, aa);
        let bb_g = self.guarded(outside, bb);
        let t1 = self.tangent_offset(&axis, &a, radius, la, aa_g, false);
        let t2 = self.tangent_offset(&axis, &b, radius, lb, bb_g, true);
        let near = self.nearest_on_segment(&a, &b, None);
        let (t1, t2) = self.choose_points(contact, center, &t1, &t2, &near, n_frame);
        let sweep = self.arena.select(contact, wrapped_angle, zero);
        Ok(Wrap {
            obstacle: obstacle.clone(),
            from: pa,
            to: pb,
            length,
            t1,
            t2,
            wraps,
            arc_length,
            axis,
            sweep,
        })
    }

    /// m / |m|, or a unit vector normal to `a` where m = 0 (A, the centre
    /// and B collinear: every plane through them is a shortest one).
    fn plane_normal(
        &mut self,
        m: &Vector,
        mm: ExprId,
        n: ExprId,
        a: &Vector,
        n_frame: super::FrameId,
    ) -> Vector {
        let mc = self.express(m, n_frame);
        let n_g = self.guarded(mm, n);
        let inv = self.arena.recip(n_g);
        let ex = self.unit_vector(n_frame, 0);
        let ey = self.unit_vector(n_frame, 1);
        let fx = self.cross(a, &ex);
        let fy = self.cross(a, &ey);
        let fxx = self.dot(&fx, &fx);
        let fyy = self.dot(&fy, &fy);
        let fxc = self.express(&fx, n_frame);
        let fyc = self.express(&fy, n_frame);
        let fx_n = self.guarded_sqrt(fxx);
        let fy_n = self.guarded_sqrt(fyy);
        let fx_g = self.guarded(fxx, fx_n);
        let fy_g = self.guarded(fyy, fy_n);
        let ix = self.arena.recip(fx_g);
        let iy = self.arena.recip(fy_g);
        let mut out = [self.arena.zero(); 3];
        for k in 0..3 {
            let main = self.arena.mul2(mc[k], inv);
            let bx = self.arena.mul2(fxc[k], ix);
            let by = self.arena.mul2(fyc[k], iy);
            let fallback = self.arena.select(fxx, bx, by);
            out[k] = self.arena.select(mm, main, fallback);
        }
        self.vector_in(n_frame, out)
    }

    /// (R²/|x|²) x ± (R l/|x|²) (axis × x): a tangent point from the
    /// centre, turning towards the other end about `axis` (`back`: from
    /// the far end, turning back).
    fn tangent_offset(
        &mut self,
        axis: &Vector,
        x: &Vector,
        radius: ExprId,
        l: ExprId,
        xx: ExprId,
        back: bool,
    ) -> Vector {
        let rr = self.arena.powi(radius, 2);
        let inv = self.arena.recip(xx);
        let radial = self.arena.mul2(rr, inv);
        let mut turn = self.arena.mul(&[radius, l, inv]);
        if back {
            turn = self.arena.neg(turn);
        }
        let ax = self.cross(axis, x);
        let p1 = self.scale(x, radial);
        let p2 = self.scale(&ax, turn);
        self.add(&p1, &p2)
    }

    /// The point of segment a→b (relative to the centre) nearest the
    /// centre, or nearest the axis `u` when given; relative to the centre.
    fn nearest_on_segment(&mut self, a: &Vector, b: &Vector, u: Option<&Vector>) -> Vector {
        let d = self.sub(b, a);
        let (num, dd) = match u {
            None => (self.dot(a, &d), self.dot(&d, &d)),
            Some(u) => {
                let ad = self.dot(a, &d);
                let au = self.dot(a, u);
                let du = self.dot(&d, u);
                let aud = self.arena.mul2(au, du);
                let dd = self.dot(&d, &d);
                let du2 = self.arena.powi(du, 2);
                (self.arena.sub(ad, aud), self.arena.sub(dd, du2))
            }
        };
        let dd_g = self.guarded(dd, dd);
        let q = self.arena.div(num, dd_g);
        let t = self.arena.neg(q);
        let one = self.arena.one();
        let zero = self.arena.zero();
        let one_minus = self.arena.sub(one, t);
        let upper = self.arena.select(one_minus, t, one);
        let clamped = self.arena.select(t, upper, zero);
        let t = self.arena.select(dd, clamped, zero);
        let step = self.scale(&d, t);
        self.add(a, &step)
    }

    /// Points at C + `t1` and C + `t2` while in contact, both at
    /// C + `near` otherwise, in inertial components.
    fn choose_points(
        &mut self,
        contact: ExprId,
        center: PointId,
        t1: &Vector,
        t2: &Vector,
        near: &Vector,
        n_frame: super::FrameId,
    ) -> (PointId, PointId) {
        let t1c = self.express(t1, n_frame);
        let t2c = self.express(t2, n_frame);
        let nc = self.express(near, n_frame);
        let mut p1 = [self.arena.zero(); 3];
        let mut p2 = p1;
        for k in 0..3 {
            p1[k] = self.arena.select(contact, t1c[k], nc[k]);
            p2[k] = self.arena.select(contact, t2c[k], nc[k]);
        }
        let v1 = self.vector_in(n_frame, p1);
        let v2 = self.vector_in(n_frame, p2);
        (self.locate(center, v1), self.locate(center, v2))
    }

    fn wrap_cylinder(
        &mut self,
        obstacle: &Obstacle,
        radius: ExprId,
        center: PointId,
        u: &Vector,
        pa: PointId,
        pb: PointId,
    ) -> MechResult<Wrap> {
        let n_frame = self.inertial_frame().ok_or_else(|| {
            MechError(
                "wrapping needs an inertial frame: `let N = ReferenceFrame::inertial();`".into(),
            )
        })?;
        let a = self.pos_from(pa, center)?;
        let b = self.pos_from(pb, center)?;
        let za = self.dot(&a, u);
        let zb = self.dot(&b, u);
        let aa = self.dot(&a, &a);
        let bb = self.dot(&b, &b);
        let za2 = self.arena.powi(za, 2);
        let zb2 = self.arena.powi(zb, 2);
        // Squared distances from the axis, and the cross-section's dot and
        // cross products.
        let aa_p = self.arena.sub(aa, za2);
        let bb_p = self.arena.sub(bb, zb2);
        let ab = self.dot(&a, &b);
        let zab = self.arena.mul2(za, zb);
        let c = self.arena.sub(ab, zab);
        let axb = self.cross(&a, &b);
        let s = self.dot(&axb, u);
        let rr = self.arena.powi(radius, 2);
        let da = self.arena.sub(aa_p, rr);
        let db = self.arena.sub(bb_p, rr);
        let outside = self.both_positive(da, db);
        let la = self.guarded_sqrt(da);
        let lb = self.guarded_sqrt(db);
        let alpha = self.arena.atan2(la, radius);
        let beta = self.arena.atan2(lb, radius);
        let c_g = self.guarded(outside, c);
        // Signed angle from a⊥ to b⊥ about u, in (−π, π].
        let theta = self.arena.atan2(s, c_g);
        let (sweep_abs, direction) = match &obstacle.side {
            None => (self.arena.func(Func::Abs, theta), self.sign(theta)),
            Some(v) => {
                let vu = self.dot(v, u);
                let psi = |me: &mut Mechanics, x: &Vector, zx: ExprId| {
                    let vx = me.cross(v, x);
                    let y = me.dot(&vx, u);
                    let dvx = me.dot(v, x);
                    let zz = me.arena.mul2(vu, zx);
                    let xx = me.arena.sub(dvx, zz);
                    let xx = me.guarded(outside, xx);
                    me.arena.atan2(y, xx)
                };
                let pa_ = psi(self, &a, za);
                let pb_ = psi(self, &b, zb);
                let d = self.arena.sub(pb_, pa_);
                let abs_d = self.arena.func(Func::Abs, d);
                let dir = self.sign(d);
                let vv = self.dot(v, v);
                let vu2 = self.arena.powi(vu, 2);
                let perp = self.arena.sub(vv, vu2);
                let tol = self.arena.float(1e-24);
                let tol_vv = self.arena.mul2(tol, vv);
                let ok = self.arena.sub(perp, tol_vv);
                let abs_t = self.arena.func(Func::Abs, theta);
                let sgn_t = self.sign(theta);
                (
                    self.arena.select(ok, abs_d, abs_t),
                    self.arena.select(ok, dir, sgn_t),
                )
            }
        };
        let ab_sum = self.arena.add2(alpha, beta);
        let wrapped_angle = self.arena.sub(sweep_abs, ab_sum);
        let m1 = self.arena.int(-1);
        let contact = self.arena.select(outside, wrapped_angle, m1);
        // The developed (unrolled) path: planar length and axial rise.
        let arc_p = self.arena.mul2(radius, wrapped_angle);
        let l_perp = self.arena.add(&[la, lb, arc_p]);
        let dz = self.arena.sub(zb, za);
        let lp2 = self.arena.powi(l_perp, 2);
        let dz2 = self.arena.powi(dz, 2);
        let sum = self.arena.add2(lp2, dz2);
        let wrap_len = self.guarded_sqrt(sum);
        let d = self.sub(&b, &a);
        let straight = self.guarded_magnitude(&d);
        let length = self.arena.select(contact, wrap_len, straight);
        let zero = self.arena.zero();
        let one = self.arena.one();
        let lp_g = self.guarded(contact, l_perp);
        let inv_lp = self.arena.recip(lp_g);
        let arc_3d = self.arena.mul(&[arc_p, wrap_len, inv_lp]);
        let arc_length = self.arena.select(contact, arc_3d, zero);
        let wraps = self.arena.select(contact, one, zero);
        // Tangent points: the cross-section's, raised in proportion to the
        // developed length travelled.
        let axis = self.scale(u, direction);
        let ap = self.axial_removed(&a, za, u);
        let bp = self.axial_removed(&b, zb, u);
        let aa_g = self.guarded(outside, aa_p);
        let bb_g = self.guarded(outside, bb_p);
        let t1p = self.tangent_offset(&axis, &ap, radius, la, aa_g, false);
        let t2p = self.tangent_offset(&axis, &bp, radius, lb, bb_g, true);
        let rise1 = self.arena.mul(&[dz, la, inv_lp]);
        let z1 = self.arena.add2(za, rise1);
        let rise2 = self.arena.mul(&[dz, lb, inv_lp]);
        let z2 = self.arena.sub(zb, rise2);
        let z1v = self.scale(u, z1);
        let z2v = self.scale(u, z2);
        let t1 = self.add(&t1p, &z1v);
        let t2 = self.add(&t2p, &z2v);
        let near = self.nearest_on_segment(&a, &b, Some(u));
        let (t1, t2) = self.choose_points(contact, center, &t1, &t2, &near, n_frame);
        let sweep = self.arena.select(contact, wrapped_angle, zero);
        Ok(Wrap {
            obstacle: obstacle.clone(),
            from: pa,
            to: pb,
            length,
            t1,
            t2,
            wraps,
            arc_length,
            axis,
            sweep,
        })
    }

    fn axial_removed(&mut self, x: &Vector, zx: ExprId, u: &Vector) -> Vector {
        let par = self.scale(u, zx);
        self.sub(x, &par)
    }
}
