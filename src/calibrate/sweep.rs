//! Sweeps over a grid of scenes: running them (reusing finished runs, resuming
//! unfinished ones, one disjoint shard of `n` at a time), then joining every run of the
//! grid into the calibration tables.
//!
//! A scene's run lives in `<runs>/<SceneSpec::dir_name>`; it counts as finished when
//! `calibrate.done` there holds the scene (written after the runner returns), so an
//! interrupted sweep loses nothing finished and recomputes nothing. Shard `i/n` takes the
//! scenes whose position `k` in [`Grid::scenes`] has `k mod n = i − 1`. The tables are
//! always computed from the run files of the whole grid, so a sharded sweep joined by
//! `--merge` gives the same tables as one run straight through.

use super::analysis::{AnalysisOptions, RunAnalysis, analyse_run, curve};
use super::fit::{DrsFit, chi_carnahan_starling, fit_d_rs, gamma_o};
use super::homogeneous::Verdict;
use super::plateau::{SeedMean, combine_seeds};
use super::runner::{SceneRunner, SceneSpec, damping_name};
use super::stats::{mean, std_error};
use super::timeseries::{Ratio, Timeseries};
use crate::dem::state::Damping;
use crate::error::HaffError;
use crate::geometry::Rod;
use crate::table::{Table, cell, error, measured, num, theory};
use crate::theory::{Method, Temperatures, cooling, reference};
use anyhow::Context;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Name of the marker of a finished run.
pub const DONE_MARKER: &str = "calibrate.done";

/// A grid of scenes: every combination of ξ, β, α and seeds `1..=seeds`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Grid {
    /// Aspect ratios ξ.
    pub xi: Vec<f64>,
    /// Rod fractions β.
    pub beta: Vec<f64>,
    /// Restitution coefficients α.
    pub alpha: Vec<f64>,
    /// Seeds per scene (seeds `1..=seeds`).
    pub seeds: u64,
    /// Particles per scene `N`.
    pub n: u64,
    /// Packing fraction η.
    pub eta: f64,
    /// Damping model.
    pub damping: Damping,
    /// End temperature `T/T(0)`.
    pub until_temperature: f64,
}

impl Grid {
    /// The paper's grid (Sec. IV): ξ ∈ {1.25, 1.5, 2, 2.5, 3, 3.5, 4}, β ∈ {0.25, 0.5,
    /// 0.75, 1}, α ∈ {0.9, 0.95}, 4 seeds, N = 4096, η = 0.007, down to T/T(0) = 0.01.
    pub fn paper() -> Self {
        Grid {
            xi: vec![1.25, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0],
            beta: vec![0.25, 0.5, 0.75, 1.0],
            alpha: vec![0.9, 0.95],
            seeds: 4,
            n: 4096,
            eta: 0.007,
            damping: Damping::ContactMass,
            until_temperature: 0.01,
        }
    }

    /// A grid that finishes in minutes on two cores: ξ ∈ {1.5, 3}, β ∈ {0.5, 1}, α = 0.9,
    /// 2 seeds, N = 512, down to T/T(0) = 0.05.
    pub fn quick() -> Self {
        Grid {
            xi: vec![1.5, 3.0],
            beta: vec![0.5, 1.0],
            alpha: vec![0.9],
            seeds: 2,
            n: 512,
            eta: 0.007,
            damping: Damping::ContactMass,
            until_temperature: 0.05,
        }
    }

    /// Every scene, ordered by α, ξ, β, seed.
    pub fn scenes(&self) -> Vec<SceneSpec> {
        let mut v = Vec::new();
        for &alpha in &self.alpha {
            for &xi in &self.xi {
                for &beta in &self.beta {
                    for seed in 1..=self.seeds {
                        v.push(SceneSpec {
                            n: self.n,
                            beta,
                            xi,
                            alpha,
                            eta: self.eta,
                            seed,
                            damping: self.damping,
                            until_temperature: self.until_temperature,
                        });
                    }
                }
            }
        }
        v
    }

    /// The grid with each list sorted ascending and duplicates removed.
    pub fn normalized(mut self) -> Self {
        for v in [&mut self.xi, &mut self.beta, &mut self.alpha] {
            v.sort_by(f64::total_cmp);
            v.dedup();
        }
        self
    }

    /// One line for table headers.
    pub fn describe(&self) -> String {
        format!(
            "grid: xi = {:?}; beta = {:?}; alpha = {:?}; seeds = 1..={}; N = {}; eta = {}; damping = {}; until T/T(0) = {}",
            self.xi,
            self.beta,
            self.alpha,
            self.seeds,
            self.n,
            self.eta,
            damping_name(self.damping),
            self.until_temperature
        )
    }
}

/// Shard `index` of `count` (1-based), from `--shard i/n`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 1-based index `i`.
    pub index: usize,
    /// Number of shards `n`.
    pub count: usize,
}

impl Shard {
    /// Parse `i/n` with `1 ≤ i ≤ n`.
    pub fn parse(s: &str) -> Result<Shard, String> {
        let bad = || format!("'{s}' is out of range: must be i/n with integers 1 <= i <= n");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            i.trim().parse::<usize>().map_err(|_| bad())?,
            n.trim().parse::<usize>().map_err(|_| bad())?,
        );
        if index >= 1 && index <= count {
            Ok(Shard { index, count })
        } else {
            Err(bad())
        }
    }

    /// The scenes of this shard.
    pub fn select(&self, scenes: &[SceneSpec]) -> Vec<SceneSpec> {
        scenes
            .iter()
            .enumerate()
            .filter(|(k, _)| k % self.count == self.index - 1)
            .map(|(_, s)| *s)
            .collect()
    }
}

/// Has `scene` finished in `runs`?
pub fn is_done(scene: &SceneSpec, runs: &Path) -> bool {
    let dir = runs.join(scene.dir_name());
    let marker = std::fs::read_to_string(dir.join(DONE_MARKER))
        .ok()
        .and_then(|s| serde_json::from_str::<SceneSpec>(&s).ok());
    marker.as_ref() == Some(scene) && dir.join("timeseries.csv").is_file()
}

/// What [`run_scenes`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SweepReport {
    /// Scenes run (or resumed) now.
    pub ran: usize,
    /// Finished scenes reused.
    pub reused: usize,
}

/// Run every unfinished scene of `scenes` with `runner` into `runs`, in order, marking
/// each as finished when its runner returns. `progress(done, total, scene, reused)` is
/// called after each scene. Stops at the first failure (finished scenes stay finished).
pub fn run_scenes(
    scenes: &[SceneSpec],
    runner: &dyn SceneRunner,
    runs: &Path,
    progress: &mut dyn FnMut(usize, usize, &SceneSpec, bool),
) -> anyhow::Result<SweepReport> {
    let mut rep = SweepReport::default();
    for (k, s) in scenes.iter().enumerate() {
        let reused = is_done(s, runs);
        if reused {
            rep.reused += 1;
        } else {
            let dir = runs.join(s.dir_name());
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            runner
                .run(s, &dir)
                .with_context(|| format!("scene {}", s.dir_name()))?;
            Timeseries::read(&dir.join("timeseries.csv"))
                .with_context(|| format!("scene {}: the runner's output", s.dir_name()))?;
            crate::io::write_atomic(&dir.join(DONE_MARKER), serde_json::to_string(s)?.as_bytes())?;
            rep.ran += 1;
        }
        progress(k + 1, scenes.len(), s, reused);
    }
    Ok(rep)
}

/// Predicted cooling-state ratios (issue 5's `tables/hcs_ratios.csv`), looked up by
/// (ξ, β, α). The hook through which the theory's predictions reach the tables and figures.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Predictions {
    rows: Vec<([f64; 3], [Option<f64>; 3])>,
}

impl Predictions {
    /// From a table with columns `xi`, `beta`, `alpha` and any of `t_r_over_t_s`,
    /// `theta_over_t_r`, `t_r_over_t` (units in brackets allowed).
    pub fn from_table(t: &Table) -> anyhow::Result<Predictions> {
        let col = |name: &str| {
            t.numbers(name)
                .with_context(|| format!("predictions table has no column '{name}'"))
        };
        let (xi, beta, alpha) = (col("xi")?, col("beta")?, col("alpha")?);
        let ratios: Vec<Option<Vec<Option<f64>>>> =
            Ratio::ALL.iter().map(|r| t.numbers(r.key())).collect();
        let mut rows = Vec::new();
        for i in 0..t.rows.len() {
            if let (Some(x), Some(b), Some(a)) = (xi[i], beta[i], alpha[i]) {
                let v = [0, 1, 2].map(|k| ratios[k].as_ref().and_then(|c| c[i]));
                rows.push(([x, b, a], v));
            }
        }
        Ok(Predictions { rows })
    }

    /// Read a predictions CSV.
    pub fn read(path: &Path) -> anyhow::Result<Predictions> {
        Predictions::from_table(&Table::read(path)?)
    }

    /// The predicted ratio at (ξ, β, α): the row matching to 1e-9, else linear
    /// interpolation in ξ between the neighbouring rows of the same (β, α); `None` outside.
    pub fn get(&self, xi: f64, beta: f64, alpha: f64, r: Ratio) -> Option<f64> {
        let k = Ratio::ALL.iter().position(|&q| q == r)?;
        let near = |a: f64, b: f64| (a - b).abs() < 1e-9;
        // rows at this (β, α) holding the ratio, by ξ
        let mut pts: Vec<(f64, f64)> = self
            .rows
            .iter()
            .filter(|(p, _)| near(p[1], beta) && near(p[2], alpha))
            .filter_map(|(p, v)| v[k].map(|v| (p[0], v)))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        if let Some(&(_, v)) = pts.iter().find(|p| near(p.0, xi)) {
            return Some(v);
        }
        // linear interpolation in ξ between the bracketing rows (no extrapolation)
        let j = pts.iter().position(|p| p.0 > xi)?;
        let (lo, hi) = (pts.get(j.checked_sub(1)?)?, pts[j]);
        Some(lo.1 + (hi.1 - lo.1) * (xi - lo.0) / (hi.0 - lo.0))
    }
}

/// One run of the grid, read back and analysed.
#[derive(Debug, Clone)]
pub struct LoadedRun {
    /// The run's history.
    pub ts: Timeseries,
    /// Its analysis.
    pub analysis: RunAnalysis,
    /// The engine that produced it (from `run.json`, see [`engine_of`]).
    pub engine: String,
    /// Wall time the DEM reported for the run (`run.json`), in seconds.
    pub wall_seconds: Option<f64>,
}

/// The engine named by a run's `run.json`: its `engine` entry (top level or in `scene`),
/// else `soft` for the spring–dashpot DEM (whose `model` holds a `stiffness`), else the
/// `runner` entry (`mean-field`), else `unknown`.
pub fn engine_of(dir: &Path) -> String {
    let Some(v) = std::fs::read_to_string(dir.join("run.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
    else {
        return "unknown".into();
    };
    let s = |p: &str| v.pointer(p).and_then(|x| x.as_str()).map(String::from);
    s("/engine")
        .or_else(|| s("/scene/engine"))
        .or_else(|| v.pointer("/model/stiffness").map(|_| "soft".to_string()))
        .or_else(|| s("/runner"))
        .unwrap_or_else(|| "unknown".into())
}

/// What a run's `run.json` says about homogeneity: the DEM's `homogeneity.left` (issue 3:
/// `null` when the gas stayed homogeneous, else `left_homogeneous_state_at_time`), or a
/// top-level `homogeneous_until` time; [`Verdict::Unknown`] without either.
pub fn verdict(dir: &Path) -> Verdict {
    let Some(v) = std::fs::read_to_string(dir.join("run.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
    else {
        return Verdict::Unknown;
    };
    if let Some(t) = v.get("homogeneous_until").and_then(|x| x.as_f64()) {
        return Verdict::LeftAt(t);
    }
    match v.pointer("/homogeneity/left") {
        Some(serde_json::Value::Null) => Verdict::Throughout,
        Some(l) => l
            .get("left_homogeneous_state_at_time")
            .and_then(|x| x.as_f64())
            .map_or(Verdict::Unknown, Verdict::LeftAt),
        None => Verdict::Unknown,
    }
}

/// Read and analyse every run of `scenes` (in parallel; the result keeps their order).
/// Errors, naming how many and the first, when runs are missing.
pub fn load_runs(
    scenes: &[SceneSpec],
    runs: &Path,
    o: &AnalysisOptions,
) -> anyhow::Result<Vec<LoadedRun>> {
    let missing: Vec<&SceneSpec> = scenes.iter().filter(|s| !is_done(s, runs)).collect();
    if let Some(first) = missing.first() {
        anyhow::bail!(
            "{} of {} scenes have not finished in {} (first: {}); run `haff calibrate` or the missing shards first",
            missing.len(),
            scenes.len(),
            runs.display(),
            first.dir_name()
        );
    }
    scenes
        .par_iter()
        .map(|s| {
            let dir = runs.join(s.dir_name());
            let ts = Timeseries::read(&dir.join("timeseries.csv"))?;
            let analysis = analyse_run(s, &ts, verdict(&dir), o);
            let wall_seconds = std::fs::read_to_string(dir.join("run.json"))
                .ok()
                .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
                .and_then(|v| {
                    [
                        "/wall_time_s",
                        "/wall_time_s_this_invocation",
                        "/wall_seconds",
                    ]
                    .iter()
                    .find_map(|p| v.pointer(p).and_then(|x| x.as_f64()))
                });
            Ok(LoadedRun {
                ts,
                analysis,
                engine: engine_of(&dir),
                wall_seconds,
            })
        })
        .collect()
}

/// One row of `d_rs_fit.csv`: the fit for (ξ, α) over all β (`beta = None`) or one β.
#[derive(Debug, Clone, PartialEq)]
pub struct FitRow {
    /// ξ.
    pub xi: f64,
    /// α.
    pub alpha: f64,
    /// β, or `None` for the joint fit over every β of the grid.
    pub beta: Option<f64>,
    /// Seeds.
    pub seeds: usize,
    /// The fit of all seeds together (`None` when D_RS is not constrained, β = 1).
    pub fit: Option<DrsFit>,
    /// The fits of each seed alone (units `d²`).
    pub per_seed: Vec<f64>,
    /// Standard error of the mean of the per-seed fits (units `d²`; two seeds or more).
    pub seed_error: Option<f64>,
    /// Exact mean-field `D_RS` (closed form, units `d²`).
    pub d_rs_exact: f64,
    /// Exact `D_RR` (quadrature, units `d²`).
    pub d_rr: f64,
}

impl FitRow {
    /// The reported `D_RS` (units `d²`): the mean of the per-seed fits (two seeds or more),
    /// else the joint fit.
    pub fn value(&self) -> Option<f64> {
        self.fit?;
        Some(if self.per_seed.len() >= 2 {
            mean(&self.per_seed)
        } else {
            self.fit?.d_rs
        })
    }

    /// The reported uncertainty: the standard error of the mean of the per-seed fits (the
    /// seeds are independent); the curvature error of the joint fit for a single seed.
    pub fn error(&self) -> Option<f64> {
        let f = self.fit?;
        Some(self.seed_error.unwrap_or(f.curvature_error))
    }
}

/// One row of `plateaus.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct PlateauRow {
    /// ξ, β, α.
    pub xi: f64,
    /// β.
    pub beta: f64,
    /// α.
    pub alpha: f64,
    /// Seeds.
    pub seeds: usize,
    /// Per ratio ([`Ratio::ALL`] order): `None` when undefined for β, `Some(None)` for
    /// "no plateau" in some seed, else the mean over seeds.
    pub ratios: Vec<Option<Option<SeedMean>>>,
    /// Per ratio: predicted value from [`Predictions`], when given.
    pub predicted: Vec<Option<f64>>,
    /// Earliest end of the homogeneous state over the seeds (`d √(m/T(0))`).
    pub homogeneous_end: f64,
    /// How the ends were found, over the seeds (`flag`, `run-json`, `detected`,
    /// `whole-run`, joined by `+` when they differ).
    pub homogeneous_source: String,
    /// Measured `Γ̃` over seeds (units `d²`), with its error.
    pub gamma_measured: Option<(f64, f64)>,
    /// `Γ̃` of Eq. (12) at the measured plateau ratios (units `d²`).
    pub gamma_eq12: Option<f64>,
    /// The parameter-free test: per seed, measured `Γ̃` over Eq. (12) at that seed's own
    /// plateau ratios; mean and standard error over seeds.
    pub gamma_ratio: Option<(f64, f64)>,
    /// `Γ̃_o` of Eq. (15) with exact `D_RR`, `D_RS` (units `d²`).
    pub gamma_o_exact: f64,
}

/// The calibration of a grid: fits and plateaus.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// The grid.
    pub grid: Grid,
    /// Analysis settings.
    pub options: AnalysisOptions,
    /// Runner name (for headers).
    pub runner: String,
    /// The engines of the runs (joined by `+` when they differ).
    pub engine: String,
    /// Total wall time of the runs as their `run.json` reports it (seconds), when known.
    pub wall_seconds: Option<f64>,
    /// `d_rs_fit.csv` rows.
    pub fits: Vec<FitRow>,
    /// `plateaus.csv` rows.
    pub plateaus: Vec<PlateauRow>,
}

/// Fit and tabulate the calibration of `grid` from its loaded runs (in [`Grid::scenes`]
/// order). `predictions` fills the "predicted" columns when given.
pub fn calibrate(
    grid: &Grid,
    loaded: &[LoadedRun],
    o: &AnalysisOptions,
    runner: &str,
    predictions: Option<&Predictions>,
) -> anyhow::Result<Calibration> {
    let q = Method::Quadrature { rel_tol: 1e-12 };
    let mut fits = Vec::new();
    let mut plateaus = Vec::new();
    let curve_of = |r: &LoadedRun| curve(&r.analysis.scene, &r.ts, &r.analysis, o.chi);
    for &alpha in &grid.alpha {
        for &xi in &grid.xi {
            let rod = Rod::new(xi)?;
            let d_rr = cooling::d_rr(&rod, q).value;
            let d_rs_exact = reference::d_rs_closed_form(&rod);
            let of = |beta: Option<f64>| -> Vec<&LoadedRun> {
                loaded
                    .iter()
                    .filter(|r| {
                        r.analysis.scene.xi == xi
                            && r.analysis.scene.alpha == alpha
                            && beta.is_none_or(|b| r.analysis.scene.beta == b)
                    })
                    .collect()
            };
            let fit_row = |beta: Option<f64>| -> FitRow {
                let runs = of(beta);
                let curves: Vec<_> = runs.iter().map(|r| curve_of(r)).collect();
                let fit = fit_d_rs(&curves, d_rr, d_rs_exact).ok();
                let per_seed: Vec<f64> = (1..=grid.seeds)
                    .filter_map(|seed| {
                        let c: Vec<_> = runs
                            .iter()
                            .filter(|r| r.analysis.scene.seed == seed)
                            .map(|r| curve_of(r))
                            .collect();
                        fit_d_rs(&c, d_rr, d_rs_exact).ok().map(|f| f.d_rs)
                    })
                    .collect();
                let seed_error =
                    (fit.is_some() && per_seed.len() >= 2).then(|| std_error(&per_seed));
                FitRow {
                    xi,
                    alpha,
                    beta,
                    seeds: grid.seeds as usize,
                    fit,
                    per_seed,
                    seed_error,
                    d_rs_exact,
                    d_rr,
                }
            };
            fits.push(fit_row(None));
            for &beta in &grid.beta {
                fits.push(fit_row(Some(beta)));
                let runs = of(Some(beta));
                let ratios: Vec<Option<Option<SeedMean>>> = (0..3)
                    .map(|k| {
                        let ps: Option<Vec<_>> =
                            runs.iter().map(|r| r.analysis.plateaus[k]).collect();
                        ps.map(|ps| combine_seeds(&ps))
                    })
                    .collect();
                let predicted = Ratio::ALL
                    .iter()
                    .map(|&r| predictions.and_then(|p| p.get(xi, beta, alpha, r)))
                    .collect();
                let gm: Vec<(f64, f64)> = runs
                    .iter()
                    .filter_map(|r| r.analysis.gamma_measured)
                    .collect();
                // the seeds are independent: standard error of their mean (the regression
                // error of a single run when there is one)
                let gamma_measured = (!gm.is_empty() && gm.len() == runs.len()).then(|| {
                    let vals: Vec<f64> = gm.iter().map(|g| g.0).collect();
                    let e = if gm.len() >= 2 {
                        std_error(&vals)
                    } else {
                        gm[0].1
                    };
                    (mean(&vals), e)
                });
                // Eq. (12) at plateau ratios (T_R/T_S, θ/T_R), T_S = 1 (Γ̃ depends on ratios only)
                let eq12 = |r1: Option<f64>, r2: Option<f64>| -> Option<f64> {
                    let (a, b, c) = if beta >= 1.0 {
                        (1.0, 1.0, r2?)
                    } else {
                        (1.0, r1?, r1? * r2?)
                    };
                    let t = Temperatures::new(a, b, c).ok()?;
                    cooling::gamma_tilde_eq12(&rod, beta, &t, q)
                        .ok()
                        .map(|g| g.value)
                };
                let value = |k: usize| ratios[k].flatten().map(|v| v.mean);
                let gamma_eq12 = eq12(value(0), value(1));
                let per_seed_ratio: Option<Vec<f64>> = runs
                    .iter()
                    .map(|r| {
                        let v =
                            |k: usize| r.analysis.plateaus[k].and_then(|p| p.value()).map(|x| x.0);
                        Some(r.analysis.gamma_measured?.0 / eq12(v(0), v(1))?)
                    })
                    .collect();
                let gamma_ratio = per_seed_ratio.filter(|v| !v.is_empty()).map(|v| {
                    let e = if v.len() >= 2 {
                        std_error(&v)
                    } else {
                        gamma_measured
                            .zip(gamma_eq12)
                            .map_or(f64::NAN, |(g, e)| g.1 / e)
                    };
                    (mean(&v), e)
                });
                let homogeneous_end = runs
                    .iter()
                    .map(|r| r.analysis.end.time)
                    .fold(f64::INFINITY, f64::min);
                let mut sources: Vec<String> = runs
                    .iter()
                    .map(|r| {
                        serde_json::to_value(r.analysis.end.source)
                            .ok()
                            .and_then(|v| v.as_str().map(String::from))
                            .unwrap_or_default()
                    })
                    .collect();
                sources.dedup();
                sources.sort();
                sources.dedup();
                let homogeneous_source = sources.join("+");
                plateaus.push(PlateauRow {
                    xi,
                    beta,
                    alpha,
                    seeds: runs.len(),
                    ratios,
                    predicted,
                    homogeneous_end,
                    homogeneous_source,
                    gamma_measured,
                    gamma_eq12,
                    gamma_ratio,
                    gamma_o_exact: gamma_o(beta, d_rr, d_rs_exact),
                });
            }
        }
    }
    let mut engines: Vec<String> = loaded.iter().map(|r| r.engine.clone()).collect();
    engines.sort();
    engines.dedup();
    let walls: Option<Vec<f64>> = loaded.iter().map(|r| r.wall_seconds).collect();
    Ok(Calibration {
        grid: grid.clone(),
        options: *o,
        runner: runner.to_string(),
        engine: engines.join("+"),
        wall_seconds: walls.filter(|w| !w.is_empty()).map(|w| w.iter().sum()),
        fits,
        plateaus,
    })
}

fn header(t: &mut Table, c: &Calibration, what: &str, method: &str) {
    t.comment(format!("haff {} — {what}", env!("CARGO_PKG_VERSION")));
    t.comment(format!(
        "units: {}; time in d sqrt(m/T0); temperatures in T0 = T(0)",
        crate::units::UNITS_STATEMENT
    ));
    t.comment(format!("method: {method}"));
    t.comment(format!("engine: {}", engine_description(&c.engine)));
    t.comment(format!("N: {}", c.grid.n));
    t.comment(format!("seeds: {}", c.grid.seeds));
    t.comment(format!(
        "errors: standard error of the mean over the n = {} independent seeds (s/sqrt(n)); *_block_err (block averaging) and d_rs_curvature_err (least squares) are cross-checks only; *_sigma = (value - prediction)/error",
        c.grid.seeds
    ));
    if let Some(w) = c.wall_seconds {
        t.comment(format!(
            "wall time: {w:.0} s summed over the {} runs (as their run.json reports)",
            c.grid.scenes().len()
        ));
    }
    t.comment(c.grid.describe());
    t.comment(format!(
        "runner: {}; chi(eta) {} (Carnahan-Starling, enters tau as n chi); plateau test: {} blocks, {} standard errors, flat below {} relative drift; homogeneous end: run.json/flag, else slope of T^-1/2 departing by {}",
        c.runner,
        if c.options.chi { format!("on, chi = {}", chi_carnahan_starling(c.grid.eta)) } else { "off".into() },
        c.options.plateau.blocks,
        c.options.plateau.k_sigma,
        c.options.plateau.rel_tol,
        c.options.homogeneous.departure
    ));
}

/// `engine: …` header value: the engine's name first (figures read the first word), then
/// what it is.
pub fn engine_description(engine: &str) -> String {
    let what = match engine {
        "soft" => "spring-dashpot DEM (haff dem, soft contacts, velocity Verlet)",
        "event" => "event-driven DEM (haff dem --engine event, hard particles)",
        "mean-field" => "synthetic mean-field gas (a dry run, not physics)",
        _ => "",
    };
    if what.is_empty() {
        engine.to_string()
    } else {
        format!("{engine} ({what})")
    }
}

/// `(value − reference)/error` in standard errors, when all are known and the error is
/// positive.
pub fn sigma(value: Option<f64>, reference: Option<f64>, error: Option<f64>) -> Option<f64> {
    let (v, r, e) = (value?, reference?, error?);
    (e > 0.0 && e.is_finite()).then(|| (v - r) / e)
}

/// A significance in σ, to two decimals.
fn sig(x: Option<f64>) -> String {
    x.map_or(String::new(), |x| format!("{x:.2}"))
}

/// `d_rs_fit.csv`: the fitted `D_RS` per (ξ, α) over all β (`beta = all`) and per β.
pub fn fit_table(c: &Calibration) -> Table {
    let a_ss = crate::theory::brackets::ss();
    let mut t = Table::new([
        "xi",
        "alpha",
        "beta",
        "seeds",
        "points",
        "d_rs_fit [d^2]",
        "d_rs_fit_err [d^2]",
        "d_rs_curvature_err [d^2]",
        "d_rs_seed_err [d^2]",
        "d_rs_joint_fit [d^2]",
        "d_rs_exact [d^2]",
        "d_rs_fit_sigma_vs_exact",
        "d_rr [d^2]",
        "d_rs_fit_over_exact",
        "d_rs_fit_over_a_ss",
        "d_rs_exact_over_a_ss",
        "d_rr_over_a_ss",
        "chi",
        "residual_rms [ln T]",
    ]);
    header(
        &mut t,
        c,
        "D_RS fitted to the Haff collapse T/T(0) = (1+tau)^-2 (paper Sec. IV, Fig. 7)",
        "argmin Brent minimisation of sum (ln T/T(0) + 2 ln(1+tau))^2 over the homogeneous window, per seed; tau = (1-alpha^2)/2 n chi Gamma_o(D_RR exact, D_RS) sqrt(T0/m) t, Eq. (15); d_rs_fit = mean of the per-seed fits, d_rs_fit_err = its standard error over the seeds (= d_rs_seed_err); d_rs_joint_fit = one fit of all seeds together; sigma_vs_exact = (d_rs_fit - d_rs_exact)/d_rs_fit_err; empty where D_RS is not constrained (beta = 1); a_ss = <1>_SS = 4 pi d^2",
    );
    let chi = if c.options.chi {
        chi_carnahan_starling(c.grid.eta)
    } else {
        1.0
    };
    for f in &c.fits {
        let d = f.value();
        t.rows.push(vec![
            num(f.xi),
            num(f.alpha),
            f.beta.map_or("all".into(), num),
            f.seeds.to_string(),
            f.fit.map_or(String::new(), |x| x.points.to_string()),
            measured(d, f.error()),
            error(f.error()),
            error(f.fit.map(|x| x.curvature_error)),
            error(f.seed_error),
            measured(f.fit.map(|x| x.d_rs), f.fit.map(|x| x.curvature_error)),
            theory(f.d_rs_exact),
            sig(sigma(d, Some(f.d_rs_exact), f.error())),
            theory(f.d_rr),
            measured(
                d.map(|d| d / f.d_rs_exact),
                f.error().map(|e| e / f.d_rs_exact),
            ),
            measured(d.map(|d| d / a_ss), f.error().map(|e| e / a_ss)),
            theory(f.d_rs_exact / a_ss),
            theory(f.d_rr / a_ss),
            theory(chi),
            error(f.fit.map(|x| x.residual_rms)),
        ]);
    }
    t
}

/// `plateaus.csv`: plateau ratios per (ξ, β, α) with the parameter-free cooling test.
pub fn plateau_table(c: &Calibration) -> Table {
    let mut cols = vec![
        "xi".to_string(),
        "beta".into(),
        "alpha".into(),
        "seeds".into(),
    ];
    for r in Ratio::ALL {
        let k = r.key();
        cols.extend([
            k.to_string(),
            format!("{k}_err"),
            format!("{k}_block_err"),
            format!("{k}_status"),
            format!("{k}_start [d sqrt(m/T0)]"),
            format!("{k}_equipartition"),
            format!("{k}_predicted"),
            format!("{k}_sigma_vs_predicted"),
        ]);
    }
    cols.extend(
        [
            "homogeneous_end [d sqrt(m/T0)]",
            "homogeneous_end_source",
            "gamma_measured [d^2]",
            "gamma_measured_err [d^2]",
            "gamma_eq12_at_plateau [d^2]",
            "gamma_o_exact [d^2]",
            "gamma_measured_over_eq12",
            "gamma_measured_over_eq12_err",
            "gamma_measured_over_eq12_sigma_vs_1",
        ]
        .map(String::from),
    );
    let mut t = Table::new(cols);
    header(
        &mut t,
        c,
        "plateaus of T_R/T_S, theta/T_R, T_R/T (paper Figs. 3-5) and the parameter-free cooling test",
        "block averaging over the plateau window of each seed, mean over seeds, err = standard error of that mean over the seeds, block_err = rms block error / sqrt(seeds) (cross-check); status plateau | none (some seed has no plateau) | n/a (undefined for beta); predicted = cooling state of haff hcs (tables/hcs_ratios.csv) when given; gamma_measured = slope of (T/T0)^-1/2 vs t over the fit window / ((1-alpha^2)/2 n chi sqrt(T0/m)); gamma_eq12_at_plateau = Eq. (12) at the mean plateau ratios (quadrature); gamma_measured_over_eq12 = mean over seeds of each seed's measured Gamma~ over Eq. (12) at its own plateau ratios, with its standard error",
    );
    for p in &c.plateaus {
        let mut row = vec![num(p.xi), num(p.beta), num(p.alpha), p.seeds.to_string()];
        for (k, r) in Ratio::ALL.iter().enumerate() {
            let (v, e, be, st, start) = match p.ratios[k] {
                None => (None, None, None, "n/a", None),
                Some(None) => (None, None, None, "none", None),
                Some(Some(m)) => (
                    Some(m.mean),
                    Some(m.error()),
                    Some(m.block_error),
                    "plateau",
                    Some(m.start),
                ),
            };
            let eq = r.defined(p.beta).then(|| r.equipartition(p.beta));
            row.extend([
                measured(v, e),
                error(e),
                error(be),
                st.to_string(),
                cell(start),
                cell(eq),
                cell(p.predicted[k]),
                sig(sigma(v, p.predicted[k], e)),
            ]);
        }
        let gm = p.gamma_measured;
        row.extend([
            num(p.homogeneous_end),
            p.homogeneous_source.clone(),
            measured(gm.map(|g| g.0), gm.map(|g| g.1)),
            error(gm.map(|g| g.1)),
            p.gamma_eq12.map_or(String::new(), theory),
            theory(p.gamma_o_exact),
            measured(p.gamma_ratio.map(|g| g.0), p.gamma_ratio.map(|g| g.1)),
            error(p.gamma_ratio.map(|g| g.1)),
            sig(sigma(
                p.gamma_ratio.map(|g| g.0),
                Some(1.0),
                p.gamma_ratio.map(|g| g.1),
            )),
        ]);
        t.rows.push(row);
    }
    t
}

/// Paths of the tables written by [`write_tables`].
pub fn table_paths(out: &Path) -> [PathBuf; 2] {
    [out.join("d_rs_fit.csv"), out.join("plateaus.csv")]
}

/// Write `d_rs_fit.csv` and `plateaus.csv` into `out` (atomically).
pub fn write_tables(c: &Calibration, out: &Path) -> crate::Result<()> {
    let [f, p] = table_paths(out);
    fit_table(c).write(&f)?;
    plateau_table(c).write(&p)?;
    Ok(())
}

/// Check a `--seeds`, `--n` choice (one-line errors naming the flag).
pub fn check_grid(g: &Grid) -> crate::Result<()> {
    if g.seeds < 1 {
        return Err(HaffError::range(
            "--seeds",
            g.seeds,
            "must be an integer >= 1",
        ));
    }
    if g.n < 2 {
        return Err(HaffError::range("--n", g.n, "must be an integer >= 2"));
    }
    Ok(())
}
