//! SVG figures with plotters, one function per figure of the paper (Figs. 3–7) and the
//! calculator's speed against error. Each takes plain data (built by
//! `crate::calibrate::figures` from the tables and runs) and writes one SVG file
//! atomically. Axes carry their units; the legend sits in a panel beside the plot, one
//! entry per series, so a figure's series can be counted from its text.
//!
//! Log axes are drawn by plotting `log10` of the values on a linear axis whose tick labels
//! show the values themselves.

use crate::error::{HaffError, Result};
use plotters::prelude::*;
use std::path::Path;

/// A labelled curve: `(legend entry, [(x, y)])`.
pub type Curve = (String, Vec<(f64, f64)>);

/// A labelled set of points with errors: `(legend entry, [(x, y, error of y)])`.
pub type ErrorCurve = (String, Vec<(f64, f64, f64)>);

/// How a series is drawn.
#[derive(Debug, Clone, PartialEq)]
pub enum Style {
    /// Solid line.
    Line,
    /// Dashed line (theory and reference levels).
    Dashed,
    /// Markers.
    Points,
    /// Markers joined by a line.
    LinePoints,
    /// Markers with symmetric vertical error bars (one half-width per point).
    ErrorBars(Vec<f64>),
}

/// One series of a figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry.
    pub label: String,
    /// Points `(x, y)` in the axes' units.
    pub points: Vec<(f64, f64)>,
    /// Drawing style.
    pub style: Style,
    /// Colour index into a fixed palette (series of one kind share a colour).
    pub color: usize,
}

/// Axes and series of a figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Caption.
    pub title: String,
    /// x-axis label, with units.
    pub x_label: String,
    /// y-axis label, with units.
    pub y_label: String,
    /// Logarithmic x axis.
    pub x_log: bool,
    /// Logarithmic y axis.
    pub y_log: bool,
    /// The series, drawn in order.
    pub series: Vec<Series>,
}

fn color(i: usize) -> RGBColor {
    const P: [RGBColor; 10] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    P[i % P.len()]
}

/// Axis label at `v` (log10 of the value on log axes). On a log axis spanning at least two
/// decades only the powers of ten are labelled (the others would print rounded values at
/// unround positions); shorter log axes label every tick with three significant digits.
fn tick(v: f64, log: bool, log_span: f64) -> String {
    if log && log_span >= 2.0 {
        if (v - v.round()).abs() > 1e-6 {
            return String::new();
        }
        let k = v.round() as i32;
        return if (-3..=3).contains(&k) {
            let x = 10f64.powi(k);
            let s = format!("{x:.3}");
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            format!("1e{k}")
        };
    }
    let x = if log { 10f64.powf(v) } else { v };
    if x == 0.0 {
        "0".into()
    } else if x.abs() >= 1e-3 && x.abs() < 1e4 {
        let s = format!("{x:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{x:.1e}")
    }
}

fn err(e: impl std::fmt::Display) -> HaffError {
    HaffError::Drawing {
        reason: e.to_string(),
    }
}

/// Draw `fig` as SVG into a string (width × height pixels).
pub fn render(fig: &Figure, size: (u32, u32)) -> Result<String> {
    let tx = |v: f64| if fig.x_log { v.log10() } else { v };
    let ty = |v: f64| if fig.y_log { v.log10() } else { v };
    let ok = |(x, y): &(f64, f64)| {
        x.is_finite() && y.is_finite() && (!fig.x_log || *x > 0.0) && (!fig.y_log || *y > 0.0)
    };
    let mut data: Vec<Vec<(f64, f64, f64)>> = Vec::new(); // transformed (x, y, error half-width in y units)
    for s in &fig.series {
        let errs: Vec<f64> = match &s.style {
            Style::ErrorBars(e) => e.clone(),
            _ => vec![0.0; s.points.len()],
        };
        data.push(
            s.points
                .iter()
                .zip(errs)
                .filter(|(p, _)| ok(p))
                .map(|(p, e)| (tx(p.0), p.1, e))
                .collect(),
        );
    }
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for d in &data {
        for &(x, y, e) in d {
            x0 = x0.min(x);
            x1 = x1.max(x);
            for v in [y - e, y + e] {
                if !fig.y_log || v > 0.0 {
                    y0 = y0.min(ty(v));
                    y1 = y1.max(ty(v));
                }
            }
        }
    }
    if !(x0.is_finite() && y0.is_finite()) {
        return Err(HaffError::EmptyFigure {
            title: fig.title.clone(),
        });
    }
    let pad = |a: f64, b: f64| {
        let w = if b > a {
            0.04 * (b - a)
        } else {
            0.5 * a.abs().max(1e-3)
        };
        (a - w, b + w)
    };
    let ((x0, x1), (y0, y1)) = (pad(x0, x1), pad(y0, y1));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let legend_w = (size.0 as f64 * 0.35) as u32;
        let (plot, legend) = root.split_horizontally(size.0 - legend_w);
        let xf = |v: &f64| tick(*v, fig.x_log, x1 - x0);
        let yf = |v: &f64| tick(*v, fig.y_log, y1 - y0);
        let mut chart = ChartBuilder::on(&plot)
            .caption(&fig.title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(fig.x_label.as_str())
            .y_desc(fig.y_label.as_str())
            .x_label_formatter(&xf)
            .y_label_formatter(&yf)
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err)?;
        for (s, d) in fig.series.iter().zip(&data) {
            let c = color(s.color);
            let pts: Vec<(f64, f64)> = d.iter().map(|&(x, y, _)| (x, ty(y))).collect();
            match &s.style {
                Style::Line => {
                    chart
                        .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                        .map_err(err)?;
                }
                Style::Dashed => {
                    chart
                        .draw_series(DashedLineSeries::new(pts, 6, 4, c.stroke_width(2)))
                        .map_err(err)?;
                }
                Style::LinePoints => {
                    chart
                        .draw_series(LineSeries::new(pts.clone(), c.stroke_width(1)))
                        .map_err(err)?;
                    chart
                        .draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))
                        .map_err(err)?;
                }
                Style::Points => {
                    chart
                        .draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))
                        .map_err(err)?;
                }
                Style::ErrorBars(_) => {
                    chart
                        .draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))
                        .map_err(err)?;
                    let bars = d
                        .iter()
                        .filter(|&&(_, y, e)| e > 0.0 && (!fig.y_log || y - e > 0.0))
                        .map(|&(x, y, e)| {
                            PathElement::new(
                                vec![(x, ty(y - e)), (x, ty(y + e))],
                                c.stroke_width(1),
                            )
                        });
                    chart.draw_series(bars).map_err(err)?;
                }
            }
        }
        // legend panel: one entry per series
        let n = fig.series.len().max(1) as i32;
        let line_h = ((size.1 as i32 - 40) / n).clamp(9, 20);
        let font = (line_h - 2).clamp(8, 12);
        for (i, s) in fig.series.iter().enumerate() {
            let y = 30 + i as i32 * line_h;
            let c = color(s.color);
            match s.style {
                Style::Points | Style::LinePoints | Style::ErrorBars(_) => legend
                    .draw(&Circle::new((14, y), 4, c.filled()))
                    .map_err(err)?,
                Style::Line | Style::Dashed => legend
                    .draw(&PathElement::new(vec![(4, y), (26, y)], c.stroke_width(2)))
                    .map_err(err)?,
            }
            legend
                .draw(&Text::new(
                    s.label.clone(),
                    (32, y - font / 2),
                    ("sans-serif", font),
                ))
                .map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// Draw `fig` into the SVG file `path` (atomically), 1000 × 640 pixels.
pub fn write(fig: &Figure, path: &Path) -> Result<()> {
    let svg = render(fig, (1000, 640))?;
    crate::io::write_atomic(path, svg.as_bytes())
}

/// One solid line per curve, in palette order.
fn line_series(curves: &[Curve]) -> Vec<Series> {
    curves
        .iter()
        .enumerate()
        .map(|(i, (l, p))| Series {
            label: l.clone(),
            points: p.clone(),
            style: Style::Line,
            color: i,
        })
        .collect()
}

/// Fig. 6: the Haff collapse. `curves` are `(label, [(τ, T/T(0))])`, one per scene; the
/// reference `(1 + τ)^{−2}` (Eq. 4) is added over the range of τ. Log–log.
pub fn collapse(path: &Path, curves: &[Curve]) -> Result<()> {
    let mut series = line_series(curves);
    let tmax = curves
        .iter()
        .flat_map(|c| c.1.iter().map(|p| p.0))
        .fold(0.0, f64::max);
    let tmin = curves
        .iter()
        .flat_map(|c| c.1.iter().map(|p| p.0))
        .filter(|&t| t > 0.0)
        .fold(f64::INFINITY, f64::min);
    if tmax > 0.0 && tmin.is_finite() {
        let pts = (0..=100)
            .map(|k| tmin * (tmax / tmin).powf(k as f64 / 100.0))
            .map(|t| (t, (1.0 + t).powi(-2)))
            .collect();
        series.push(Series {
            label: "Haff's law (1 + τ)^-2".into(),
            points: pts,
            style: Style::Dashed,
            color: 7,
        });
    }
    write(
        &Figure {
            title: "Fig. 6: Haff collapse".into(),
            x_label: "τ (Haff time, dimensionless)".into(),
            y_label: "T/T(0) (dimensionless)".into(),
            x_log: true,
            y_log: true,
            series,
        },
        path,
    )
}

/// Figs. 3–5: one temperature ratio against time. `runs` are `(label, [(t, ratio)])`;
/// `levels` horizontal reference values `(label, value)` (equipartition, predictions),
/// drawn dashed over the time range; `theory` mean-field curves `(label, [(t, ratio)])`,
/// dashed. Log time axis.
pub fn ratios(
    path: &Path,
    title: &str,
    ratio_label: &str,
    runs: &[Curve],
    levels: &[(String, f64)],
    theory: &[Curve],
) -> Result<()> {
    let mut series = line_series(runs);
    let ts = runs
        .iter()
        .flat_map(|c| c.1.iter().map(|p| p.0))
        .filter(|&t| t > 0.0);
    let (tmin, tmax) = ts.fold((f64::INFINITY, 0.0f64), |(a, b), t| (a.min(t), b.max(t)));
    for (k, (l, v)) in levels.iter().enumerate() {
        if tmax > 0.0 {
            series.push(Series {
                label: l.clone(),
                points: (0..=60)
                    .map(|k| (tmin * (tmax / tmin).powf(k as f64 / 60.0), *v))
                    .collect(),
                style: Style::Dashed,
                color: 7 + k % 3,
            });
        }
    }
    for (k, (l, p)) in theory.iter().enumerate() {
        series.push(Series {
            label: l.clone(),
            points: p.clone(),
            style: Style::Dashed,
            color: k,
        });
    }
    write(
        &Figure {
            title: title.into(),
            x_label: "time t [d sqrt(m/T(0))]".into(),
            y_label: format!("{ratio_label} (dimensionless)"),
            x_log: true,
            y_log: false,
            series,
        },
        path,
    )
}

/// Fig. 7: `D_RS` and `D_RR` against ξ in units of `⟨1⟩_SS = 4π d²`. `theory` holds
/// `(ξ, D_RR/⟨1⟩_SS, D_RS/⟨1⟩_SS)` of the calculator; `fits` one series per α of
/// `(ξ, D_RS/⟨1⟩_SS, error)` from the DEM.
pub fn d_coefficients(path: &Path, theory: &[(f64, f64, f64)], fits: &[ErrorCurve]) -> Result<()> {
    let mut series = vec![
        Series {
            label: "D_RR (mean field, exact)".into(),
            points: theory.iter().map(|t| (t.0, t.1)).collect(),
            style: Style::Line,
            color: 0,
        },
        Series {
            label: "D_RS (mean field, closed form)".into(),
            points: theory.iter().map(|t| (t.0, t.2)).collect(),
            style: Style::Dashed,
            color: 1,
        },
    ];
    for (k, (l, p)) in fits.iter().enumerate() {
        series.push(Series {
            label: l.clone(),
            points: p.iter().map(|q| (q.0, q.1)).collect(),
            style: Style::ErrorBars(p.iter().map(|q| q.2).collect()),
            color: 2 + k,
        });
    }
    write(
        &Figure {
            title: "Fig. 7: D_RS and D_RR against aspect ratio".into(),
            x_label: "aspect ratio ξ (dimensionless)".into(),
            y_label: "D / <1>_SS  (<1>_SS = 4π d^2)".into(),
            x_log: false,
            y_log: false,
            series,
        },
        path,
    )
}

/// The calculator's speed against its achieved error, one series per (target,
/// evaluator): `(label, [(achieved relative error, seconds)])`. Log–log.
pub fn speed_error(path: &Path, series: &[Curve]) -> Result<()> {
    let series = series
        .iter()
        .enumerate()
        .map(|(i, (l, p))| Series {
            label: l.clone(),
            points: p.clone(),
            style: Style::LinePoints,
            color: i,
        })
        .collect();
    write(
        &Figure {
            title: "Calculator: time against achieved error".into(),
            x_label: "achieved relative error (dimensionless)".into(),
            y_label: "time [s]".into(),
            x_log: true,
            y_log: true,
            series,
        },
        path,
    )
}
