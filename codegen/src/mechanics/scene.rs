//! The picture's [`Scene`] from the geometry a model made or measured
//! ([`SceneLog`]), evaluated in the inertial frame.

use std::collections::HashMap;

use super::pathway::Piece;
use super::system::SceneLog;
use super::wrapping::Geometry;
use super::{Mechanics, PointId};
use crate::model::{Scene, SceneSurface, SceneWrap};

impl SceneLog {
    /// The picture's [`Scene`], in the inertial frame; empty without one.
    /// Items whose position is not defined (a free point) are left out: a
    /// picture is never a reason to reject a model.
    pub fn draw(self, mech: &mut Mechanics, names: &[(String, PointId)]) -> Scene {
        let mut scene = Scene::default();
        let Some(n) = mech.inertial_frame() else {
            return scene;
        };
        let mut names = names.to_vec();
        names.sort();
        let tangent: std::collections::HashSet<PointId> = self
            .paths
            .iter()
            .flat_map(|p| p.wraps().flat_map(|w| [w.t1, w.t2]))
            .collect();
        let mut index: HashMap<PointId, usize> = HashMap::new();
        let mut point = |mech: &mut Mechanics, scene: &mut Scene, p: PointId| -> Option<usize> {
            if let Some(&i) = index.get(&p) {
                return Some(i);
            }
            let r = mech.pos_from_fixed(p).ok()?;
            // Unbound tangent points go unlabelled; other points by id.
            let name = names.iter().find(|(_, q)| *q == p).map_or_else(
                || {
                    if tangent.contains(&p) {
                        String::new()
                    } else {
                        format!("P{}", p.0)
                    }
                },
                |(k, _)| k.clone(),
            );
            scene.points.push((name, mech.express(&r, n)));
            index.insert(p, scene.points.len() - 1);
            Some(scene.points.len() - 1)
        };
        let mut surfaces: Vec<Geometry> = Vec::new();
        for g in self.surfaces {
            let s = match &g {
                Geometry::Sphere { radius, center } => {
                    let Ok(c) = mech.pos_from_fixed(*center) else {
                        continue;
                    };
                    SceneSurface::Sphere {
                        center: mech.express(&c, n),
                        radius: *radius,
                    }
                }
                Geometry::Cylinder {
                    radius,
                    center,
                    axis,
                } => {
                    let Ok(c) = mech.pos_from_fixed(*center) else {
                        continue;
                    };
                    SceneSurface::Cylinder {
                        center: mech.express(&c, n),
                        axis: mech.express(axis, n),
                        radius: *radius,
                    }
                }
            };
            if !scene.surfaces.contains(&s) {
                scene.surfaces.push(s);
                surfaces.push(g);
            }
        }
        for (a, b) in self.segments {
            if let (Some(i), Some(j)) = (
                point(&mut *mech, &mut scene, a),
                point(&mut *mech, &mut scene, b),
            ) && !scene.segments.contains(&(i, j))
            {
                scene.segments.push((i, j));
            }
        }
        for path in self.paths {
            for piece in &path.pieces {
                let mut segment = |mech: &mut Mechanics, scene: &mut Scene, a, b| {
                    if let (Some(i), Some(j)) = (point(mech, scene, a), point(mech, scene, b))
                        && !scene.segments.contains(&(i, j))
                    {
                        scene.segments.push((i, j));
                    }
                };
                match piece {
                    Piece::Straight(a, b) => segment(&mut *mech, &mut scene, *a, *b),
                    Piece::Wrap(w) => {
                        segment(&mut *mech, &mut scene, w.from, w.t1);
                        segment(&mut *mech, &mut scene, w.t2, w.to);
                        let center = match &w.obstacle.geometry {
                            Geometry::Sphere { center, .. } | Geometry::Cylinder { center, .. } => {
                                *center
                            }
                        };
                        let (Some(t1), Some(t2), Ok(c)) = (
                            point(&mut *mech, &mut scene, w.t1),
                            point(&mut *mech, &mut scene, w.t2),
                            mech.pos_from_fixed(center),
                        ) else {
                            continue;
                        };
                        let wrap = SceneWrap {
                            t1,
                            t2,
                            center: mech.express(&c, n),
                            axis: mech.express(&w.axis, n),
                            sweep: w.sweep,
                        };
                        if !scene.wraps.contains(&wrap) {
                            scene.wraps.push(wrap);
                        }
                    }
                }
            }
        }
        for (g, a, b) in self.arcs {
            let Some(k) = surfaces.iter().position(|s| *s == g) else {
                continue;
            };
            if let (Some(i), Some(j)) = (
                point(&mut *mech, &mut scene, a),
                point(&mut *mech, &mut scene, b),
            ) && !scene.arcs.contains(&(k, i, j))
            {
                scene.arcs.push((k, i, j));
            }
        }
        scene
    }
}
