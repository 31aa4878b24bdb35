//! Plateaus of the temperature ratios `T_R/T_S`, `θ/T_R`, `T_R/T` (paper Figs. 3–5,
//! theory notes [§7](crate::theory::notes::simulation)): the window after the transient in which a ratio is constant, and its
//! block-averaged value with a standard error.
//!
//! **Test for "constant".** The candidate segment `[j, end)` is cut into `B` blocks of
//! equal point count; with block means `m_b` at block centres `x_b` (mean `ln t`, since
//! the DEM writes log-spaced output), it is a plateau when both
//! 1. the straight-line trend of `m_b` against `x_b` changes the ratio across the
//!    segment by `|Δ| ≤ k·SE(Δ) + ε|m̄|`, and
//! 2. every block (a decaying transient lives in the first) lies within
//!    `k · s_b · √(1 − 1/B) + ε|m̄|` of the mean `m̄`,
//!
//! where `s_b` is the standard error of one block mean from successive differences
//! (von Neumann), which a smooth drift hardly inflates (see `block_sigma`),
//!
//! with `k` standard errors (default 3.5) and a relative drift `ε` regarded as physically
//! flat (default 0.5 %). The earliest `j` (searched in steps of a fraction of the window)
//! whose segment passes and still holds at least `min_fraction` of the window and
//! `min_points` points starts the plateau; none passing means "no plateau".
//! Value: the mean of the block means; error: their standard deviation over `√B`
//! (block averaging, which absorbs the time correlation of the noise when blocks are
//! longer than it).

use super::stats::{block_means, fit_line, mean, std_dev};

/// Settings of the plateau test (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PlateauOptions {
    /// Number of blocks `B` (≥ 4).
    pub blocks: usize,
    /// Standard errors `k` a drift may reach and still count as noise.
    pub k_sigma: f64,
    /// Relative drift `ε` regarded as flat.
    pub rel_tol: f64,
    /// Smallest plateau, as a fraction of the analysed window's points.
    pub min_fraction: f64,
    /// Smallest plateau in points.
    pub min_points: usize,
    /// Step of the search for the plateau's start, as a fraction of the window's points.
    pub step_fraction: f64,
}

impl Default for PlateauOptions {
    fn default() -> Self {
        PlateauOptions {
            blocks: 8,
            k_sigma: 3.5,
            rel_tol: 0.005,
            min_fraction: 0.1,
            min_points: 16,
            step_fraction: 0.025,
        }
    }
}

/// Result of the plateau search for one ratio in one run.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Plateau {
    /// A plateau from `start` to `end` (times in `d √(m/T(0))`).
    Found {
        /// Time of the plateau's first point.
        start: f64,
        /// Time of its last point.
        end: f64,
        /// Block-averaged ratio (dimensionless).
        mean: f64,
        /// Its standard error from the spread of the block means.
        error: f64,
        /// Points in the plateau.
        points: usize,
    },
    /// No segment passed the test (or too few finite points).
    None,
}

impl Plateau {
    /// The plateau value and error, if any.
    pub fn value(&self) -> Option<(f64, f64)> {
        match *self {
            Plateau::Found { mean, error, .. } => Some((mean, error)),
            Plateau::None => None,
        }
    }

    /// The plateau's start time, if any.
    pub fn start(&self) -> Option<f64> {
        match *self {
            Plateau::Found { start, .. } => Some(start),
            Plateau::None => None,
        }
    }
}

/// Standard error of one block mean: the larger of the von Neumann estimate from
/// successive block means, `√(Σ (m_{b+1} − m_b)² / (2(B−1)))` (it includes the noise's
/// time correlation at the block scale and is insensitive to a smooth drift), and the
/// point-level von Neumann estimate over `√(points per block)` (a floor for few blocks).
fn block_sigma(values: &[f64], m: &[f64]) -> f64 {
    let vn = |x: &[f64]| {
        (x.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum::<f64>() / (2.0 * (x.len() - 1) as f64))
            .sqrt()
    };
    let per_block = values.len() as f64 / m.len() as f64;
    vn(m).max(vn(values) / per_block.sqrt())
}

/// Does `values` (at abscissae `x`) pass the two-part flatness test?
fn is_flat(x: &[f64], values: &[f64], o: &PlateauOptions) -> bool {
    let (cx, m) = block_means(x, values, o.blocks);
    if m.len() < 4 {
        return false;
    }
    let mbar = mean(&m);
    let floor = o.rel_tol * mbar.abs() + 1e-12 * mbar.abs();
    let sb = block_sigma(values, &m);
    // trend: slope of the block means with known noise sb, SE(slope) = sb / √Sxx
    let line = fit_line(&cx, &m);
    let mx = mean(&cx);
    let sxx: f64 = cx.iter().map(|c| (c - mx).powi(2)).sum();
    let span = cx[cx.len() - 1] - cx[0];
    let drift_ok = (line.slope * span).abs() <= o.k_sigma * sb / sxx.sqrt() * span + floor;
    // no block (a transient lives in the first) strays from the mean
    let b = m.len() as f64;
    let dev_ok = m
        .iter()
        .all(|v| (v - mbar).abs() <= o.k_sigma * sb * (1.0 - 1.0 / b).sqrt() + floor);
    drift_ok && dev_ok
}

/// Find the plateau of `values` (a ratio at `times`, `d √(m/T(0))`) within the rows
/// `lo..hi`. Non-finite values and times `≤ 0` are skipped.
pub fn detect(times: &[f64], values: &[f64], lo: usize, hi: usize, o: &PlateauOptions) -> Plateau {
    let (t, v): (Vec<f64>, Vec<f64>) = (lo..hi.min(times.len()))
        .filter(|&i| times[i] > 0.0 && values[i].is_finite())
        .map(|i| (times[i], values[i]))
        .unzip();
    let n = t.len();
    let min_len = o
        .min_points
        .max((o.min_fraction * n as f64).ceil() as usize)
        .max(o.blocks * 2);
    if n < min_len {
        return Plateau::None;
    }
    let x: Vec<f64> = t.iter().map(|t| t.ln()).collect();
    let step = ((o.step_fraction * n as f64).floor() as usize).max(1);
    let mut j = 0;
    while n - j >= min_len {
        if is_flat(&x[j..], &v[j..], o) {
            let (_, m) = block_means(&x[j..], &v[j..], o.blocks);
            let error = std_dev(&m) / (m.len() as f64).sqrt();
            return Plateau::Found {
                start: t[j],
                end: t[n - 1],
                mean: mean(&m),
                error,
                points: n - j,
            };
        }
        j += step;
    }
    Plateau::None
}

/// One ratio's plateau over independent seeds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeedMean {
    /// Mean of the per-seed plateau values.
    pub mean: f64,
    /// Standard error of that mean from the spread of the seeds, `s/√n` (`None` for one
    /// seed).
    pub seed_error: Option<f64>,
    /// Cross-check: the root-mean-square per-seed block-averaging error over `√n`.
    pub block_error: f64,
    /// Latest plateau start over the seeds (`d √(m/T(0))`).
    pub start: f64,
    /// Number of seeds `n`.
    pub n: usize,
}

impl SeedMean {
    /// The reported error: the standard error of the seed mean, or the block error for a
    /// single seed.
    pub fn error(&self) -> f64 {
        self.seed_error.unwrap_or(self.block_error)
    }
}

/// Combine one ratio's plateaus over seeds: the mean of the per-seed values with the
/// standard error of that mean from the seeds' spread (the seeds are independent, so this
/// is the honest error whatever the time correlation within a run); the block-averaging
/// error is kept as a cross-check. `None` unless every seed has a plateau.
pub fn combine_seeds(plateaus: &[Plateau]) -> Option<SeedMean> {
    let vals: Vec<(f64, f64, f64)> = plateaus
        .iter()
        .map(|p| match *p {
            Plateau::Found {
                start, mean, error, ..
            } => Some((mean, error, start)),
            Plateau::None => None,
        })
        .collect::<Option<Vec<_>>>()?;
    if vals.is_empty() {
        return None;
    }
    let k = vals.len() as f64;
    let means: Vec<f64> = vals.iter().map(|v| v.0).collect();
    let block_error = (vals.iter().map(|v| v.1 * v.1).sum::<f64>() / k).sqrt() / k.sqrt();
    let seed_error = (vals.len() >= 2).then(|| std_dev(&means) / k.sqrt());
    let start = vals.iter().map(|v| v.2).fold(f64::NEG_INFINITY, f64::max);
    Some(SeedMean {
        mean: mean(&means),
        seed_error,
        block_error,
        start,
        n: vals.len(),
    })
}
