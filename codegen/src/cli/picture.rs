//! A picture of the model in space at four instants of a run: its wrapping
//! surfaces, and the straight distances and geodesics it measures (the
//! muscle path), from the model's [`Scene`]. Nothing here knows a model:
//! whatever the scene holds is drawn.

use std::f64::consts::{PI, TAU};
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use sinew_codegen::Model;
use sinew_codegen::expr::{Evaluator, Inputs};
use sinew_codegen::model::{Scene, SceneSurface};

use super::bitmap_text::GlyphText;
use super::plots::write_png;

type P3 = [f64; 3];

const SIZE: (u32, u32) = (1000, 1000);
const SURFACE: RGBColor = RGBColor(150, 150, 160);
const PATH: RGBColor = RGBColor(214, 39, 40);
const SEGMENT: RGBColor = RGBColor(31, 119, 180);

/// The scene's numbers at one instant.
struct Frame {
    t: f64,
    points: Vec<P3>,
    surfaces: Vec<Surface>,
    /// Per scene wrap: centre, unit axis, sweep.
    wraps: Vec<(P3, P3, f64)>,
}

enum Surface {
    Sphere { c: P3, r: f64 },
    Cylinder { c: P3, k: P3, r: f64 },
}

/// Writes picture.svg and picture.png into `dir` for the samples `x` at
/// times `t`; nothing when the scene is empty.
pub fn draw(
    dir: &Path,
    model: &Model,
    params: &[f64],
    t: &[f64],
    x: &[Vec<f64>],
) -> Result<Vec<PathBuf>, String> {
    let scene = &model.scene;
    if (scene.surfaces.is_empty() && scene.segments.is_empty() && scene.wraps.is_empty())
        || t.is_empty()
    {
        return Ok(Vec::new());
    }
    let frames = evaluate(model, params, t, x);
    if frames.iter().any(|f| {
        f.points.iter().flatten().any(|v| !v.is_finite())
            || f.surfaces.iter().any(|s| match s {
                Surface::Sphere { c, r } => !(r.is_finite() && c.iter().all(|v| v.is_finite())),
                Surface::Cylinder { c, k, r } => {
                    !(r.is_finite() && c.iter().chain(k).all(|v| v.is_finite()))
                }
            })
    }) {
        return Err("picture: the scene is not finite at the drawn instants".into());
    }
    let bounds = bounds(&frames);
    let svg = dir.join("picture.svg");
    panels(
        SVGBackend::new(&svg, SIZE).into_drawing_area(),
        &svg,
        model,
        &frames,
        bounds,
    )?;
    let png = dir.join("picture.png");
    let mut pixels = vec![0u8; 3 * (SIZE.0 * SIZE.1) as usize];
    panels(
        GlyphText(BitMapBackend::with_buffer(&mut pixels, SIZE)).into_drawing_area(),
        &png,
        model,
        &frames,
        bounds,
    )?;
    write_png(&png, SIZE, &pixels)?;
    Ok(vec![svg, png])
}

/// The scene at the first sample, two in between and the last.
fn evaluate(model: &Model, params: &[f64], t: &[f64], x: &[Vec<f64>]) -> Vec<Frame> {
    let scene: &Scene = &model.scene;
    let mut roots = Vec::new();
    for (_, p) in &scene.points {
        roots.extend(p);
    }
    for s in &scene.surfaces {
        match s {
            SceneSurface::Sphere { center, radius } => {
                roots.extend(center);
                roots.push(*radius);
            }
            SceneSurface::Cylinder {
                center,
                axis,
                radius,
            } => {
                roots.extend(center);
                roots.extend(axis);
                roots.push(*radius);
            }
        }
    }
    for w in &scene.wraps {
        roots.extend(&w.center);
        roots.extend(&w.axis);
        roots.push(w.sweep);
    }
    let ev = Evaluator::new(&model.arena, &roots);
    let n = model.nq();
    // Positions never depend on inputs (the language refuses it).
    let u0 = model.default_inputs();
    let last = t.len() - 1;
    let mut picks = vec![0, last / 3, 2 * last / 3, last];
    picks.dedup();
    picks
        .into_iter()
        .map(|i| {
            let v = ev.eval(&Inputs {
                params,
                q: &x[i][..n],
                qd: &x[i][n..2 * n],
                qdd: &[],
                z: &x[i][2 * n..],
                u: &u0,
            });
            let mut k = 0;
            let mut take = |n: usize| -> &[f64] {
                k += n;
                &v[k - n..k]
            };
            let p3 = |s: &[f64]| -> P3 { [s[0], s[1], s[2]] };
            let points = scene.points.iter().map(|_| p3(take(3))).collect();
            let surfaces = scene
                .surfaces
                .iter()
                .map(|s| match s {
                    SceneSurface::Sphere { .. } => Surface::Sphere {
                        c: p3(take(3)),
                        r: take(1)[0],
                    },
                    SceneSurface::Cylinder { .. } => Surface::Cylinder {
                        c: p3(take(3)),
                        k: p3(take(3)),
                        r: take(1)[0],
                    },
                })
                .collect();
            let wraps = scene
                .wraps
                .iter()
                .map(|_| (p3(take(3)), p3(take(3)), take(1)[0]))
                .collect();
            Frame {
                t: t[i],
                points,
                surfaces,
                wraps,
            }
        })
        .collect()
}

fn add(a: P3, b: P3) -> P3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn sub(a: P3, b: P3) -> P3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn scale(s: f64, a: P3) -> P3 {
    [s * a[0], s * a[1], s * a[2]]
}
fn dot(a: P3, b: P3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: P3, b: P3) -> P3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn unit(a: P3) -> P3 {
    let n = dot(a, a).sqrt();
    if n > 0.0 { scale(1.0 / n, a) } else { a }
}

/// Two unit vectors perpendicular to the unit `k` and to each other.
fn basis(k: P3) -> (P3, P3) {
    let helper = if k[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let e1 = unit(cross(k, helper));
    (e1, cross(k, e1))
}

/// The axial extent of a cylinder to draw: the points' span along it,
/// widened by a radius, and at least two radii.
fn cylinder_extent(c: P3, k: P3, r: f64, points: &[P3]) -> (f64, f64) {
    let (mut lo, mut hi) = (-r, r);
    for p in points {
        let h = dot(sub(*p, c), k);
        lo = lo.min(h - r);
        hi = hi.max(h + r);
    }
    (lo, hi)
}

/// One cube around everything, so that no axis is stretched.
fn bounds(frames: &[Frame]) -> (P3, f64) {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    let mut grow = |p: P3, pad: f64| {
        for i in 0..3 {
            lo[i] = lo[i].min(p[i] - pad);
            hi[i] = hi[i].max(p[i] + pad);
        }
    };
    for f in frames {
        for p in &f.points {
            grow(*p, 0.0);
        }
        for s in &f.surfaces {
            match s {
                Surface::Sphere { c, r } => grow(*c, *r),
                Surface::Cylinder { c, k, r } => {
                    let (a, b) = cylinder_extent(*c, unit(*k), *r, &f.points);
                    grow(add(*c, scale(a, unit(*k))), *r);
                    grow(add(*c, scale(b, unit(*k))), *r);
                }
            }
        }
    }
    if !lo[0].is_finite() {
        return ([0.0; 3], 1.0);
    }
    let mid = [0, 1, 2].map(|i| 0.5 * (lo[i] + hi[i]));
    let half = (0..3)
        .map(|i| 0.5 * (hi[i] - lo[i]))
        .fold(0.0f64, f64::max)
        .max(1e-9)
        * 1.08;
    (mid, half)
}

/// Points along the geodesic from `a` to `b` on `s`, as sinew measures it:
/// a great circle on a sphere, a helix turning by the right-hand rule about
/// a cylinder's axis.
fn geodesic(s: &Surface, a: P3, b: P3) -> Vec<P3> {
    const N: usize = 64;
    match s {
        Surface::Sphere { c, r } => {
            let (u, w) = (unit(sub(a, *c)), unit(sub(b, *c)));
            let omega = dot(u, w).clamp(-1.0, 1.0).acos();
            if omega.sin().abs() < 1e-9 {
                return vec![a, b];
            }
            (0..=N)
                .map(|i| {
                    let s = i as f64 / N as f64;
                    let d = add(
                        scale(((1.0 - s) * omega).sin() / omega.sin(), u),
                        scale((s * omega).sin() / omega.sin(), w),
                    );
                    add(*c, scale(*r, d))
                })
                .collect()
        }
        Surface::Cylinder { c, k, r } => {
            let k = unit(*k);
            let (e1, e2) = basis(k);
            let polar = |p: P3| {
                let d = sub(p, *c);
                (dot(d, e2).atan2(dot(d, e1)), dot(d, k))
            };
            let ((ta, ha), (tb, hb)) = (polar(a), polar(b));
            let turn = (tb - ta).rem_euclid(TAU);
            (0..=N)
                .map(|i| {
                    let s = i as f64 / N as f64;
                    let th = ta + s * turn;
                    let h = ha + s * (hb - ha);
                    add(
                        add(*c, scale(h, k)),
                        add(scale(r * th.cos(), e1), scale(r * th.sin(), e2)),
                    )
                })
                .collect()
        }
    }
}

/// A wireframe of `s`: circles of latitude and meridians, or rings and
/// generators over the extent the points need.
fn wireframe(s: &Surface, points: &[P3]) -> Vec<Vec<P3>> {
    const N: usize = 72;
    let ring = |c: P3, e1: P3, e2: P3, r: f64| -> Vec<P3> {
        (0..=N)
            .map(|i| {
                let a = TAU * i as f64 / N as f64;
                add(c, add(scale(r * a.cos(), e1), scale(r * a.sin(), e2)))
            })
            .collect()
    };
    let mut lines = Vec::new();
    match s {
        Surface::Sphere { c, r } => {
            let (x, y, z) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
            for k in 1..6 {
                let polar = PI * k as f64 / 6.0;
                lines.push(ring(
                    add(*c, scale(r * polar.cos(), z)),
                    x,
                    y,
                    r * polar.sin(),
                ));
            }
            for k in 0..6 {
                let az = PI * k as f64 / 6.0;
                let e = add(scale(az.cos(), x), scale(az.sin(), y));
                lines.push(ring(*c, e, z, *r));
            }
        }
        Surface::Cylinder { c, k, r } => {
            let k = unit(*k);
            let (e1, e2) = basis(k);
            let (lo, hi) = cylinder_extent(*c, k, *r, points);
            for h in [lo, 0.5 * (lo + hi), hi] {
                lines.push(ring(add(*c, scale(h, k)), e1, e2, *r));
            }
            for i in 0..8 {
                let a = TAU * i as f64 / 8.0;
                let off = add(scale(r * a.cos(), e1), scale(r * a.sin(), e2));
                let base = add(*c, off);
                lines.push(vec![add(base, scale(lo, k)), add(base, scale(hi, k))]);
            }
        }
    }
    lines
}

/// A wrapped path's surface part: from `t1`, turning by `sweep` about the
/// unit axis `k` through `c` while rising uniformly to `t2`'s height.
fn wrap_arc(c: P3, k: P3, sweep: f64, t1: P3, t2: P3) -> Vec<P3> {
    let (r1, r2) = (sub(t1, c), sub(t2, c));
    let (z1, z2) = (dot(r1, k), dot(r2, k));
    let radial = sub(r1, scale(z1, k));
    let side = cross(k, radial);
    let n = 48;
    (0..=n)
        .map(|i| {
            let s = i as f64 / n as f64;
            let th = s * sweep;
            let r = add(scale(th.cos(), radial), scale(th.sin(), side));
            add(c, add(r, scale(z1 + s * (z2 - z1), k)))
        })
        .collect()
}

/// Up to four panels, one per instant, on `root`.
fn panels<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    path: &Path,
    model: &Model,
    frames: &[Frame],
    (mid, half): (P3, f64),
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let root = root
        .titled(
            &format!("{}: surfaces and measured path", model.name),
            ("sans-serif", 22),
        )
        .map_err(|e| err(&e))?;
    let areas = root.split_evenly((2, 2));
    let range = |i: usize| (mid[i] - half)..(mid[i] + half);
    let scene = &model.scene;
    for (area, f) in areas.iter().zip(frames) {
        let mut chart = ChartBuilder::on(area)
            .caption(format!("t = {:.3} s", f.t), ("sans-serif", 18))
            .margin(8)
            .build_cartesian_3d(range(0), range(1), range(2))
            .map_err(|e| err(&e))?;
        chart.with_projection(|mut p| {
            p.pitch = 0.45;
            p.yaw = 0.65;
            p.scale = 0.85;
            p.into_matrix()
        });
        chart
            .configure_axes()
            .light_grid_style(WHITE.mix(0.0))
            .max_light_lines(1)
            .draw()
            .map_err(|e| err(&e))?;
        let xyz = |p: &P3| (p[0], p[1], p[2]);
        for s in &f.surfaces {
            for line in wireframe(s, &f.points) {
                chart
                    .draw_series(LineSeries::new(
                        line.iter().map(xyz),
                        SURFACE.stroke_width(1),
                    ))
                    .map_err(|e| err(&e))?;
            }
        }
        for &(i, j) in &scene.segments {
            let (a, b) = (f.points[i], f.points[j]);
            chart
                .draw_series(LineSeries::new([xyz(&a), xyz(&b)], SEGMENT.stroke_width(3)))
                .map_err(|e| err(&e))?;
        }
        for &(k, i, j) in &scene.arcs {
            let arc = geodesic(&f.surfaces[k], f.points[i], f.points[j]);
            chart
                .draw_series(LineSeries::new(arc.iter().map(xyz), PATH.stroke_width(3)))
                .map_err(|e| err(&e))?;
        }
        for (w, &(c, k, sweep)) in scene.wraps.iter().zip(&f.wraps) {
            let arc = wrap_arc(c, k, sweep, f.points[w.t1], f.points[w.t2]);
            chart
                .draw_series(LineSeries::new(arc.iter().map(xyz), PATH.stroke_width(3)))
                .map_err(|e| err(&e))?;
        }
        for ((name, _), p) in scene.points.iter().zip(&f.points) {
            if name.is_empty() {
                chart
                    .draw_series([Circle::new(xyz(p), 2, PATH.filled())])
                    .map_err(|e| err(&e))?;
                continue;
            }
            chart
                .draw_series([
                    Circle::new(xyz(p), 4, BLACK.filled()).into_dyn(),
                    Text::new(name.clone(), xyz(p), ("sans-serif", 14)).into_dyn(),
                ])
                .map_err(|e| err(&e))?;
        }
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sphere_geodesic_stays_on_the_sphere_and_joins_its_ends() {
        let s = Surface::Sphere {
            c: [1.0, 2.0, 3.0],
            r: 2.0,
        };
        let (a, b) = ([3.0, 2.0, 3.0], [1.0, 4.0, 3.0]);
        let arc = geodesic(&s, a, b);
        for p in &arc {
            let d = sub(*p, [1.0, 2.0, 3.0]);
            assert!((dot(d, d).sqrt() - 2.0).abs() < 1e-12);
        }
        assert!(dot(sub(arc[0], a), sub(arc[0], a)) < 1e-24);
        let end = *arc.last().unwrap();
        assert!(dot(sub(end, b), sub(end, b)) < 1e-24);
        // A quarter circle of radius 2 is π long.
        let len: f64 = arc
            .windows(2)
            .map(|w| dot(sub(w[1], w[0]), sub(w[1], w[0])).sqrt())
            .sum();
        assert!((len - PI).abs() < 1e-3);
    }

    #[test]
    fn a_cylinder_geodesic_turns_by_the_right_hand_rule() {
        let s = Surface::Cylinder {
            c: [0.0; 3],
            k: [0.0, 0.0, 1.0],
            r: 1.0,
        };
        // From +x to +y about +z is a quarter turn, rising by 1.
        let arc = geodesic(&s, [1.0, 0.0, 0.0], [0.0, 1.0, 1.0]);
        let mid = arc[arc.len() / 2];
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!((mid[0] - h).abs() < 1e-12 && (mid[1] - h).abs() < 1e-12);
        assert!((mid[2] - 0.5).abs() < 1e-12);
        // The other way round is three quarters.
        let back = geodesic(&s, [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]);
        let mid = back[back.len() / 2];
        assert!((mid[0] + h).abs() < 1e-12 && (mid[1] + h).abs() < 1e-12);
    }

    #[test]
    fn the_seed_scene_measures_the_muscle_length_the_model_outputs() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../examples/models/sphere_muscle.rs"
        );
        let model = sinew_codegen::parse_model_file(path).unwrap();
        let scene = &model.scene;
        let mut names: Vec<&str> = scene.points.iter().map(|p| p.0.as_str()).collect();
        names.sort_unstable();
        assert_eq!(names, ["A", "B", "P", "TA", "TB"]);
        assert_eq!(
            (scene.surfaces.len(), scene.segments.len(), scene.arcs.len()),
            (1, 2, 1)
        );
        // At several states, the drawn path is as long as the output L_tot.
        let p = model.default_params();
        let n = model.nq();
        let ts: Vec<f64> = (0..4).map(f64::from).collect();
        let xs: Vec<Vec<f64>> = ts
            .iter()
            .map(|t| vec![0.6 + 0.3 * t, -1.0 + t, 0.0, 0.0])
            .collect();
        let frames = evaluate(&model, &p, &ts, &xs);
        for (f, x) in frames.iter().zip(&xs) {
            let dist = |a: P3, b: P3| dot(sub(a, b), sub(a, b)).sqrt();
            let mut len: f64 = scene
                .segments
                .iter()
                .map(|&(i, j)| dist(f.points[i], f.points[j]))
                .sum();
            for &(k, i, j) in &scene.arcs {
                let arc = geodesic(&f.surfaces[k], f.points[i], f.points[j]);
                len += arc.windows(2).map(|w| dist(w[0], w[1])).sum::<f64>();
            }
            let e = model.evaluate(&p, &x[..n], &x[n..]).unwrap();
            assert!(
                (len - e.outputs[0]).abs() < 1e-3,
                "{len} vs {}",
                e.outputs[0]
            );
        }
    }

    #[test]
    fn the_drawn_wrapped_path_is_as_long_as_the_model_says() {
        // elbow_wrap: a chain over a sphere and a cylinder, and a wrap; the
        // polyline of segments and arcs (helices) has each path's length.
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../examples/models/elbow_wrap.rs"
        );
        let model = sinew_codegen::parse_model_file(path).unwrap();
        let scene = &model.scene;
        assert_eq!(scene.wraps.len(), 3);
        let p = model.default_params();
        let names: Vec<&str> = model.outputs.iter().map(|o| o.name.as_str()).collect();
        let ts: Vec<f64> = (0..4).map(f64::from).collect();
        let xs: Vec<Vec<f64>> = ts
            .iter()
            .map(|t| vec![0.3 - 0.2 * t, 0.2 + 0.7 * t, 0.0, 0.0])
            .collect();
        let frames = evaluate(&model, &p, &ts, &xs);
        let dist = |a: P3, b: P3| dot(sub(a, b), sub(a, b)).sqrt();
        for (f, x) in frames.iter().zip(&xs) {
            let mut len: f64 = scene
                .segments
                .iter()
                .map(|&(i, j)| dist(f.points[i], f.points[j]))
                .sum();
            for (w, &(c, k, sweep)) in scene.wraps.iter().zip(&f.wraps) {
                let arc = wrap_arc(c, k, sweep, f.points[w.t1], f.points[w.t2]);
                // The arc ends at the second tangent point.
                assert!(dist(*arc.last().unwrap(), f.points[w.t2]) < 1e-12);
                len += arc.windows(2).map(|w| dist(w[0], w[1])).sum::<f64>();
            }
            let e = model.evaluate(&p, &x[..2], &x[2..]).unwrap();
            let want = e.outputs[names.iter().position(|n| *n == "flexor_length").unwrap()]
                + e.outputs[names.iter().position(|n| *n == "extensor_length").unwrap()];
            assert!((len - want).abs() < 1e-5, "{len} vs {want}");
        }
    }
}
