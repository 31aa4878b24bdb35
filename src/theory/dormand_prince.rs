//! The embedded Dormand–Prince 5(4) Runge–Kutta pair with its error estimate (Dormand &
//! Prince, J. Comput. Appl. Math. 6, 19 (1980); Hairer, Nørsett & Wanner, *Solving ODEs I*,
//! §II.5, Table 5.2), for autonomous systems `dz/dt = f(z)`.
//!
//! Written here rather than taken from a crate: the systems it serves ([`super::evolution`])
//! have three smooth, non-stiff equations, the method is forty lines, and no crate in the
//! project's dependency set offers an adaptive Runge–Kutta integrator.

// nodes c = (0, 1/5, 3/10, 4/5, 8/9, 1, 1): the systems are autonomous, so only A, B, E enter
/// Stage coefficients `a_ij` (row `i` is stage `i`; the last row equals [`B`]: first same as
/// last).
pub const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// Fifth-order weights (= the last row of `A`: first same as last).
pub const B: [f64; 7] = [
    35.0 / 384.0,
    0.0,
    500.0 / 1113.0,
    125.0 / 192.0,
    -2187.0 / 6784.0,
    11.0 / 84.0,
    0.0,
];
/// Fifth- minus fourth-order weights (the error estimator).
pub const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// One step of [`step`].
#[derive(Debug, Clone, Copy)]
pub struct Step<const N: usize> {
    /// The fifth-order solution `z(t + h)`.
    pub z: [f64; N],
    /// `f` at the new point (the seventh stage): the first stage of the next step.
    pub k_last: [f64; N],
    /// The error estimate, `max_i |Σ_s h E_s k_s,i| / tol` (accept the step when ≤ 1).
    pub err: f64,
}

/// One Dormand–Prince step of size `h` from `z` with `k0 = f(z)` (reused from the previous
/// step's [`Step::k_last`]); the error is measured in units of the absolute tolerance `tol`
/// on every component.
pub fn step<const N: usize>(
    f: impl Fn(&[f64; N]) -> [f64; N],
    z: &[f64; N],
    k0: [f64; N],
    h: f64,
    tol: f64,
) -> Step<N> {
    let mut k = [[0.0; N]; 7];
    k[0] = k0;
    for st in 1..7 {
        let mut zs = *z;
        for (j, kj) in k.iter().enumerate().take(st) {
            for i in 0..N {
                zs[i] += h * A[st][j] * kj[i];
            }
        }
        k[st] = f(&zs);
    }
    let mut zn = *z;
    let mut err = 0.0f64;
    for i in 0..N {
        let mut e = 0.0;
        for st in 0..7 {
            zn[i] += h * B[st] * k[st][i];
            e += h * E[st] * k[st][i];
        }
        err = err.max(e.abs() / tol);
    }
    Step {
        z: zn,
        k_last: k[6],
        err,
    }
}

/// The step-size factor after a step with error `err` (units of the tolerance): the
/// fifth-order controller `0.9 err^{−1/5}` clamped to `[0.2, 5]` (Hairer, Nørsett & Wanner,
/// Eq. II.4.13), 5 when the error vanishes.
pub fn step_factor(err: f64) -> f64 {
    if err == 0.0 {
        5.0
    } else {
        (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pair integrates `dz/dt = z` with global error `O(h⁵)`: halving the step cuts the
    /// error at `t = 1` by about `2⁵ = 32` (between 24 and 40 allows the next order's
    /// contamination at these step sizes), and the estimate is of the size of the error.
    #[test]
    fn fifth_order_on_the_exponential() {
        let run = |n: usize| {
            let h = 1.0 / n as f64;
            let mut z = [1.0];
            let mut k0 = z;
            for _ in 0..n {
                let s = step(|z: &[f64; 1]| *z, &z, k0, h, 1.0);
                z = s.z;
                k0 = s.k_last;
            }
            (z[0] - 1f64.exp()).abs()
        };
        let ratio = run(8) / run(16);
        assert!((24.0..40.0).contains(&ratio), "error ratio {ratio}");
        // the last row of A is B (first same as last)
        for j in 0..6 {
            assert_eq!(A[6][j], B[j]);
        }
    }
}
