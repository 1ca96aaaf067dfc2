//! The recursive derivation for kinematic trees: M(q) by the composite
//! rigid-body algorithm and the bias forces by Newton–Euler, in the spirit
//! of Featherstone, symbolically in the arena.
//!
//! Lagrange's method differentiates T, which for a chain of N relative
//! joints holds sums of N angles in every position: its derivatives grow
//! like N³–N⁴. Here every body's rotation, angular velocity, position,
//! velocity and acceleration (at q̈ = 0) is built from its parent's through
//! [`Arena::group`] nodes, so each link adds a fixed number of nodes.
//!
//! All spatial quantities are in the inertial frame's components about the
//! fixed point a body hangs from. Coordinate q_i moves the bodies B_i by
//! the twist S_i = (w_i, u_i) (a point r of them moves with u_i + w_i × r
//! per unit q̇_i): for a frame turned by an angle θ(q) about the axis k
//! through the pivot c, w_i = k ∂θ/∂q_i and u_i = c × w_i; for a point
//! located by an offset r(q), w_i = 0 and u_i = ∂r/∂q_i. The model is a
//! tree when every B_i is moved rigidly by its twist and the sets B_i are
//! nested or disjoint; then, with composite inertias Î^c_j and composite
//! wrenches W_j over the subtree of j,
//!
//! ```text
//! M_ij = S_iᵀ Î^c_j S_j     (i an ancestor of j, else 0)
//! f_i  = Q_i − ∂V/∂q_i + S_iᵀ W_i,   W = Σ_b (gravity − inertial forces at q̈ = 0)
//! ```
//!
//! which is SymPy's M q̈ = f (KanesMethod and LagrangesMethod give the same).
//! Anything else is refused with the reason, and the caller derives the
//! model by Lagrange's method instead.

// Matrix code reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use std::collections::HashMap;

use super::{FrameId, Mat3, Mechanics, PointId, RigidBody, Vector, frame};
use crate::expr::{Arena, ExprId, Rational, Symbol};

type V3 = [ExprId; 3];

/// What the recursive derivation needs from a model.
pub struct TreeInput<'a> {
    /// The number of generalized coordinates.
    pub n: usize,
    pub particles: &'a [(PointId, ExprId)],
    pub bodies: &'a [RigidBody],
    pub gravity: Option<&'a Vector>,
}

/// M and the tree's part of f, T and the gravitational V.
pub struct TreeEquations {
    /// n×n, row-major, symmetric; entries of unrelated branches are zero.
    pub mass_matrix: Vec<ExprId>,
    /// S_iᵀ W_i: gravity and the inertial forces at q̈ = 0. The forcing is
    /// this plus the generalized forces of the other loads.
    pub bias: Vec<ExprId>,
    pub kinetic_energy: ExprId,
    pub gravity_potential: ExprId,
    /// The same tree, joint by joint, for the articulated-body solve.
    pub articulated: Articulated,
}

/// The tree joint by joint, for solving M q̈ = f in O(n) (the
/// articulated-body algorithm) instead of forming and factoring M.
/// Spatial quantities are in inertial components about the fixed point:
/// a twist is (w, u), a wrench (moment, force), and an inertia (m, h, J)
/// maps a twist to the momentum (J w + h × u, m u − h × w).
/// `T` is the DAG's node id here; the optimizer maps it to its leaves.
#[derive(Clone, Debug, PartialEq)]
pub struct Articulated<T = ExprId> {
    /// The joint each coordinate hangs from (`None`: from the fixed root).
    pub parent: Vec<Option<usize>>,
    /// Every coordinate, parents before their children.
    pub order: Vec<usize>,
    /// The coordinate's own bodies (those no later coordinate moves),
    /// summed: m, h₀, h₁, h₂, J₀₀, J₀₁, J₀₂, J₁₁, J₁₂, J₂₂.
    pub inertia: Vec<[T; 10]>,
    /// The own bodies' gravity and inertial forces at q̈ = 0, summed:
    /// moment₀..₂, force₀..₂.
    pub wrench: Vec<[T; 6]>,
    /// S_j: w₀..₂, u₀..₂.
    pub twist: Vec<[T; 6]>,
    /// The generalized forces of everything outside the tree (f minus the
    /// bias S_jᵀ W_j); zero here, set by the caller that knows the loads.
    pub tau: Vec<T>,
}

impl<T: Clone> Articulated<T> {
    /// Every value, joint by joint: inertia, wrench, twist, τ.
    pub fn values(&self) -> Vec<T> {
        let mut out = Vec::new();
        for j in 0..self.parent.len() {
            out.extend(self.inertia[j].iter().cloned());
            out.extend(self.wrench[j].iter().cloned());
            out.extend(self.twist[j].iter().cloned());
            out.push(self.tau[j].clone());
        }
        out
    }

    /// The same tree with its values replaced, in [`Articulated::values`]'s
    /// order, by `new`.
    pub fn with_values<U>(&self, new: impl IntoIterator<Item = U>) -> Articulated<U> {
        let mut it = new.into_iter();
        let mut next = || it.next().expect("one value per value");
        let n = self.parent.len();
        let (mut inertia, mut wrench, mut twist, mut tau) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for _ in 0..n {
            inertia.push(std::array::from_fn(|_| next()));
            wrench.push(std::array::from_fn(|_| next()));
            twist.push(std::array::from_fn(|_| next()));
            tau.push(next());
        }
        Articulated {
            parent: self.parent.clone(),
            order: self.order.clone(),
            inertia,
            wrench,
            twist,
            tau,
        }
    }
}

/// Why a model is not a kinematic tree the recursive derivation can take.
#[derive(Clone, Debug, PartialEq)]
pub struct NotATree(pub String);

type TreeResult<T> = Result<T, NotATree>;

fn no<T>(msg: impl Into<String>) -> TreeResult<T> {
    Err(NotATree(msg.into()))
}

/// A body: mass at a centre point, with an inertia in a frame (rigid bodies).
struct Body {
    center: PointId,
    mass: ExprId,
    frame: Option<(FrameId, Mat3)>,
}

/// Where a coordinate enters the kinematics.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Place {
    /// The angle of the frame's rotation from its parent.
    Angle(FrameId),
    /// The offset that locates the point from its parent point.
    Offset(PointId),
}

/// One step of a point's location: `to = from + offset`.
#[derive(Clone)]
struct Step {
    from: PointId,
    offset: Vector,
    to: PointId,
}

/// Spatial inertia about the fixed point, inertial components.
#[derive(Clone, Copy)]
struct Inertia {
    m: ExprId,
    h: V3,
    j: Mat3,
}

/// A wrench: moment about the fixed point and force.
#[derive(Clone, Copy)]
struct Wrench {
    moment: V3,
    force: V3,
}

fn add3(a: &mut Arena, x: V3, y: V3) -> V3 {
    [a.add2(x[0], y[0]), a.add2(x[1], y[1]), a.add2(x[2], y[2])]
}

fn sub3(a: &mut Arena, x: V3, y: V3) -> V3 {
    [a.sub(x[0], y[0]), a.sub(x[1], y[1]), a.sub(x[2], y[2])]
}

fn scale3(a: &mut Arena, s: ExprId, x: V3) -> V3 {
    x.map(|c| a.mul2(s, c))
}

fn dot3(a: &mut Arena, x: V3, y: V3) -> ExprId {
    let t: Vec<ExprId> = (0..3).map(|k| a.mul2(x[k], y[k])).collect();
    a.add(&t)
}

fn cross3(a: &mut Arena, x: V3, y: V3) -> V3 {
    let c = |a: &mut Arena, i: usize, j: usize| {
        let p = a.mul2(x[i], y[j]);
        let q = a.mul2(x[j], y[i]);
        a.sub(p, q)
    };
    [c(a, 1, 2), c(a, 2, 0), c(a, 0, 1)]
}

fn group3(a: &mut Arena, x: V3) -> V3 {
    x.map(|c| a.group(c))
}

fn group_mat(a: &mut Arena, m: Mat3) -> Mat3 {
    m.map(|row| row.map(|c| a.group(c)))
}

/// The recursive kinematics, memoized per frame and point.
struct Kinematics<'m> {
    m: &'m mut Mechanics,
    /// C^{N←F}.
    rot: Vec<Mat3>,
    /// ω and α (at q̈ = 0) of each frame, inertial components.
    omega: Vec<V3>,
    alpha: Vec<V3>,
    /// Position from the fixed root, velocity, acceleration at q̈ = 0.
    pos: HashMap<PointId, V3>,
    vel: HashMap<PointId, V3>,
    acc: HashMap<PointId, V3>,
    /// The accelerations, to set to zero in the bias terms.
    no_accel: HashMap<Symbol, ExprId>,
}

impl Kinematics<'_> {
    fn arena(&mut self) -> &mut Arena {
        &mut self.m.arena
    }

    /// Rotations, angular velocities and accelerations of every frame, in
    /// creation order (a parent is always older than its children).
    fn frames(&mut self) {
        let nf = self.m.frames.len();
        for f in 0..nf {
            let fr = self.m.frames[f].clone();
            let r = self.m.absolute_rotation(FrameId(f as u32));
            self.rot.push(r);
            let (Some(p), Some((k, theta))) = (fr.parent, fr.rotation) else {
                let z = self.arena().zero();
                self.omega.push([z; 3]);
                self.alpha.push([z; 3]);
                continue;
            };
            let p = p.0 as usize;
            let rp = self.rot[p];
            let k_n = frame::matvec(self.arena(), &rp, &k);
            let rate = self.arena().time_derivative(theta);
            let rate2 = self.arena().time_derivative(rate);
            let rate2 = self.m.arena.substitute(rate2, &self.no_accel);
            let (wp, ap) = (self.omega[p], self.alpha[p]);
            let rel = scale3(self.arena(), rate, k_n);
            let w = add3(self.arena(), wp, rel);
            let w = group3(self.arena(), w);
            // α = α_p + ω_p × (k θ̇) + k θ̈, with θ̈ at q̈ = 0.
            let turn = cross3(self.arena(), wp, rel);
            let a = add3(self.arena(), ap, turn);
            let kk = scale3(self.arena(), rate2, k_n);
            let a = add3(self.arena(), a, kk);
            let a = group3(self.arena(), a);
            self.omega.push(w);
            self.alpha.push(a);
        }
    }

    /// The offset's position, velocity and acceleration (q̈ = 0) contributions.
    fn offset(&mut self, v: &Vector) -> (V3, V3, V3) {
        let z = self.arena().zero();
        let (mut r, mut rd, mut rdd) = ([z; 3], [z; 3], [z; 3]);
        for (g, c) in v.terms.clone() {
            let g = g.0 as usize;
            let rg = self.rot[g];
            let (w, al) = (self.omega[g], self.alpha[g]);
            let a = self.arena();
            let cd = c.map(|x| a.time_derivative(x));
            let cdd = cd.map(|x| a.time_derivative(x));
            let no_accel = self.no_accel.clone();
            let a = self.arena();
            let cdd = cdd.map(|x| a.substitute(x, &no_accel));
            let rc = frame::matvec(a, &rg, &c);
            let rcd = frame::matvec(a, &rg, &cd);
            let rcdd = frame::matvec(a, &rg, &cdd);
            r = add3(a, r, rc);
            // ṙ = ω × r + R ċ
            let wr = cross3(a, w, rc);
            let t = add3(a, wr, rcd);
            rd = add3(a, rd, t);
            // r̈ = α × r + ω × (ω × r) + 2 ω × R ċ + R c̈
            let ar = cross3(a, al, rc);
            let wwr = cross3(a, w, wr);
            let wcd = cross3(a, w, rcd);
            let two = a.int(2);
            let wcd2 = scale3(a, two, wcd);
            for part in [ar, wwr, wcd2, rcdd] {
                rdd = add3(a, rdd, part);
            }
        }
        (r, rd, rdd)
    }

    /// The steps from the fixed root down to `p`.
    fn steps(&self, p: PointId) -> TreeResult<Vec<Step>> {
        let mut out = Vec::new();
        let mut cur = p;
        loop {
            let pd = &self.m.points[cur.0 as usize];
            match &pd.parent {
                Some((from, v)) => {
                    out.push(Step {
                        from: *from,
                        offset: v.clone(),
                        to: cur,
                    });
                    cur = *from;
                }
                None if pd.fixed => break,
                None => {
                    return no(format!(
                        "`{}` has no path to a fixed point",
                        self.m.point_name(p)
                    ));
                }
            }
        }
        out.reverse();
        Ok(out)
    }

    /// Position, velocity and acceleration (q̈ = 0) of `p`, from its root.
    fn point(&mut self, p: PointId) -> TreeResult<V3> {
        if let Some(x) = self.pos.get(&p) {
            return Ok(*x);
        }
        let z = self.arena().zero();
        let (mut x, mut v, mut acc) = ([z; 3], [z; 3], [z; 3]);
        for s in self.steps(p)? {
            if let Some(&known) = self.pos.get(&s.to) {
                x = known;
                v = self.vel[&s.to];
                acc = self.acc[&s.to];
                continue;
            }
            let (r, rd, rdd) = self.offset(&s.offset);
            let a = self.arena();
            let nx = add3(a, x, r);
            x = group3(a, nx);
            let nv = add3(a, v, rd);
            v = group3(a, nv);
            let na = add3(a, acc, rdd);
            acc = group3(a, na);
            self.pos.insert(s.to, x);
            self.vel.insert(s.to, v);
            self.acc.insert(s.to, acc);
        }
        if let std::collections::hash_map::Entry::Vacant(e) = self.pos.entry(p) {
            // A fixed point.
            e.insert(x);
            self.vel.insert(p, v);
            self.acc.insert(p, acc);
        }
        Ok(x)
    }
}

impl Mechanics {
    /// Whether `anc` is `f` or one of its ancestors.
    fn frame_descends(&self, f: FrameId, anc: FrameId) -> bool {
        let mut cur = Some(f);
        while let Some(c) = cur {
            if c == anc {
                return true;
            }
            cur = self.frames[c.0 as usize].parent;
        }
        false
    }

    /// M, the tree part of f, T and the gravitational V by the recursive
    /// algorithms, or why the model is not a tree they can take.
    pub fn tree_equations(&mut self, input: &TreeInput<'_>) -> TreeResult<TreeEquations> {
        let n = input.n;
        let mut bodies: Vec<Body> = input
            .particles
            .iter()
            .map(|&(center, mass)| Body {
                center,
                mass,
                frame: None,
            })
            .collect();
        bodies.extend(input.bodies.iter().map(|b| Body {
            center: b.center,
            mass: b.mass,
            frame: Some((b.frame, b.inertia)),
        }));
        for b in &bodies {
            let mut consts = vec![b.mass];
            if let Some((_, i)) = &b.frame {
                consts.extend(i.iter().flatten());
            }
            if !consts.iter().all(|&c| self.arena.is_parameter_only(c)) {
                return no("a mass or an inertia depends on the coordinates");
            }
        }
        let nf = self.frames.len();
        let np = self.points.len();
        let coords_of = |a: &Arena, e: ExprId| -> TreeResult<Vec<usize>> {
            if (0..n as u32).any(|i| a.may_contain(e, Symbol::Speed(i)) || a.has_accel(e)) {
                return no("an angle or an offset depends on the speeds");
            }
            Ok((0..n)
                .filter(|&i| a.may_contain(e, Symbol::Coord(i as u32)))
                .collect())
        };
        // Where each coordinate enters.
        let mut place: Vec<Option<Place>> = vec![None; n];
        let mut claim = |i: usize, p: Place, names: &dyn Fn(Place) -> String| -> TreeResult<()> {
            match place[i] {
                Some(other) if other != p => no(format!(
                    "coordinate {} moves both {} and {}",
                    i + 1,
                    names(other),
                    names(p)
                )),
                _ => {
                    place[i] = Some(p);
                    Ok(())
                }
            }
        };
        let frame_names: Vec<String> = self.frames.iter().map(|f| f.name.clone()).collect();
        let point_names: Vec<String> = self.points.iter().map(|p| p.name.clone()).collect();
        let names = |p: Place| match p {
            Place::Angle(f) => format!("the angle of frame `{}`", frame_names[f.0 as usize]),
            Place::Offset(q) => format!("the location of `{}`", point_names[q.0 as usize]),
        };
        for f in 0..nf {
            if let Some((_, theta)) = self.frames[f].rotation {
                for i in coords_of(&self.arena, theta)? {
                    claim(i, Place::Angle(FrameId(f as u32)), &names)?;
                }
            }
        }
        // Only the points the bodies hang from: a point nothing with mass
        // is located from (a muscle's tangent point) constrains nothing.
        let mut carries = vec![false; np];
        for b in &bodies {
            let mut cur = Some(b.center);
            while let Some(c) = cur {
                if std::mem::replace(&mut carries[c.0 as usize], true) {
                    break;
                }
                cur = self.points[c.0 as usize]
                    .parent
                    .as_ref()
                    .map(|(from, _)| *from);
            }
        }
        for p in (0..np).filter(|&p| carries[p]) {
            if let Some((_, v)) = &self.points[p].parent {
                let comps: Vec<ExprId> = v.components().collect();
                for c in comps {
                    for i in coords_of(&self.arena, c)? {
                        claim(i, Place::Offset(PointId(p as u32)), &names)?;
                    }
                }
            }
        }
        let n_frame = self
            .inertial
            .ok_or_else(|| NotATree("no inertial frame".into()))?;
        let no_accel: HashMap<Symbol, ExprId> = {
            let z = self.arena.zero();
            (0..n as u32).map(|i| (Symbol::Accel(i), z)).collect()
        };
        let gravity = match input.gravity {
            Some(g) => {
                let gn = self.express(g, n_frame);
                if !gn.iter().all(|&c| self.arena.is_parameter_only(c)) {
                    return no("gravity turns with the coordinates");
                }
                gn
            }
            None => [self.arena.zero(); 3],
        };
        let mut k = Kinematics {
            m: self,
            rot: Vec::with_capacity(nf),
            omega: Vec::with_capacity(nf),
            alpha: Vec::with_capacity(nf),
            pos: HashMap::new(),
            vel: HashMap::new(),
            acc: HashMap::new(),
            no_accel,
        };
        k.frames();

        // Which bodies each place moves, and each body's path.
        let nb = bodies.len();
        let mut paths = Vec::with_capacity(nb);
        for b in &bodies {
            paths.push(k.steps(b.center)?);
        }
        let moved_by = |m: &Mechanics, b: usize, pl: Place| -> bool {
            let body = &bodies[b];
            match pl {
                Place::Angle(f) => {
                    body.frame.is_some_and(|(bf, _)| m.frame_descends(bf, f))
                        || paths[b]
                            .iter()
                            .any(|s| s.offset.terms.iter().any(|(g, _)| m.frame_descends(*g, f)))
                }
                Place::Offset(p) => paths[b].iter().any(|s| s.to == p),
            }
        };
        // The body sets, per coordinate.
        let mut sets: Vec<Vec<bool>> = vec![vec![false; nb]; n];
        for i in 0..n {
            if let Some(pl) = place[i] {
                for b in 0..nb {
                    sets[i][b] = moved_by(k.m, b, pl);
                }
            }
        }
        // Nested or disjoint.
        let subset = |x: &[bool], y: &[bool]| x.iter().zip(y).all(|(a, b)| !a || *b);
        let disjoint = |x: &[bool], y: &[bool]| x.iter().zip(y).all(|(a, b)| !(*a && *b));
        for i in 0..n {
            for j in i + 1..n {
                let (x, y) = (&sets[i], &sets[j]);
                if !(subset(x, y) || subset(y, x) || disjoint(x, y)) {
                    return no(format!(
                        "coordinates {} and {} move overlapping sets of bodies that do not nest",
                        i + 1,
                        j + 1
                    ));
                }
            }
        }

        // The twist of each coordinate.
        let z = k.arena().zero();
        let mut w_of = vec![[z; 3]; n];
        let mut u_of = vec![[z; 3]; n];
        let mut pivots: HashMap<FrameId, V3> = HashMap::new();
        for i in 0..n {
            match place[i] {
                None => {}
                Some(Place::Angle(f)) => {
                    let c = match pivots.get(&f) {
                        Some(c) => *c,
                        None => {
                            let c = pivot(&mut k, f, &bodies, &paths, &sets[i])?;
                            pivots.insert(f, c);
                            c
                        }
                    };
                    let fr = k.m.frames[f.0 as usize].clone();
                    let (axis, theta) = fr.rotation.expect("an angle place has a rotation");
                    let p = fr.parent.expect("a rotated frame has a parent").0 as usize;
                    let rp = k.rot[p];
                    let a = k.arena();
                    let k_n = frame::matvec(a, &rp, &axis);
                    let d = a.diff(theta, Symbol::Coord(i as u32));
                    let w = scale3(a, d, k_n);
                    let w = group3(a, w);
                    let u = cross3(a, c, w);
                    w_of[i] = w;
                    u_of[i] = group3(a, u);
                }
                Some(Place::Offset(p)) => {
                    let (_, v) = k.m.points[p.0 as usize]
                        .parent
                        .clone()
                        .expect("an offset place has a parent");
                    let mut u = [z; 3];
                    for (g, c) in v.terms {
                        let rg = k.rot[g.0 as usize];
                        let a = k.arena();
                        let dc = c.map(|x| a.diff(x, Symbol::Coord(i as u32)));
                        let t = frame::matvec(a, &rg, &dc);
                        u = add3(a, u, t);
                    }
                    u_of[i] = group3(k.arena(), u);
                }
            }
        }

        // The joint tree: larger sets first; a coordinate's parent is the
        // last earlier one whose set contains its own.
        let size = |i: usize| sets[i].iter().filter(|x| **x).count();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by_key(|&i| (std::cmp::Reverse(size(i)), i));
        let mut parents: Vec<Option<usize>> = vec![None; n];
        for (pos, &j) in order.iter().enumerate() {
            if size(j) == 0 {
                continue;
            }
            parents[j] = order[..pos]
                .iter()
                .rev()
                .copied()
                .find(|&i| subset(&sets[j], &sets[i]));
        }
        // Each body belongs to the last coordinate (in that order) that moves it.
        let mut own: Vec<Vec<usize>> = vec![Vec::new(); n];
        for b in 0..nb {
            if let Some(&j) = order.iter().rev().find(|&&j| sets[j][b]) {
                own[j].push(b);
            }
        }

        // Per body: spatial inertia, the wrench of gravity and inertial
        // forces, kinetic and potential energy.
        let mut t_terms = Vec::new();
        let mut v_terms = Vec::new();
        let mut inertia: Vec<Option<Inertia>> = vec![None; nb];
        let mut wrench: Vec<Option<Wrench>> = vec![None; nb];
        let half = k.arena().rational(Rational::HALF);
        for b in 0..nb {
            let body = &bodies[b];
            let c = k.point(body.center)?;
            let vg = k.vel[&body.center];
            let ag = k.acc[&body.center];
            let m = body.mass;
            let a = &mut k.m.arena;
            let h = scale3(a, m, c);
            let ga = sub3(a, gravity, ag);
            let force = scale3(a, m, ga);
            let mut moment = cross3(a, c, force);
            let cc = dot3(a, c, c);
            let mut j = [[z; 3]; 3];
            for r in 0..3 {
                for s in 0..3 {
                    let outer = a.mul2(c[r], c[s]);
                    let e = if r == s {
                        a.sub(cc, outer)
                    } else {
                        a.neg(outer)
                    };
                    j[r][s] = a.mul2(m, e);
                }
            }
            let vv = dot3(a, vg, vg);
            t_terms.push(a.mul(&[half, m, vv]));
            let gc = dot3(a, gravity, c);
            let mg = a.mul2(m, gc);
            v_terms.push(a.neg(mg));
            if let Some((f, ib)) = body.frame {
                let f = f.0 as usize;
                let r = k.rot[f];
                let (w, al) = (k.omega[f], k.alpha[f]);
                let a = &mut k.m.arena;
                // Ī in inertial components, R Ī Rᵀ, computed once per pair
                // of indices: the mirrored entry is the same expression.
                let ri = frame::matmul(a, &r, &ib);
                let mut i_n = [[z; 3]; 3];
                for p in 0..3 {
                    for q in p..3 {
                        let t: Vec<ExprId> = (0..3).map(|k| a.mul2(ri[p][k], r[q][k])).collect();
                        let e = a.add(&t);
                        i_n[p][q] = a.group(e);
                        i_n[q][p] = i_n[p][q];
                    }
                }
                for r in 0..3 {
                    for s in 0..3 {
                        j[r][s] = a.add2(j[r][s], i_n[r][s]);
                    }
                }
                let iw = frame::matvec(a, &i_n, &w);
                let ia = frame::matvec(a, &i_n, &al);
                let gyro = cross3(a, w, iw);
                let euler = add3(a, ia, gyro);
                moment = sub3(a, moment, euler);
                let wiw = dot3(a, w, iw);
                t_terms.push(a.mul2(half, wiw));
            }
            let a = &mut k.m.arena;
            let j = group_mat(a, j);
            inertia[b] = Some(Inertia {
                m,
                h: group3(a, h),
                j,
            });
            wrench[b] = Some(Wrench {
                moment: group3(a, moment),
                force: group3(a, force),
            });
        }

        // Each coordinate's own bodies, summed, for the articulated solve.
        let a = &mut k.m.arena;
        let mut art = Articulated {
            parent: parents.clone(),
            order: order.clone(),
            inertia: vec![[z; 10]; n],
            wrench: vec![[z; 6]; n],
            twist: (0..n)
                .map(|j| {
                    let (w, u) = (w_of[j], u_of[j]);
                    [w[0], w[1], w[2], u[0], u[1], u[2]]
                })
                .collect(),
            tau: vec![z; n],
        };
        for j in 0..n {
            let mut parts: Vec<Vec<ExprId>> = vec![Vec::new(); 16];
            for &b in &own[j] {
                let x = inertia[b].expect("every body has an inertia");
                let w = wrench[b].expect("every body has a wrench");
                let vals = [
                    x.m,
                    x.h[0],
                    x.h[1],
                    x.h[2],
                    x.j[0][0],
                    x.j[0][1],
                    x.j[0][2],
                    x.j[1][1],
                    x.j[1][2],
                    x.j[2][2],
                    w.moment[0],
                    w.moment[1],
                    w.moment[2],
                    w.force[0],
                    w.force[1],
                    w.force[2],
                ];
                for (p, v) in parts.iter_mut().zip(vals) {
                    p.push(v);
                }
            }
            let sums: Vec<ExprId> = parts
                .iter()
                .map(|xs| {
                    let s = a.add(xs);
                    a.group(s)
                })
                .collect();
            art.inertia[j].copy_from_slice(&sums[..10]);
            art.wrench[j].copy_from_slice(&sums[10..]);
        }

        // Composites, children before parents.
        let zero_i = Inertia {
            m: z,
            h: [z; 3],
            j: [[z; 3]; 3],
        };
        let zero_w = Wrench {
            moment: [z; 3],
            force: [z; 3],
        };
        let mut comp_i: Vec<Inertia> = vec![zero_i; n];
        let mut comp_w: Vec<Wrench> = vec![zero_w; n];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
        for j in 0..n {
            if let Some(p) = parents[j] {
                children[p].push(j);
            }
        }
        for &j in order.iter().rev() {
            let mut ms = Vec::new();
            let mut hs: [Vec<ExprId>; 3] = Default::default();
            let mut js: [[Vec<ExprId>; 3]; 3] = Default::default();
            let mut mom: [Vec<ExprId>; 3] = Default::default();
            let mut frc: [Vec<ExprId>; 3] = Default::default();
            let parts_i = own[j]
                .iter()
                .map(|&b| inertia[b].expect("every body has an inertia"))
                .chain(children[j].iter().map(|&c| comp_i[c]));
            for x in parts_i.collect::<Vec<_>>() {
                ms.push(x.m);
                for r in 0..3 {
                    hs[r].push(x.h[r]);
                    for s in 0..3 {
                        js[r][s].push(x.j[r][s]);
                    }
                }
            }
            let parts_w = own[j]
                .iter()
                .map(|&b| wrench[b].expect("every body has a wrench"))
                .chain(children[j].iter().map(|&c| comp_w[c]));
            for x in parts_w.collect::<Vec<_>>() {
                for r in 0..3 {
                    mom[r].push(x.moment[r]);
                    frc[r].push(x.force[r]);
                }
            }
            let mut sum = |xs: &[ExprId]| {
                let s = a.add(xs);
                a.group(s)
            };
            let mut ci = zero_i;
            ci.m = sum(&ms);
            for r in 0..3 {
                ci.h[r] = sum(&hs[r]);
                for s in 0..3 {
                    ci.j[r][s] = sum(&js[r][s]);
                }
            }
            let mut cw = zero_w;
            for r in 0..3 {
                cw.moment[r] = sum(&mom[r]);
                cw.force[r] = sum(&frc[r]);
            }
            comp_i[j] = ci;
            comp_w[j] = cw;
        }

        // M by composite inertias, the bias by composite wrenches.
        let mut mass = vec![z; n * n];
        let mut bias = vec![z; n];
        for j in 0..n {
            if size(j) == 0 {
                continue;
            }
            let (w, u) = (w_of[j], u_of[j]);
            let ci = comp_i[j];
            // The momentum of the subtree moving with S_j: L = J w + h × u, p = m u + w × h.
            let jw = frame::matvec(a, &ci.j, &w);
            let hu = cross3(a, ci.h, u);
            let l = add3(a, jw, hu);
            let l = group3(a, l);
            let mu = scale3(a, ci.m, u);
            let wh = cross3(a, w, ci.h);
            let p = add3(a, mu, wh);
            let p = group3(a, p);
            let mut i = Some(j);
            while let Some(anc) = i {
                let x = dot3(a, w_of[anc], l);
                let y = dot3(a, u_of[anc], p);
                let mij = a.add2(x, y);
                mass[anc * n + j] = mij;
                mass[j * n + anc] = mij;
                i = parents[anc];
            }
            let cw = comp_w[j];
            let x = dot3(a, w, cw.moment);
            let y = dot3(a, u, cw.force);
            bias[j] = a.add2(x, y);
        }
        let t = a.add(&t_terms);
        let v = a.add(&v_terms);
        Ok(TreeEquations {
            mass_matrix: mass,
            bias,
            kinetic_energy: t,
            gravity_potential: v,
            articulated: art,
        })
    }
}

/// The point the frame `f` turns its bodies about: for every body it moves,
/// where the body's location first goes through a frame that turns with `f`
/// (the parts of that step in other frames included). All bodies must agree,
/// and the rest of each location must turn with `f`.
fn pivot(
    k: &mut Kinematics<'_>,
    f: FrameId,
    bodies: &[Body],
    paths: &[Vec<Step>],
    moved: &[bool],
) -> TreeResult<V3> {
    let fname = k.m.frame_name(f).to_string();
    let mut found: Option<(PointId, Vec<(FrameId, V3)>)> = None;
    for (b, body) in bodies.iter().enumerate() {
        if !moved[b] {
            continue;
        }
        let turns = |m: &Mechanics, g: FrameId| m.frame_descends(g, f);
        if let Some((bf, _)) = body.frame
            && !turns(k.m, bf)
        {
            return no(format!(
                "a body's centre turns with frame `{fname}` but its frame does not"
            ));
        }
        let path = &paths[b];
        let first = path
            .iter()
            .position(|s| s.offset.terms.iter().any(|(g, _)| turns(k.m, *g)));
        let this = match first {
            None => (body.center, Vec::new()),
            Some(i) => {
                for s in &path[i + 1..] {
                    if s.offset.terms.iter().any(|(g, _)| !turns(k.m, *g)) {
                        return no(format!(
                            "`{}` is located partly in a frame that does not turn with `{fname}`",
                            k.m.point_name(s.to)
                        ));
                    }
                }
                let rest: Vec<(FrameId, V3)> = path[i]
                    .offset
                    .terms
                    .iter()
                    .filter(|(g, _)| !turns(k.m, *g))
                    .cloned()
                    .collect();
                (path[i].from, rest)
            }
        };
        match &found {
            None => found = Some(this),
            Some(prev) if *prev == this => {}
            Some(_) => {
                return no(format!(
                    "the bodies frame `{fname}` turns do not share one pivot"
                ));
            }
        }
    }
    let Some((p, rest)) = found else {
        return Ok([k.arena().zero(); 3]);
    };
    let mut c = k.point(p)?;
    if !rest.is_empty() {
        let (r, _, _) = k.offset(&Vector { terms: rest });
        let a = k.arena();
        let s = add3(a, c, r);
        c = group3(a, s);
    }
    Ok(c)
}
