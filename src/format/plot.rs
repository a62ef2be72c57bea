//! Static plots (PNG and SVG) for reports: Bode diagrams, fits, sweeps.
//!
//! A [`Figure`] is a column of [`Panel`]s sharing a width; each panel has lines and/or
//! markers, optionally logarithmic axes. Text is drawn with the bundled DejaVu Sans
//! (assets/fonts), so a plot looks the same on any machine, with or without system fonts.
//! Files are written atomically, like every other output.

use crate::format::record::{self, RecordError};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// A solid line.
    Line,
    /// A dashed line (for closed-form or reference curves).
    Dashed,
    /// Circle markers (for measured or simulated points).
    Markers,
}

/// One curve of a panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// Legend text.
    pub name: String,
    /// (x, y) points, in order of x for lines.
    pub points: Vec<(f64, f64)>,
    /// How to draw it.
    pub style: Style,
    /// Index into the palette; series of the same thing across panels share it.
    pub color: usize,
}

/// One chart.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    /// Title above the chart.
    pub title: String,
    /// X axis label (with unit).
    pub x_label: String,
    /// Y axis label (with unit).
    pub y_label: String,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// The curves.
    pub series: Vec<Curve>,
}

/// A column of panels.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Width, px.
    pub width_px: u32,
    /// Height of each panel, px.
    pub panel_height_px: u32,
    /// The panels, top to bottom.
    pub panels: Vec<Panel>,
}

/// A plot that could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Nothing finite to draw in a panel.
    #[error("{path}: panel '{panel}': no finite data to plot")]
    NoData {
        /// The output file.
        path: String,
        /// The panel title.
        panel: String,
    },
    /// Drawing failed.
    #[error("{path}: cannot draw the plot: {reason}")]
    Draw {
        /// The output file.
        path: String,
        /// Why.
        reason: String,
    },
    /// Writing failed.
    #[error(transparent)]
    Write(#[from] RecordError),
}

// Ten colours (matplotlib's tab10), so that a workprec plot of seven methods or a
// comparison of four actuators never draws two series alike (six repeated the first).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
];

/// A tick label on a log axis: plotters places the ticks at powers of ten computed in
/// floating point (0.09999999999999999, 9.999999999999999e-5), which its own formatter
/// prints in full; this rounds the mantissa to two significant digits and writes
/// 0.001 to 1000 as plain numbers and the rest as `1e-6`, `2.5e-7`.
fn log_tick(v: &f64) -> String {
    let v = *v;
    if !(v > 0.0 && v.is_finite()) {
        return format!("{v}");
    }
    let mut e = v.log10().floor();
    let mut m = (v / 10f64.powf(e) * 10.0).round() / 10.0;
    if m >= 10.0 {
        m /= 10.0;
        e += 1.0;
    }
    let e = e as i32;
    if (-3..=3).contains(&e) {
        let decimals = (-e + i32::from(m.fract() != 0.0)).max(0) as usize;
        format!("{:.decimals$}", m * 10f64.powi(e))
    } else if m == 1.0 {
        format!("1e{e}")
    } else {
        format!("{m}e{e}")
    }
}

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn register_font() {
    REGISTER.call_once(|| {
        // The bundled font is valid; if registration ever failed, text would be missing,
        // not wrong, so there is nothing better to do than go on.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

fn range(vals: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return None;
    }
    if log {
        // A decade-aligned range reads better on a log axis.
        let (l, h) = (
            lo.log10().floor(),
            hi.log10().ceil().max(lo.log10().floor() + 1.0),
        );
        Some((10f64.powf(l), 10f64.powf(h)))
    } else {
        let pad = if hi > lo {
            0.05 * (hi - lo)
        } else {
            0.5 * lo.abs().max(1e-12)
        };
        Some((lo - pad, hi + pad))
    }
}

fn draw_err(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    path: &Path,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let no_data = || PlotError::NoData {
        path: path.display().to_string(),
        panel: panel.title.clone(),
    };
    let pts = || panel.series.iter().flat_map(|s| s.points.iter());
    let (x0, x1) = range(pts().map(|p| p.0), panel.log_x).ok_or_else(no_data)?;
    let (y0, y1) = range(pts().map(|p| p.1), panel.log_y).ok_or_else(no_data)?;
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(&panel.title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(72);
    // plotters types a log axis differently from a linear one, hence four arms.
    macro_rules! finish {
        ($chart:expr) => {{
            let mut chart = $chart.map_err(|e| draw_err(path, e))?;
            let mut mesh = chart.configure_mesh();
            mesh.x_desc(&panel.x_label)
                .y_desc(&panel.y_label)
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 16));
            if panel.log_x {
                mesh.x_label_formatter(&log_tick);
            }
            if panel.log_y {
                mesh.y_label_formatter(&log_tick);
            }
            mesh.draw().map_err(|e| draw_err(path, e))?;
            for s in &panel.series {
                let color = PALETTE[s.color % PALETTE.len()];
                let finite: Vec<(f64, f64)> = s
                    .points
                    .iter()
                    .copied()
                    .filter(|p| {
                        p.0.is_finite()
                            && p.1.is_finite()
                            && (!panel.log_x || p.0 > 0.0)
                            && (!panel.log_y || p.1 > 0.0)
                    })
                    .collect();
                let legend_style = color.stroke_width(2);
                match s.style {
                    Style::Line => {
                        chart
                            .draw_series(LineSeries::new(finite, color.stroke_width(2)))
                            .map_err(|e| draw_err(path, e))?
                            .label(&s.name)
                            .legend(move |(x, y)| {
                                PathElement::new(vec![(x, y), (x + 20, y)], legend_style)
                            });
                    }
                    Style::Dashed => {
                        chart
                            .draw_series(DashedLineSeries::new(finite, 6, 4, color.stroke_width(2)))
                            .map_err(|e| draw_err(path, e))?
                            .label(&s.name)
                            .legend(move |(x, y)| {
                                PathElement::new(vec![(x, y), (x + 20, y)], legend_style)
                            });
                    }
                    Style::Markers => {
                        chart
                            .draw_series(
                                finite
                                    .into_iter()
                                    .map(|p| Circle::new(p, 3, color.filled())),
                            )
                            .map_err(|e| draw_err(path, e))?
                            .label(&s.name)
                            .legend(move |(x, y)| Circle::new((x + 10, y), 3, color.filled()));
                    }
                }
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .draw()
                .map_err(|e| draw_err(path, e))?;
        }};
    }
    match (panel.log_x, panel.log_y) {
        (false, false) => finish!(builder.build_cartesian_2d(x0..x1, y0..y1)),
        (true, false) => finish!(builder.build_cartesian_2d((x0..x1).log_scale(), y0..y1)),
        (false, true) => finish!(builder.build_cartesian_2d(x0..x1, (y0..y1).log_scale())),
        (true, true) => {
            finish!(builder.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale()))
        }
    }
    Ok(())
}

fn draw_figure<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    fig: &Figure,
    path: &Path,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    let areas = root.split_evenly((fig.panels.len().max(1), 1));
    for (area, panel) in areas.iter().zip(&fig.panels) {
        draw_panel(area, panel, path)?;
    }
    root.present().map_err(|e| draw_err(path, e))
}

impl Figure {
    /// Total height, px.
    pub fn height_px(&self) -> u32 {
        self.panel_height_px * self.panels.len().max(1) as u32
    }

    /// Writes the figure as a PNG.
    pub fn write_png(&self, path: &Path) -> Result<(), PlotError> {
        register_font();
        let (w, h) = (self.width_px, self.height_px());
        let mut pixels = vec![0u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
            draw_figure(root, self, path)?;
        }
        let mut png = Vec::new();
        encode_png(&pixels, w, h, &mut png).map_err(|e| draw_err(path, e))?;
        Ok(record::write_bytes(path, &png)?)
    }

    /// Writes the figure as an SVG.
    pub fn write_svg(&self, path: &Path) -> Result<(), PlotError> {
        register_font();
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (self.width_px, self.height_px()))
                .into_drawing_area();
            draw_figure(root, self, path)?;
        }
        Ok(record::write_text(path, &svg)?)
    }
}

/// PNG-encodes an RGB8 buffer.
fn encode_png(rgb: &[u8], w: u32, h: u32, out: &mut Vec<u8>) -> Result<(), String> {
    use image::ImageEncoder;
    image::codecs::png::PngEncoder::new(out)
        .write_image(rgb, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn figure() -> Figure {
        let f: Vec<f64> = (0..50)
            .map(|k| 10f64.powf(-1.0 + 3.0 * k as f64 / 49.0))
            .collect();
        Figure {
            width_px: 800,
            panel_height_px: 300,
            panels: vec![
                Panel {
                    title: "magnitude".into(),
                    x_label: "f [Hz]".into(),
                    y_label: "|Z| [N·m·s/rad]".into(),
                    log_x: true,
                    log_y: true,
                    series: vec![
                        Curve {
                            name: "closed form".into(),
                            points: f.iter().map(|&x| (x, 1.0 / (1.0 + x))).collect(),
                            style: Style::Dashed,
                            color: 0,
                        },
                        Curve {
                            name: "simulated".into(),
                            points: f.iter().map(|&x| (x, 1.0 / (1.0 + x))).collect(),
                            style: Style::Markers,
                            color: 1,
                        },
                    ],
                },
                Panel {
                    title: "phase".into(),
                    x_label: "f [Hz]".into(),
                    y_label: "phase [deg]".into(),
                    log_x: true,
                    log_y: false,
                    series: vec![Curve {
                        name: "closed form".into(),
                        points: f.iter().map(|&x| (x, -x.atan().to_degrees())).collect(),
                        style: Style::Line,
                        color: 0,
                    }],
                },
            ],
        }
    }

    #[test]
    fn log_ticks_read_as_their_powers_of_ten() {
        // What plotters hands the formatter on a log axis, and a few in between.
        for (v, want) in [
            (0.09999999999999999, "0.1"),
            (9.999999999999999e-5, "1e-4"),
            (1.0000000000000002e-6, "1e-6"),
            (1.0, "1"),
            (999.9999999999999, "1000"),
            (1e4, "1e4"),
            (0.001, "0.001"),
            (0.25, "0.25"),
            (2.5e-7, "2.5e-7"),
            (20.0, "20"),
        ] {
            assert_eq!(log_tick(&v), want, "{v:e}");
        }
    }

    #[test]
    fn png_decodes_with_the_stated_size_and_has_ink() {
        let dir = std::env::temp_dir().join(format!("svasim-plot-{}", std::process::id()));
        let path = dir.join("bode.png");
        figure().write_png(&path).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (800, 600));
        // Not a blank canvas: some pixels are neither white nor near-white.
        let inked = img
            .pixels()
            .filter(|p| p.0.iter().any(|&c| c < 128))
            .count();
        assert!(inked > 2000, "{inked} dark pixels");
        let svg_path = dir.join("bode.svg");
        figure().write_svg(&svg_path).unwrap();
        let svg = std::fs::read_to_string(&svg_path).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("magnitude") && svg.contains("<circle"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_panel_with_no_finite_data_is_an_error_and_writes_nothing() {
        let mut fig = figure();
        fig.panels[1].series[0].points = vec![(f64::NAN, 1.0)];
        let dir = std::env::temp_dir().join(format!("svasim-plot-empty-{}", std::process::id()));
        let path = dir.join("x.png");
        let err = fig.write_png(&path).unwrap_err().to_string();
        assert!(err.contains("phase") && err.contains("x.png"), "{err}");
        assert!(!path.exists());
    }
}
