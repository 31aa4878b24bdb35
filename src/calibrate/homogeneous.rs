//! The end of the homogeneous cooling state (theory notes [§7](crate::theory::notes::simulation)): the theory holds only while
//! the gas stays homogeneous, so fits and plateaus use the rows before it ends.
//!
//! Sources, in order of preference:
//! 1. the producer's per-row `homogeneous` column (the DEM's own density/velocity-field
//!    test, issue 3), or a number `homogeneous_until` (time, `d √(m/T(0))`) in `run.json`;
//! 2. otherwise detection from `T(t)` alone. In the homogeneous state Haff's law makes
//!    `y = (T/T(0))^{−1/2}` linear in `t` with slope `s = (1−α²)/2 · n χ Γ̃ √(T(0)/m)`
//!    (theory notes [§5](crate::theory::notes::cooling)), i.e. `−d ln T/dt ∝ T^{1/2}`. The history is cut into `C` chunks of
//!    equal rise of `y` (equal steps of Haff's τ), each chunk's slope `s_c` is fitted, the
//!    reference `s_ref` is the median of the first half of the chunks, and the state ends at
//!    the first chunk after the first from which `s_c < (1 − departure) s_ref` in two consecutive
//!    chunks (clusters and vortices slow the cooling, so `s_c` falls).

use super::stats::fit_line;
use super::timeseries::Timeseries;

/// Settings of the detection from `T(t)`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HomogeneousOptions {
    /// Number of chunks `C` of equal rise in `(T/T(0))^{−1/2}`.
    pub chunks: usize,
    /// Relative departure of a chunk's slope from the reference that ends the state.
    pub departure: f64,
}

impl Default for HomogeneousOptions {
    fn default() -> Self {
        HomogeneousOptions {
            chunks: 12,
            departure: 0.10,
        }
    }
}

/// Where the homogeneous window ends and how that was decided.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HomogeneousEnd {
    /// One past the last homogeneous row.
    pub rows: usize,
    /// Time of the last homogeneous row (`d √(m/T(0))`).
    pub time: f64,
    /// How it was found.
    pub source: EndSource,
}

/// How the end of the homogeneous state was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EndSource {
    /// The producer's `homogeneous` column.
    Flag,
    /// `homogeneous_until` in `run.json`.
    RunJson,
    /// Detected from the departure of `T^{−1/2}` from a straight line.
    Detected,
    /// Not reached: the whole run is homogeneous (by the producer's verdict or the detection).
    WholeRun,
}

/// What the producer of a run (its `run.json`) says about homogeneity.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Verdict {
    /// Nothing: detect the end from `T(t)`.
    Unknown,
    /// The gas stayed homogeneous throughout (the DEM's `"left": null`).
    Throughout,
    /// The gas left the homogeneous state at this time (`d √(m/T(0))`).
    LeftAt(f64),
}

/// The end of the homogeneous state of `ts`: the per-row flag if the history has one, else
/// the producer's verdict from `run.json`, else detection from `T(t)`.
pub fn homogeneous_end(
    ts: &Timeseries,
    verdict: Verdict,
    o: &HomogeneousOptions,
) -> HomogeneousEnd {
    let n = ts.len();
    let at = |rows: usize, source| HomogeneousEnd {
        rows,
        time: ts.time[rows.max(1) - 1],
        source,
    };
    if let Some(flags) = &ts.homogeneous {
        let rows = flags.iter().position(|h| !h).unwrap_or(n);
        return at(
            rows.max(1),
            if rows == n {
                EndSource::WholeRun
            } else {
                EndSource::Flag
            },
        );
    }
    if verdict == Verdict::Throughout {
        return at(n, EndSource::WholeRun);
    }
    if let Verdict::LeftAt(u) = verdict {
        let rows = ts.time.iter().position(|&t| t > u).unwrap_or(n);
        return at(
            rows.max(1),
            if rows == n {
                EndSource::WholeRun
            } else {
                EndSource::RunJson
            },
        );
    }
    match detect(ts, o) {
        Some(rows) => at(rows, EndSource::Detected),
        None => at(n, EndSource::WholeRun),
    }
}

/// Row index at which the slope of `(T/T(0))^{−1/2}` departs (see the module doc).
fn detect(ts: &Timeseries, o: &HomogeneousOptions) -> Option<usize> {
    let n = ts.len();
    let t0 = ts.t[0];
    let y: Vec<f64> = ts.t.iter().map(|t| (t / t0).powf(-0.5)).collect();
    let (y0, y1) = (y[0], y[n - 1]);
    if y1.is_nan() || y0.is_nan() || y1 <= y0 || o.chunks < 4 {
        return None;
    }
    // chunk boundaries where the running maximum of y first passes equally spaced
    // levels, each chunk holding at least MIN_ROWS rows (log-spaced output is sparse late)
    const MIN_ROWS: usize = 4;
    let mut runmax = y.clone();
    for i in 1..n {
        runmax[i] = runmax[i].max(runmax[i - 1]);
    }
    let mut bounds = vec![0usize];
    for c in 1..o.chunks {
        let level = y0 + (y1 - y0) * c as f64 / o.chunks as f64;
        let last = *bounds.last().unwrap_or(&0);
        let idx = runmax.partition_point(|&v| v < level).max(last + MIN_ROWS);
        if idx + MIN_ROWS > n {
            break;
        }
        if idx > last {
            bounds.push(idx);
        }
    }
    bounds.push(n);
    if bounds.len() < 5 {
        return None; // fewer than four chunks: too short to judge
    }
    let slopes: Vec<(usize, f64)> = bounds
        .windows(2)
        .map(|w| (w[0], fit_line(&ts.time[w[0]..w[1]], &y[w[0]..w[1]]).slope))
        .collect();
    let half = slopes.len() / 2;
    let mut early: Vec<f64> = slopes[..half].iter().map(|s| s.1).collect();
    early.sort_by(f64::total_cmp);
    let s_ref = early[early.len() / 2];
    let off = |s: f64| s < (1.0 - o.departure) * s_ref; // clusters slow the cooling
    (1..slopes.len())
        .find(|&c| off(slopes[c].1) && slopes.get(c + 1).is_none_or(|s| off(s.1)))
        .map(|c| slopes[c].0.max(1))
}
