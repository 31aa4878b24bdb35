//! Small statistics used by the calibration: means, standard errors, block averages and
//! straight-line least squares. No physics here.

/// Arithmetic mean (NaN for an empty slice).
pub fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// Sample standard deviation with `n − 1` (NaN for fewer than two values).
pub fn std_dev(x: &[f64]) -> f64 {
    if x.len() < 2 {
        return f64::NAN;
    }
    let m = mean(x);
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64).sqrt()
}

/// Standard error of the mean, `s/√n` (NaN for fewer than two values).
pub fn std_error(x: &[f64]) -> f64 {
    std_dev(x) / (x.len() as f64).sqrt()
}

/// Means of `blocks` consecutive blocks of (nearly) equal size, with the mean of each
/// block's `x` (block centres). Block `b` holds indices `⌊b n/B⌋ .. ⌊(b+1) n/B⌋`.
pub fn block_means(x: &[f64], y: &[f64], blocks: usize) -> (Vec<f64>, Vec<f64>) {
    let n = y.len();
    let mut cx = Vec::with_capacity(blocks);
    let mut my = Vec::with_capacity(blocks);
    for b in 0..blocks {
        let (lo, hi) = (b * n / blocks, (b + 1) * n / blocks);
        if hi > lo {
            cx.push(mean(&x[lo..hi]));
            my.push(mean(&y[lo..hi]));
        }
    }
    (cx, my)
}

/// Least-squares straight line `y = a + b x`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    /// Intercept `a`.
    pub intercept: f64,
    /// Slope `b`.
    pub slope: f64,
    /// Standard error of the slope from the residual scatter (`n − 2` degrees of freedom).
    pub slope_error: f64,
    /// Residual standard deviation.
    pub residual_sd: f64,
}

/// Ordinary least squares of `y` on `x` (at least three points; NaN otherwise).
pub fn fit_line(x: &[f64], y: &[f64]) -> Line {
    let n = x.len() as f64;
    let (mx, my) = (mean(x), mean(y));
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let ss: f64 = x
        .iter()
        .zip(y)
        .map(|(a, b)| (b - intercept - slope * a).powi(2))
        .sum();
    let residual_sd = if n > 2.0 {
        (ss / (n - 2.0)).sqrt()
    } else {
        f64::NAN
    };
    Line {
        intercept,
        slope,
        slope_error: residual_sd / sxx.sqrt(),
        residual_sd,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_through_exact_points_and_blocks() {
        let x = [0.0, 1.0, 2.0, 3.0];
        let y = [1.0, 3.0, 5.0, 7.0];
        let l = fit_line(&x, &y);
        assert!((l.slope - 2.0).abs() < 1e-14 && (l.intercept - 1.0).abs() < 1e-14);
        assert!(l.slope_error < 1e-14);
        let (c, m) = block_means(&x, &y, 2);
        assert_eq!(c, vec![0.5, 2.5]);
        assert_eq!(m, vec![2.0, 6.0]);
        assert!((std_dev(&[1.0, 3.0]) - 2f64.sqrt()).abs() < 1e-15);
    }
}
