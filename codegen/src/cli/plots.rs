//! Plots of a simulation, as SVG and PNG: the coordinates over time, the
//! relative energy drift, and each output (or outputs over a coordinate,
//! for `sweep`). Neither needs a font library:
//! SVG keeps text as text, and the PNG's text is drawn from built-in glyphs
//! ([`super::bitmap_text`]).

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::bitmap_text::GlyphText;

/// One curve: a name and its values at the sample times.
pub struct Curve<'a> {
    pub name: &'a str,
    pub values: Vec<f64>,
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

const SIZE: (u32, u32) = (900, 450);

/// Draws `curves` against `t` into `stem`.svg and `stem`.png, titled
/// `title`; returns the two files.
pub fn plot(
    stem: &Path,
    title: &str,
    (x_label, y_label): (&str, &str),
    t: &[f64],
    curves: &[Curve<'_>],
) -> Result<[PathBuf; 2], String> {
    let svg = stem.with_extension("svg");
    draw(
        SVGBackend::new(&svg, SIZE).into_drawing_area(),
        &svg,
        title,
        (x_label, y_label),
        t,
        curves,
    )?;
    let png = stem.with_extension("png");
    let mut pixels = vec![0u8; 3 * (SIZE.0 * SIZE.1) as usize];
    draw(
        GlyphText(BitMapBackend::with_buffer(&mut pixels, SIZE)).into_drawing_area(),
        &png,
        title,
        (x_label, y_label),
        t,
        curves,
    )?;
    write_png(&png, SIZE, &pixels)?;
    Ok([svg, png])
}

/// An RGB buffer of `size` as a PNG file. Default compression: `Best` made
/// files 1.3% smaller and took most of a short simulate's wall time
/// (sphere_muscle_wrapped, whole process: 134 ms with it, 75 ms without).
pub fn write_png(path: &Path, size: (u32, u32), rgb: &[u8]) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let file = std::fs::File::create(path).map_err(|e| err(&e))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), size.0, size.1);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Default);
    enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    let mut w = enc.write_header().map_err(|e| err(&e))?;
    w.write_image_data(rgb).map_err(|e| err(&e))?;
    w.finish().map_err(|e| err(&e))
}

/// The chart itself, on any backend; `path` names it in errors.
fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    path: &Path,
    title: &str,
    (x_label, y_label): (&str, &str),
    t: &[f64],
    curves: &[Curve<'_>],
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for c in curves {
        for v in c.values.iter().filter(|v| v.is_finite()) {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
    }
    if !lo.is_finite() || !hi.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        lo.abs().max(1e-300) * 0.05 + 1e-300
    };
    let (t0, t1) = (
        t.first().copied().unwrap_or(0.0),
        t.last().copied().unwrap_or(1.0),
    );
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(70)
        .build_cartesian_2d(t0..t1.max(t0 + f64::EPSILON), (lo - pad)..(hi + pad))
        .map_err(|e| err(&e))?;
    // Tiny or huge ranges (an energy drift) read only in scientific notation.
    let scientific = hi.abs().max(lo.abs()) < 1e-2 || hi.abs().max(lo.abs()) >= 1e5;
    let span = hi - lo;
    let fmt = move |v: &f64| {
        if v.abs() < 1e-9 * span {
            "0".to_string()
        } else if scientific {
            format!("{v:.2e}")
        } else {
            // Enough decimals that neighbouring ticks differ.
            let digits = (2.0 - span.max(1e-300).log10().floor()).clamp(1.0, 8.0) as usize;
            format!("{v:.digits$}")
        }
    };
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .y_label_formatter(&fmt)
        .draw()
        .map_err(|e| err(&e))?;
    for (i, c) in curves.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        chart
            .draw_series(LineSeries::new(
                t.iter().copied().zip(c.values.iter().copied()),
                color.stroke_width(2),
            ))
            .map_err(|e| err(&e))?
            .label(c.name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    if curves.len() > 1 {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// The plots of one run; returns the files written.
pub fn all(
    dir: &Path,
    t: &[f64],
    coordinates: &[Curve<'_>],
    energy: &[f64],
    outputs: &[Curve<'_>],
) -> Result<Vec<PathBuf>, String> {
    let mut files = Vec::new();
    files.extend(plot(
        &dir.join("coordinates"),
        "generalized coordinates",
        ("t [s]", "q"),
        t,
        coordinates,
    )?);
    let e0 = energy.first().copied().unwrap_or(0.0);
    let drift: Vec<f64> = energy
        .iter()
        .map(|e| (e - e0) / e0.abs().max(f64::MIN_POSITIVE))
        .collect();
    files.extend(plot(
        &dir.join("energy_drift"),
        "relative energy drift (E − E₀)/|E₀|",
        ("t [s]", "drift"),
        t,
        &[Curve {
            name: "energy",
            values: drift,
        }],
    )?);
    for o in outputs {
        let stem = dir.join(format!("output_{}", o.name));
        files.extend(plot(
            &stem,
            o.name,
            ("t [s]", o.name),
            t,
            std::slice::from_ref(o),
        )?);
    }
    Ok(files)
}
