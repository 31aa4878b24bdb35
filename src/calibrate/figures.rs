//! The paper's figures from the committed tables and the run outputs alone: the data
//! behind each [`crate::plot`] function, read from `d_rs_fit.csv`, the runs directory and,
//! when given, predicted ratios and mean-field curves (issue 5's `hcs`/`evolve`).

use super::calibration::{Calibration, Predictions};
use super::error::{CalibrateError, Result};
use super::fit::{gamma_o, number_density};
use super::runner::SceneSpec;
use super::sweep::{DONE_MARKER, LoadedRun};
use super::tables::fit_table;
use super::timeseries::{Ratio, Timeseries};
use crate::geometry::Rod;
use crate::plot::{self, Curve, ErrorCurve};
use crate::table::Table;
use crate::theory::{Method, brackets, cooling, reference};
use std::path::{Path, PathBuf};

/// A fitted `D_RS` for (ξ, α) over all β, as read from `d_rs_fit.csv`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitPoint {
    /// ξ.
    pub xi: f64,
    /// α.
    pub alpha: f64,
    /// Fitted `D_RS` (units `d²`; `None` where not constrained).
    pub d_rs: Option<f64>,
    /// Its uncertainty (units `d²`).
    pub error: Option<f64>,
    /// Exact mean-field `D_RS` (units `d²`).
    pub d_rs_exact: f64,
    /// `D_RR` (units `d²`).
    pub d_rr: f64,
    /// χ used in τ.
    pub chi: f64,
}

/// The `beta = all` rows of a `d_rs_fit.csv` table.
pub fn fit_points(t: &Table) -> Result<Vec<FitPoint>> {
    let col = |name: &str| {
        t.numbers(name)
            .ok_or_else(|| CalibrateError::MissingColumn {
                table: "d_rs_fit",
                column: name.to_string(),
            })
    };
    let (xi, alpha, d, e, ex, rr, chi) = (
        col("xi")?,
        col("alpha")?,
        col("d_rs_fit")?,
        col("d_rs_fit_err")?,
        col("d_rs_exact")?,
        col("d_rr")?,
        col("chi")?,
    );
    let b = t
        .column("beta")
        .ok_or_else(|| CalibrateError::MissingColumn {
            table: "d_rs_fit",
            column: "beta".into(),
        })?;
    let mut v = Vec::new();
    for i in 0..t.rows.len() {
        if t.rows[i][b] == "all" {
            let need = |x: Option<f64>, what: &'static str| {
                x.ok_or(CalibrateError::IncompleteFitRow { row: i + 1, what })
            };
            v.push(FitPoint {
                xi: need(xi[i], "xi")?,
                alpha: need(alpha[i], "alpha")?,
                d_rs: d[i],
                error: e[i],
                d_rs_exact: need(ex[i], "d_rs_exact")?,
                d_rr: need(rr[i], "d_rr")?,
                chi: need(chi[i], "chi")?,
            });
        }
    }
    Ok(v)
}

/// Every finished run under `runs` (marker `calibrate.done`), in the order of
/// [`super::grid::Grid::scenes`] (by α, ξ, β, seed; then N, η, end temperature),
/// optionally only those with `n` particles and the given damping.
pub fn scan_runs(
    runs: &Path,
    n: Option<u64>,
    damping: Option<crate::dem::state::Damping>,
) -> Result<Vec<(SceneSpec, Timeseries)>> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(runs)
        .map_err(|error| CalibrateError::Dir {
            action: "reading",
            path: runs.to_path_buf(),
            error,
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join(DONE_MARKER).is_file())
        .collect();
    dirs.sort();
    let mut v = Vec::new();
    for d in dirs {
        let spec: SceneSpec = serde_json::from_str(&std::fs::read_to_string(d.join(DONE_MARKER))?)
            .map_err(|error| CalibrateError::BadMarker {
                dir: d.clone(),
                error,
            })?;
        if n.is_some_and(|n| n != spec.n) || damping.is_some_and(|x| x != spec.damping) {
            continue;
        }
        v.push((spec, Timeseries::read(&d.join("timeseries.csv"))?));
    }
    sort_runs(&mut v);
    Ok(v)
}

fn label(s: &SceneSpec) -> String {
    format!("ξ={} β={} α={}", s.xi, s.beta, s.alpha)
}

/// Order runs as [`super::grid::Grid::scenes`] does for sorted grids: by α, ξ, β, seed,
/// then N, η, end temperature (numerically, unlike directory names).
pub fn sort_runs(v: &mut [(SceneSpec, Timeseries)]) {
    let key = |s: &SceneSpec| {
        [
            s.alpha,
            s.xi,
            s.beta,
            s.seed as f64,
            s.n as f64,
            s.eta,
            s.until_temperature,
        ]
    };
    v.sort_by(|a, b| {
        key(&a.0)
            .iter()
            .zip(key(&b.0))
            .map(|(x, y)| x.total_cmp(&y))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
}

/// Fig. 6 from runs (seed `seed` of each scene) and fits: `T/T(0)` against
/// `τ = (1−α²)/2 · n χ Γ̃_o(D_RR, D_RS fitted) · √T(0) · t` (theory notes [§5](crate::theory::notes::cooling)); where `D_RS`
/// is not constrained (β = 1 only), the exact value (it does not enter at β = 1).
pub fn collapse(
    path: &Path,
    runs: &[(SceneSpec, Timeseries)],
    fits: &[FitPoint],
    seed: u64,
) -> Result<usize> {
    let mut curves = Vec::new();
    for (s, ts) in runs.iter().filter(|r| r.0.seed == seed) {
        let Some(f) = fits.iter().find(|f| f.xi == s.xi && f.alpha == s.alpha) else {
            continue;
        };
        let g = gamma_o(s.beta, f.d_rr, f.d_rs.unwrap_or(f.d_rs_exact));
        let t0 = ts.t[0];
        let rate = 0.5 * (1.0 - s.alpha * s.alpha) * number_density(s.eta) * f.chi * t0.sqrt() * g;
        let pts = ts
            .time
            .iter()
            .zip(&ts.t)
            .filter(|(t, _)| **t > 0.0)
            .map(|(t, x)| (rate * t, x / t0))
            .collect();
        curves.push((label(s), pts));
    }
    if curves.is_empty() {
        return Err(CalibrateError::NoMatchingRun { seed });
    }
    plot::collapse(path, &curves)?;
    Ok(curves.len() + 1)
}

/// Figs. 3–5: one SVG per ratio (and per α when the runs hold several), seed `seed` of
/// each scene, with the equipartition value per β, predicted ratios and mean-field
/// curves when given. Returns the files written.
pub fn ratio_figures(
    dir: &Path,
    runs: &[(SceneSpec, Timeseries)],
    predictions: Option<&Predictions>,
    theory: &[(String, Timeseries)],
    seed: u64,
) -> Result<Vec<PathBuf>> {
    let mut alphas: Vec<f64> = runs.iter().map(|r| r.0.alpha).collect();
    alphas.sort_by(f64::total_cmp);
    alphas.dedup();
    let mut out = Vec::new();
    for (fig, r) in [
        (3, Ratio::TrOverTs),
        (4, Ratio::ThetaOverTr),
        (5, Ratio::TrOverT),
    ] {
        for &alpha in &alphas {
            let sel: Vec<&(SceneSpec, Timeseries)> = runs
                .iter()
                .filter(|x| x.0.seed == seed && x.0.alpha == alpha && r.defined(x.0.beta))
                .collect();
            if sel.is_empty() {
                continue;
            }
            let curves: Vec<Curve> = sel
                .iter()
                .map(|(s, ts)| {
                    (
                        label(s),
                        ts.time
                            .iter()
                            .zip(ts.ratio(r))
                            .filter(|(t, v)| **t > 0.0 && v.is_finite())
                            .map(|(t, v)| (*t, v))
                            .collect(),
                    )
                })
                .collect();
            let mut betas: Vec<f64> = sel.iter().map(|x| x.0.beta).collect();
            betas.sort_by(f64::total_cmp);
            betas.dedup();
            let mut levels: Vec<(String, f64)> = Vec::new();
            if r == Ratio::TrOverT {
                levels.extend(
                    betas
                        .iter()
                        .map(|&b| (format!("equipartition β={b}"), r.equipartition(b))),
                );
            } else {
                levels.push(("equipartition".into(), r.equipartition(0.5)));
            }
            if let Some(p) = predictions {
                for (s, _) in &sel {
                    if let Some(v) = p.get(s.xi, s.beta, s.alpha, r) {
                        levels.push((format!("predicted {}", label(s)), v));
                    }
                }
            }
            let th: Vec<Curve> = theory
                .iter()
                .map(|(l, ts)| {
                    (
                        l.clone(),
                        ts.time
                            .iter()
                            .zip(ts.ratio(r))
                            .filter(|(t, v)| **t > 0.0 && v.is_finite())
                            .map(|(t, v)| (*t, v))
                            .collect(),
                    )
                })
                .filter(|c: &(String, Vec<_>)| !c.1.is_empty())
                .collect();
            let suffix = if alphas.len() > 1 {
                format!("_alpha{alpha}")
            } else {
                String::new()
            };
            let path = dir.join(format!("fig{fig}_{}{suffix}.svg", r.key()));
            plot::ratios(
                &path,
                &format!("Fig. {fig}: {} against time (α = {alpha})", r.label()),
                r.label(),
                &curves,
                &levels,
                &th,
            )?;
            out.push(path);
        }
    }
    Ok(out)
}

/// Fig. 7 from fits: the calculator's `D_RR` and `D_RS` on a fine ξ grid over the fits'
/// range, and the fitted `D_RS` per α, all over `⟨1⟩_SS = 4π d²`.
pub fn d_coefficients(path: &Path, fits: &[FitPoint]) -> Result<usize> {
    let a_ss = brackets::ss();
    let xmax = fits.iter().map(|f| f.xi).fold(4.0, f64::max);
    let q = Method::Quadrature { rel_tol: 1e-10 };
    let theory: Vec<(f64, f64, f64)> = (0..=60)
        .map(|k| 1.0 + (xmax - 1.0) * k as f64 / 60.0)
        .map(|xi| {
            let rod = Rod::new(xi).expect("xi >= 1 on the grid");
            (
                xi,
                cooling::d_rr(&rod, q).value / a_ss,
                reference::d_rs_closed_form(&rod) / a_ss,
            )
        })
        .collect();
    let mut alphas: Vec<f64> = fits.iter().map(|f| f.alpha).collect();
    alphas.sort_by(f64::total_cmp);
    alphas.dedup();
    let series: Vec<ErrorCurve> = alphas
        .iter()
        .map(|&a| {
            (
                format!("D_RS fitted to DEM, α={a}"),
                fits.iter()
                    .filter(|f| f.alpha == a)
                    .filter_map(|f| Some((f.xi, f.d_rs? / a_ss, f.error.unwrap_or(0.0) / a_ss)))
                    .collect(),
            )
        })
        .collect();
    plot::d_coefficients(path, &theory, &series)?;
    Ok(2 + series.len())
}

/// The calculator's speed against error from `speed_vs_error.csv` (columns `target`,
/// `evaluator`, `achieved_rel_error`, `seconds`): one series per (target, evaluator).
pub fn speed_error(path: &Path, t: &Table) -> Result<usize> {
    let (tg, ev) = (
        t.column("target")
            .ok_or_else(|| CalibrateError::MissingColumn {
                table: "speed_vs_error",
                column: "target".into(),
            })?,
        t.column("evaluator")
            .ok_or_else(|| CalibrateError::MissingColumn {
                table: "speed_vs_error",
                column: "evaluator".into(),
            })?,
    );
    let err = t
        .numbers("achieved_rel_error")
        .ok_or_else(|| CalibrateError::MissingColumn {
            table: "speed_vs_error",
            column: "achieved_rel_error".into(),
        })?;
    let sec = t
        .numbers("seconds")
        .ok_or_else(|| CalibrateError::MissingColumn {
            table: "speed_vs_error",
            column: "seconds".into(),
        })?;
    let mut series: Vec<Curve> = Vec::new();
    for (i, row) in t.rows.iter().enumerate() {
        let key = format!("{} / {}", row[tg], row[ev]);
        let Some(p) = err[i].zip(sec[i]) else {
            continue;
        };
        match series.iter_mut().find(|s| s.0 == key) {
            Some(s) => s.1.push(p),
            None => series.push((key, vec![p])),
        }
    }
    for s in &mut series {
        s.1.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    plot::speed_error(path, &series)?;
    Ok(series.len())
}

/// All calibration figures into `dir` (Figs. 3–7) from a finished calibration, through
/// the same path as `haff plot` (the fit table is written out and read back).
pub fn write_all(
    cal: &Calibration,
    loaded: &[LoadedRun],
    dir: &Path,
    predictions: Option<&Predictions>,
    theory: &[(String, Timeseries)],
) -> Result<Vec<PathBuf>> {
    let fits = fit_points(&Table::parse(&fit_table(cal).to_csv())?)?;
    let mut runs: Vec<(SceneSpec, Timeseries)> = loaded
        .iter()
        .map(|r| (r.analysis.scene, r.ts.clone()))
        .collect();
    sort_runs(&mut runs);
    let mut out = Vec::new();
    let p = dir.join("fig6_collapse.svg");
    collapse(&p, &runs, &fits, 1)?;
    out.push(p);
    out.extend(ratio_figures(dir, &runs, predictions, theory, 1)?);
    let p = dir.join("fig7_d_coefficients.svg");
    d_coefficients(&p, &fits)?;
    out.push(p);
    Ok(out)
}
