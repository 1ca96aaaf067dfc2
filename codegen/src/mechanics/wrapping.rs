//! Wrapping geometry: spheres and cylinders with SymPy's definitions of
//! `point_on_surface`, `geodesic_length` and `geodesic_end_vectors`.

use crate::expr::{ExprId, Rational};

use super::{MechError, MechResult, Mechanics, PointId, Vector};

/// A wrapping surface.
#[derive(Clone, Debug, PartialEq)]
pub enum Geometry {
    /// A sphere of `radius` centred at `center`.
    Sphere { radius: ExprId, center: PointId },
    /// An infinite cylinder of `radius` whose axis runs through `center`
    /// along the unit vector `axis`.
    Cylinder {
        radius: ExprId,
        center: PointId,
        axis: Vector,
    },
}

impl Geometry {
    pub fn kind(&self) -> &'static str {
        match self {
            Geometry::Sphere { .. } => "WrappingSphere",
            Geometry::Cylinder { .. } => "WrappingCylinder",
        }
    }
}

impl Mechanics {
    pub fn new_cylinder(
        &mut self,
        radius: ExprId,
        center: PointId,
        axis: &Vector,
    ) -> MechResult<Geometry> {
        let axis = self
            .normalize(axis)
            .map_err(|_| MechError("the cylinder's axis is the zero vector".into()))?;
        Ok(Geometry::Cylinder {
            radius,
            center,
            axis,
        })
    }

    /// |r|² − R² for a sphere, |r − (r·a)a|² − R² for a cylinder: zero
    /// exactly when `p` lies on the surface.
    pub fn surface_residual(&mut self, g: &Geometry, p: PointId) -> MechResult<ExprId> {
        let (radius, r) = match g {
            Geometry::Sphere { radius, center } => (*radius, self.pos_from(p, *center)?),
            Geometry::Cylinder {
                radius,
                center,
                axis,
            } => {
                let r = self.pos_from(p, *center)?;
                (*radius, self.perpendicular(&r, axis))
            }
        };
        let r2 = self.dot(&r, &r);
        let rr = self.arena.powi(radius, 2);
        Ok(self.arena.sub(r2, rr))
    }

    fn perpendicular(&mut self, r: &Vector, axis: &Vector) -> Vector {
        let along = self.dot(r, axis);
        let par = self.scale(axis, along);
        self.sub(r, &par)
    }

    /// The length of the shortest path over the surface from `p1` to `p2`.
    /// The caller is responsible for the on-surface check.
    pub fn geodesic_length(
        &mut self,
        g: &Geometry,
        p1: PointId,
        p2: PointId,
    ) -> MechResult<ExprId> {
        match g {
            Geometry::Sphere { radius, center } => {
                // R · acos(û₂ · û₁)
                let r1 = self.pos_from(p1, *center)?;
                let r2 = self.pos_from(p2, *center)?;
                let u1 = self.normalize(&r1).map_err(|_| at_center(self, p1))?;
                let u2 = self.normalize(&r2).map_err(|_| at_center(self, p2))?;
                let c = self.dot(&u2, &u1);
                let angle = self.arena.func(crate::expr::Func::Acos, c);
                Ok(self.arena.mul2(*radius, angle))
            }
            Geometry::Cylinder {
                radius,
                center,
                axis,
            } => {
                let rel = self.pos_from(p2, p1)?;
                let parallel = self.dot(&rel, axis);
                let angle = self.cylinder_central_angle(*center, axis, p1, p2)?;
                let arc = self.arena.mul2(*radius, angle);
                let a2 = self.arena.powi(arc, 2);
                let p2_ = self.arena.powi(parallel, 2);
                let s = self.arena.add2(p2_, a2);
                Ok(self.arena.sqrt(s))
            }
        }
    }

    /// The angle from `p1` to `p2` about the axis, by the right-hand rule, in
    /// [0, 2π): SymPy's `_directional_atan` of (û₁×û₂)·a over û₁·û₂.
    fn cylinder_central_angle(
        &mut self,
        center: PointId,
        axis: &Vector,
        p1: PointId,
        p2: PointId,
    ) -> MechResult<ExprId> {
        let r1 = self.pos_from(p1, center)?;
        let r2 = self.pos_from(p2, center)?;
        let n1 = self.perpendicular(&r1, axis);
        let n2 = self.perpendicular(&r2, axis);
        let u1 = self.normalize(&n1).map_err(|_| on_axis(self, p1))?;
        let u2 = self.normalize(&n2).map_err(|_| on_axis(self, p2))?;
        let cr = self.cross(&u1, &u2);
        let num = self.dot(&cr, axis);
        let den = self.dot(&u1, &u2);
        Ok(self.arena.atan2_turn(num, den))
    }

    /// Unit vectors along the geodesic at its two ends, pointing away from
    /// each end along the path (SymPy's `geodesic_end_vectors`).
    pub fn geodesic_end_vectors(
        &mut self,
        g: &Geometry,
        p1: PointId,
        p2: PointId,
    ) -> MechResult<(Vector, Vector)> {
        match g.clone() {
            Geometry::Sphere { center, .. } => {
                let a = self.pos_from(p1, center)?;
                let b = self.pos_from(p2, center)?;
                let ab = self.cross(&a, &b);
                if ab.is_zero_vector() {
                    return Err(MechError(format!(
                        "`{}` and `{}` are diametrically opposed (or coincide): the geodesic is not defined",
                        self.point_name(p1),
                        self.point_name(p2)
                    )));
                }
                let b_from_a = self.pos_from(p2, p1)?;
                let a_from_b = self.pos_from(p1, p2)?;
                let t1 = self.cross(&a, &b_from_a);
                let t1 = self.cross(&t1, &a);
                let t2 = self.cross(&b, &a_from_b);
                let t2 = self.cross(&t2, &b);
                Ok((self.normalize(&t1)?, self.normalize(&t2)?))
            }
            Geometry::Cylinder { center, axis, .. } => {
                let r1 = self.pos_from(p1, center)?;
                let r2 = self.pos_from(p2, center)?;
                let diff = self.sub(&r1, &r2);
                if diff.is_zero_vector() {
                    return Err(MechError(format!(
                        "`{}` and `{}` coincide: no geodesic exists",
                        self.point_name(p1),
                        self.point_name(p2)
                    )));
                }
                let n1 = self.perpendicular(&r1, &axis);
                let n2 = self.perpendicular(&r2, &axis);
                let nd = self.sub(&n1, &n2);
                let (t1, t2) = if nd.is_zero_vector() {
                    (Vector::zero(), Vector::zero())
                } else {
                    let c1 = self.cross(&axis, &n1);
                    let c2 = self.cross(&axis, &n2);
                    let c2 = self.neg(&c2);
                    (self.normalize(&c1)?, self.normalize(&c2)?)
                };
                let length = self.geodesic_length(g, p1, p2)?;
                let rel = self.pos_from(p2, p1)?;
                let parallel = self.dot(&rel, &axis);
                let l2 = self.arena.powi(length, 2);
                let pl2 = self.arena.powi(parallel, 2);
                let d = self.arena.sub(l2, pl2);
                let planar = self.arena.sqrt(d);
                let a1 = self.scale(&t1, planar);
                let ax = self.scale(&axis, parallel);
                let v1 = self.add(&a1, &ax);
                let a2 = self.scale(&t2, planar);
                let v2 = self.sub(&a2, &ax);
                Ok((self.normalize(&v1)?, self.normalize(&v2)?))
            }
        }
    }

    pub fn half(&mut self) -> ExprId {
        self.arena.rational(Rational::HALF)
    }
}

fn at_center(m: &Mechanics, p: PointId) -> MechError {
    MechError(format!("`{}` is at the sphere's centre", m.point_name(p)))
}

fn on_axis(m: &Mechanics, p: PointId) -> MechError {
    MechError(format!("`{}` lies on the cylinder's axis", m.point_name(p)))
}
