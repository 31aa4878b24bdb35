//! The homogeneous cooling state (HCS) predicted by the partial rates of
//! [`super::partial`] (THEORY.md §8), and the mean-field evolution of the three
//! temperatures in time.
//!
//! **Cooling state.** In the HCS every temperature decays at the same rate,
//! `d ln T_S/dt = d ln T_R/dt = d ln θ/dt = −ζ`: two equations for `x = T_R/T_S` and
//! `y = θ/T_R`, `F(ln x, ln y) = (d ln x/dt, d ln y/dt) = 0`. They are solved by Newton's
//! method with a backtracking line search in the log variables, from several starts; the
//! solution is accepted only if every converged start finds the same root and the residual
//! is at round-off. At `β = 1` there are no spheres: only `F₂(ln y) = 0` is solved and
//! `x` is undefined. At `β = 0` the rods are tracers in the sphere gas (`n_R → 0`).
//! The relaxation rates are the eigenvalues of the Jacobian `∂F/∂(ln x, ln y)` at the root.
//!
//! **Evolution.** `dT_X/dt = n T^{3/2} r_X(T_S, T_R, θ)/√m` (`r_X` the dimensionless rates)
//! integrated in `ln T_X` by an embedded Dormand–Prince 5(4) Runge–Kutta pair with error
//! control (Dormand & Prince, J. Comput. Appl. Math. 6, 19 (1980); Hairer, Nørsett &
//! Wanner, *Solving ODEs I*, §II.5). It is written here rather than taken from a crate:
//! the system has three smooth, non-stiff equations, the method is forty lines, and no
//! crate in the project's dependency set offers an adaptive Runge–Kutta integrator.
//!
//! Units: temperatures in any common unit (`T(0)` for the evolution), rates and
//! relaxation rates per `n d² √(T/m)`, time in `d √(m/T(0))` at number density `n` (`d⁻³`).

use super::cooling::{self, Temperatures, check_alpha, check_beta};
use super::partial::NodeSet;
use super::{Estimate, Method};
use crate::error::{HaffError, Result};
use crate::geometry::Rod;

/// The predicted homogeneous cooling state (all ratios dimensionless).
#[derive(Debug, Clone, serde::Serialize)]
pub struct CoolingState {
    /// Aspect ratio ξ.
    pub xi: f64,
    /// Rod fraction β.
    pub beta: f64,
    /// Restitution α.
    pub alpha: f64,
    /// `T_R/T_S` (`None` at `β = 1`, where there are no spheres).
    pub t_r_over_t_s: Option<f64>,
    /// Error of `T_R/T_S` propagated from the rate errors, `|J⁻¹ δF|`.
    pub t_r_over_t_s_err: Option<f64>,
    /// `θ/T_R`.
    pub theta_over_t_r: f64,
    /// Error of `θ/T_R`.
    pub theta_over_t_r_err: f64,
    /// `T_R/T` (`T` the mixture temperature, Eq. 1).
    pub t_r_over_t: f64,
    /// `T_S/T` (`None` at `β = 1`).
    pub t_s_over_t: Option<f64>,
    /// `θ/T`.
    pub theta_over_t: f64,
    /// Cooling rate `ζ = −d ln T/dt` per `n d² √(T/m)` from the partial rates (node set).
    pub zeta: Estimate,
    /// `Γ̃` of Eq. (12) at the predicted ratios (quadrature; units `d²`); `(1−α²) Γ̃ = ζ`.
    pub gamma_tilde: Estimate,
    /// `Γ̃_o` of Eq. (15) (equipartition; units `d²`).
    pub gamma_tilde_o: Estimate,
    /// `Γ̃/Γ̃_o`.
    pub gamma_tilde_over_gamma_o: f64,
    /// Real parts of the eigenvalues of `∂(d ln x/dt, d ln y/dt)/∂(ln x, ln y)` at the root,
    /// per `n d² √(T/m)`, most negative first (one value at `β = 1`).
    pub relaxation_rates: Vec<f64>,
    /// Their imaginary parts (zero unless the approach oscillates).
    pub relaxation_rates_imag: Vec<f64>,
    /// `‖F‖_∞` at the root relative to the gross magnitude of the rates (round-off ≈ 1e-15).
    pub residual: f64,
    /// Number of Newton starts tried.
    pub starts: usize,
    /// Number of starts that converged (all to this root).
    pub converged_starts: usize,
    /// Whether the root was found only by continuation in ξ (counted as one more start).
    pub continuation: bool,
}

/// Options of the cooling-state solver.
#[derive(Debug, Clone, Copy)]
pub struct HcsOptions {
    /// Gauss–Legendre points per direction of the node set.
    pub nodes: usize,
    /// Relative tolerance of the quadrature for `Γ̃` and `Γ̃_o`.
    pub gamma_tol: f64,
}

impl Default for HcsOptions {
    fn default() -> Self {
        HcsOptions {
            nodes: super::partial::DEFAULT_NODES,
            gamma_tol: 1e-12,
        }
    }
}

/// A residual at or below this multiple of the gross rate magnitude is "converged": the
/// node sums carry round-off of about `√N ε ≈ 6e-15` for `N ≈ 3000` nodes, and the Newton
/// polish adds a few of those; 1e-12 leaves a factor of ~100.
pub const ACCEPT_RESIDUAL: f64 = 1e-12;

/// Two converged starts with log variables closer than this found the same root
/// (Newton stops at round-off, `|Δ ln| ~ 1e-13 / |λ|` with `|λ|` the relaxation rates).
const SAME_ROOT: f64 = 1e-7;

/// The mixture temperatures at ratios `x = T_R/T_S`, `y = θ/T_R`, normalised to `T = 1`
/// (Eq. 1). At `β = 1` the sphere temperature is a placeholder equal to `T_R`.
pub fn temperatures_at(beta: f64, x: f64, y: f64) -> Temperatures {
    if beta == 1.0 {
        let t_r = 1.0 / (1.0 + y);
        return Temperatures {
            t_s: t_r,
            t_r,
            theta: y * t_r,
        };
    }
    let t_s = 1.0 / ((1.0 - beta) + beta * x * (1.0 + y));
    Temperatures {
        t_s,
        t_r: x * t_s,
        theta: y * x * t_s,
    }
}

/// The ratio dynamics `F = (d ln x/dt, d ln y/dt)` per `n d² √(T/m)` at `(ln x, ln y)`,
/// with the gross magnitude of the log rates (scale of their round-off).
pub struct RatioDynamics<'a> {
    nodes: &'a NodeSet,
    beta: f64,
    alpha: f64,
}

impl<'a> RatioDynamics<'a> {
    /// The dynamics for one mixture.
    pub fn new(nodes: &'a NodeSet, beta: f64, alpha: f64) -> Self {
        RatioDynamics { nodes, beta, alpha }
    }

    /// Number of unknowns: 2, or 1 at `β = 1`.
    pub fn dim(&self) -> usize {
        if self.beta == 1.0 { 1 } else { 2 }
    }

    /// Log rates `[d ln T_S/dt, d ln T_R/dt, d ln θ/dt]` per `n d² √(T/m)` and the gross
    /// scale, at `(ln x, ln y)`.
    pub fn log_rates(&self, z: [f64; 2]) -> ([f64; 3], f64) {
        let t = temperatures_at(self.beta, z[0].exp(), z[1].exp());
        let (r, g) = self.nodes.raw_rates(self.beta, self.alpha, &t);
        let temps = [t.t_s, t.t_r, t.theta];
        let l = [0, 1, 2].map(|i| r[i] / temps[i]);
        let gross = (0..3).map(|i| g[i] / temps[i]).fold(0.0, f64::max);
        (l, gross)
    }

    /// `F` in the first [`Self::dim`] components (the rest zero), and the gross scale.
    pub fn eval(&self, z: [f64; 2]) -> ([f64; 2], f64) {
        let (l, g) = self.log_rates(z);
        if self.dim() == 1 {
            ([l[2] - l[1], 0.0], g)
        } else {
            ([l[1] - l[0], l[2] - l[1]], g)
        }
    }

    /// The unknowns' indices in `z = (ln x, ln y)`: both, or only `ln y` at `β = 1`.
    fn unknowns(&self) -> &'static [usize] {
        if self.dim() == 1 { &[1] } else { &[0, 1] }
    }

    /// Jacobian `∂F_r/∂z_c` over the unknowns (at `β = 1` the single entry is
    /// `∂F₁/∂ ln y`), by central differences (step `h = 1e-5` in the log variables:
    /// truncation `h² F‴ ~ 1e-10`, round-off `ε·gross/h ~ 1e-11`, both relative).
    pub fn jacobian(&self, z: [f64; 2]) -> [[f64; 2]; 2] {
        let h = 1e-5;
        let mut j = [[0.0; 2]; 2];
        for (c, &var) in self.unknowns().iter().enumerate() {
            let (mut zp, mut zm) = (z, z);
            zp[var] += h;
            zm[var] -= h;
            let (fp, fm) = (self.eval(zp).0, self.eval(zm).0);
            for r in 0..self.dim() {
                j[r][c] = (fp[r] - fm[r]) / (2.0 * h);
            }
        }
        j
    }
}

/// Outcome of one Newton run.
#[derive(Debug, Clone, Copy)]
struct Root {
    z: [f64; 2],
    residual: f64,
}

/// Solve `J δ = −F` (dimension 1 or 2) for the change `δ` of `(ln x, ln y)` (at dimension 1
/// only `ln y` changes); `None` if singular.
fn newton_step(j: &[[f64; 2]; 2], f: [f64; 2], dim: usize) -> Option<[f64; 2]> {
    if dim == 1 {
        return (j[0][0] != 0.0).then(|| [0.0, -f[0] / j[0][0]]);
    }
    let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    Some([
        (-f[0] * j[1][1] + f[1] * j[0][1]) / det,
        (-f[1] * j[0][0] + f[0] * j[1][0]) / det,
    ])
}

fn norm_inf(f: [f64; 2]) -> f64 {
    f[0].abs().max(f[1].abs())
}

/// Damped Newton from `z0`: full step if it lowers `‖F‖`, else halve (up to 40 times);
/// steps are capped at 3 in each log variable (a factor e³ per iteration).
fn newton(dyn_: &RatioDynamics, z0: [f64; 2]) -> Option<Root> {
    let dim = dyn_.dim();
    let mut z = z0;
    let (mut f, g) = dyn_.eval(z);
    let mut best = norm_inf(f) / g;
    for _ in 0..200 {
        if !best.is_finite() {
            return None;
        }
        if best <= 1e-15 {
            break;
        }
        let j = dyn_.jacobian(z);
        let mut d = newton_step(&j, f, dim)?;
        let big = norm_inf(d);
        if big > 3.0 {
            d = [d[0] * 3.0 / big, d[1] * 3.0 / big];
        }
        let mut lam = 1.0;
        let mut improved = false;
        for _ in 0..40 {
            let zt = [z[0] + lam * d[0], z[1] + lam * d[1]];
            let (ft, gt) = dyn_.eval(zt);
            let rt = norm_inf(ft) / gt;
            if rt.is_finite() && rt < best {
                (z, f, best, improved) = (zt, ft, rt, true);
                break;
            }
            lam *= 0.5;
        }
        if !improved {
            break; // stagnation: at round-off, or stuck
        }
        if z[0].abs() > 80.0 || z[1].abs() > 80.0 {
            return None; // ratios beyond e^±80: diverging
        }
    }
    (best <= ACCEPT_RESIDUAL).then_some(Root { z, residual: best })
}

/// Eigenvalues of a 2×2 (or 1×1) matrix as `(real, imag)` pairs, most negative real part first.
fn eigenvalues(j: &[[f64; 2]; 2], dim: usize) -> Vec<(f64, f64)> {
    if dim == 1 {
        return vec![(j[0][0], 0.0)];
    }
    let tr = j[0][0] + j[1][1];
    let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    let disc = 0.25 * tr * tr - det;
    let mut v = if disc >= 0.0 {
        let s = disc.sqrt();
        // stable form: the larger-magnitude root first, the other from det
        let l1 = 0.5 * tr - s.copysign(tr);
        let l2 = if l1 != 0.0 {
            det / l1
        } else {
            0.5 * tr + s.copysign(tr)
        };
        vec![(l1, 0.0), (l2, 0.0)]
    } else {
        let s = (-disc).sqrt();
        vec![(0.5 * tr, -s), (0.5 * tr, s)]
    };
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}

/// The starting points `(ln x, ln y)` of the solver: equipartition, both ratios low,
/// both high, and a large `θ/T_R` (the near-sphere regime, where the rotation decouples
/// and `θ/T_R` grows like `(1−α)/(1+α) · 4I/(3⟨X⟩)`, from balancing the loss of translational
/// energy against the gain from rotation, THEORY.md §8).
fn starts(nodes: &NodeSet, alpha: f64) -> Vec<[f64; 2]> {
    let mut v = vec![
        [0.0, (2.0f64 / 3.0).ln()],
        [0.5f64.ln(), 0.2f64.ln()],
        [2.0f64.ln(), 5.0f64.ln()],
        [0.0, 30.0f64.ln()],
    ];
    let (sum_w, sum_wx) = nodes
        .rr_nodes()
        .iter()
        .fold((0.0, 0.0), |(a, b), &(x, w)| (a + w, b + w * x));
    let mean_x = sum_wx / sum_w;
    let inertia = nodes.rod().inertia;
    if alpha < 1.0 && mean_x > 0.0 {
        let y = (1.0 - alpha) / (1.0 + alpha) * 4.0 * inertia / (3.0 * mean_x);
        if y.is_finite() && y > 30.0 {
            v.push([0.0, y.ln()]);
            v.push([0.0, (0.5 * y).ln()]); // the RS contacts have half the lever arm sum
        }
    }
    v
}

/// Round-off level of `F` relative to the gross magnitude of the rates: `√N ε` for the
/// `N ≈ 3000`-node sums is 6e-15; 1e-14 is used for the root's uncertainty.
const NOISE: f64 = 1e-14;

/// `|J⁻¹| |δF|` component-wise: the sum of the absolute responses to each component of
/// `δF` separately (an upper bound on the change of `(ln x, ln y)` for `|δF_i| ≤ δF_i`).
fn response(j: &[[f64; 2]; 2], df: [f64; 2], dim: usize) -> [f64; 2] {
    let mut out = [0.0; 2];
    for k in 0..dim {
        let mut e = [0.0; 2];
        e[k] = df[k];
        let d = newton_step(j, e, dim).unwrap_or([f64::INFINITY; 2]);
        out[0] += d[0].abs();
        out[1] += d[1].abs();
    }
    out
}

/// Follow the cooling state along `u = ln(ξ − 1)` from `ξ = 1.5` (solved from the standard
/// starts) to the requested rod, each step starting Newton from the previous root and
/// halving the step on failure; finally polish on `target`. `None` if the path breaks.
fn continuation(
    rod: &Rod,
    beta: f64,
    alpha: f64,
    nodes: usize,
    target: &RatioDynamics,
) -> Option<Root> {
    let u_end = (rod.xi - 1.0).ln();
    let mut u = 0.5f64.ln();
    let start_nodes = NodeSet::new(&Rod::new(1.0 + u.exp()).ok()?, nodes);
    let mut z = starts(&start_nodes, alpha)
        .iter()
        .find_map(|&z0| newton(&RatioDynamics::new(&start_nodes, beta, alpha), z0))?
        .z;
    let mut step = 0.5f64.copysign(u_end - u);
    while (u_end - u).abs() > 0.0 {
        let next = if (u_end - u).abs() <= step.abs() {
            u_end
        } else {
            u + step
        };
        let ns = NodeSet::new(&Rod::new(1.0 + next.exp()).ok()?, nodes);
        match newton(&RatioDynamics::new(&ns, beta, alpha), z) {
            Some(r) => {
                (u, z) = (next, r.z);
                step *= 1.5;
            }
            None if step.abs() > 1e-3 => step *= 0.5,
            None => return None,
        }
    }
    newton(target, z)
}

/// The homogeneous cooling state for aspect ratio `xi`, rod fraction `beta`, restitution
/// `alpha` (THEORY.md §8; module doc). Errors if no start converges to a root with a
/// residual at round-off, or if different starts find different roots.
pub fn cooling_state(xi: f64, beta: f64, alpha: f64, opts: HcsOptions) -> Result<CoolingState> {
    let rod = Rod::new(xi)?;
    check_beta(beta)?;
    check_alpha(alpha)?;
    if xi == 1.0 {
        return Err(HaffError::range(
            "--xi",
            xi,
            "must be > 1 for a cooling state: at xi = 1 the rotation decouples and theta/T_R has no steady value",
        ));
    }
    let nodes = NodeSet::new(&rod, opts.nodes);
    cooling_state_on(&nodes, beta, alpha, opts)
}

/// [`cooling_state`] on a prepared node set.
pub fn cooling_state_on(
    nodes: &NodeSet,
    beta: f64,
    alpha: f64,
    opts: HcsOptions,
) -> Result<CoolingState> {
    check_beta(beta)?;
    check_alpha(alpha)?;
    let rod = *nodes.rod();
    if rod.xi == 1.0 {
        return Err(HaffError::range(
            "--xi",
            rod.xi,
            "must be > 1 for a cooling state: at xi = 1 the rotation decouples and theta/T_R has no steady value",
        ));
    }
    let dyn_ = RatioDynamics::new(nodes, beta, alpha);
    let dim = dyn_.dim();
    let starts = starts(nodes, alpha);
    let mut roots: Vec<Root> = starts.iter().filter_map(|&z0| newton(&dyn_, z0)).collect();
    let mut tried = starts.len();
    if roots.is_empty() {
        // fallback: follow the root from ξ = 1.5 (where equipartition is a good start) along
        // ln(ξ − 1) to the requested shape
        tried += 1;
        roots.extend(continuation(&rod, beta, alpha, opts.nodes, &dyn_));
    }
    let Some(first) = roots
        .iter()
        .copied()
        .min_by(|a, b| a.residual.total_cmp(&b.residual))
    else {
        return Err(HaffError::Numerical(format!(
            "no cooling state found for xi = {}, beta = {beta}, alpha = {alpha}: Newton failed from all {tried} starts and along the continuation in xi",
            rod.xi
        )));
    };
    // the root is fixed only up to the round-off of F: σ_z = |J⁻¹| · NOISE · gross
    let j = dyn_.jacobian(first.z);
    let (_, gross) = dyn_.eval(first.z);
    let sigma = response(&j, [NOISE * gross; 2], dim);
    for r in &roots {
        let close = |i: usize| (r.z[i] - first.z[i]).abs() <= SAME_ROOT + 10.0 * sigma[i];
        if !(close(1) && (dim == 1 || close(0))) {
            return Err(HaffError::Numerical(format!(
                "several cooling states found for xi = {}, beta = {beta}, alpha = {alpha}: (T_R/T_S, theta/T_R) = ({}, {}) and ({}, {}); refusing to choose",
                rod.xi,
                first.z[0].exp(),
                first.z[1].exp(),
                r.z[0].exp(),
                r.z[1].exp()
            )));
        }
    }
    let z = first.z;
    let (x, y) = (z[0].exp(), z[1].exp());
    let temps = temperatures_at(beta, x, y);
    // errors: rates from the node set with their error estimates, propagated by J⁻¹
    let rates = nodes.partial_rates(beta, alpha, &temps)?;
    let l_err = [
        rates.t_s.total.error / temps.t_s,
        rates.t_r.total.error / temps.t_r,
        rates.theta.total.error / temps.theta,
    ];
    let f_err = if dim == 1 {
        [l_err[2] + l_err[1], 0.0]
    } else {
        [l_err[1] + l_err[0], l_err[2] + l_err[1]]
    };
    let e = response(&j, f_err, dim);
    let err_ln = [e[0] + sigma[0], e[1] + sigma[1]];
    let zeta_v = -rates.mixture(beta); // T = 1: −d ln T/dt = −Σ weights · rates
    let zeta_e = (1.0 - beta) * rates.t_s.total.error
        + beta * (rates.t_r.total.error + rates.theta.total.error);
    let q = Method::Quadrature {
        rel_tol: opts.gamma_tol,
    };
    let g = cooling::gamma_tilde(&rod, beta, &temps, q)?;
    let eig = eigenvalues(&j, dim);
    let spheres = beta < 1.0;
    Ok(CoolingState {
        xi: rod.xi,
        beta,
        alpha,
        t_r_over_t_s: spheres.then_some(x),
        t_r_over_t_s_err: spheres.then_some(x * err_ln[0]),
        theta_over_t_r: y,
        theta_over_t_r_err: y * err_ln[1],
        t_r_over_t: temps.t_r,
        t_s_over_t: spheres.then_some(temps.t_s),
        theta_over_t: temps.theta,
        zeta: Estimate::new(zeta_v, zeta_e),
        gamma_tilde: g.gamma_tilde,
        gamma_tilde_o: g.gamma_tilde_o,
        gamma_tilde_over_gamma_o: g.gamma_tilde.value / g.gamma_tilde_o.value,
        relaxation_rates: eig.iter().map(|e| e.0).collect(),
        relaxation_rates_imag: eig.iter().map(|e| e.1).collect(),
        residual: first.residual,
        starts: tried,
        converged_starts: roots.len(),
        continuation: tried > starts.len(),
    })
}

/// One output row of the evolution: time in `d √(m/T(0))` (at density `n`), Haff's time
/// `τ` (dimensionless), temperatures in `T(0)`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct EvolutionPoint {
    /// Time `t` (units `d √(m/T(0))` at the chosen density `n`).
    pub time: f64,
    /// `τ = (1−α²)/2 · n Γ̃_o √(T(0)/m) · t` (THEORY.md §5).
    pub tau: f64,
    /// The temperatures (units `T(0)`).
    pub temps: Temperatures,
    /// Mixture temperature `T` (units `T(0)`).
    pub t: f64,
}

/// Options of [`evolve`].
#[derive(Debug, Clone, Copy)]
pub struct EvolveOptions {
    /// Number density `n` (units `d⁻³`); the rates scale with it.
    pub density: f64,
    /// Stop at the first step with `T ≤ until_temperature · T(0)`.
    pub until_temperature: f64,
    /// Stop at this time at the latest (units `d √(m/T(0))`).
    pub until_time: Option<f64>,
    /// Local error tolerance per step on each `ln T_X` (absolute, i.e. relative on `T_X`).
    pub tol: f64,
    /// Output rows per decade of time.
    pub points_per_decade: usize,
    /// Largest number of accepted steps (7 rate evaluations of ~25 µs each per step: 200 000
    /// steps take ~40 s on two shared cores).
    pub max_steps: usize,
}

impl Default for EvolveOptions {
    fn default() -> Self {
        EvolveOptions {
            density: 1.0,
            until_temperature: 0.01,
            until_time: None,
            tol: 1e-10,
            points_per_decade: 20,
            max_steps: 200_000,
        }
    }
}

/// The result of [`evolve`].
#[derive(Debug, Clone)]
pub struct Evolution {
    /// Output rows: `t = 0`, then log-spaced times, then the stopping point.
    pub points: Vec<EvolutionPoint>,
    /// `Γ̃_o` of Eq. (15) used for `τ` (units `d²`).
    pub gamma_tilde_o: f64,
    /// Accepted and rejected steps.
    pub steps: (usize, usize),
    /// Why the run stopped before its target (`None` if it reached it).
    pub stopped: Option<String>,
}

/// Dormand–Prince 5(4) coefficients (Hairer, Nørsett & Wanner, Table II.5.2).
mod dp {
    // nodes c = (0, 1/5, 3/10, 4/5, 8/9, 1, 1): the system is autonomous, so only A, B, E enter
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
}

/// Integrate the mean-field rate equations from `start` (any positive temperatures; the
/// output is in units of `T(0) = start.mixture(β)`) until `T ≤ until_temperature · T(0)` or
/// `until_time` (module doc). Errors if `α = 1` without `until_time` (the gas never cools),
/// If the step budget runs out (a stiff case: near `ξ = 1` the ratios relax ~1e10 times
/// faster than the gas cools), the rows computed so far are returned with
/// [`Evolution::stopped`] set.
pub fn evolve(
    nodes: &NodeSet,
    beta: f64,
    alpha: f64,
    start: Temperatures,
    opts: EvolveOptions,
) -> Result<Evolution> {
    evolve_with_progress(nodes, beta, alpha, start, opts, |_| {})
}

/// [`evolve`], calling `on_step` with the state after every accepted step (for progress).
pub fn evolve_with_progress(
    nodes: &NodeSet,
    beta: f64,
    alpha: f64,
    start: Temperatures,
    opts: EvolveOptions,
    mut on_step: impl FnMut(&EvolutionPoint),
) -> Result<Evolution> {
    check_beta(beta)?;
    check_alpha(alpha)?;
    let start = Temperatures::new(start.t_s, start.t_r, start.theta)?;
    if !(opts.density.is_finite() && opts.density > 0.0) {
        return Err(HaffError::range(
            "--density",
            opts.density,
            "the number density must be finite and > 0",
        ));
    }
    if !(opts.until_temperature > 0.0 && opts.until_temperature < 1.0) {
        return Err(HaffError::range(
            "--until-temperature",
            opts.until_temperature,
            "must be in (0, 1) (units of T(0))",
        ));
    }
    if let Some(t) = opts.until_time {
        if !(t.is_finite() && t > 0.0) {
            return Err(HaffError::range(
                "--until-time",
                t,
                "must be finite and > 0",
            ));
        }
    } else if alpha == 1.0 {
        return Err(HaffError::range(
            "--until-time",
            "none",
            "is required at alpha = 1 (elastic: T never falls)",
        ));
    }
    if !(opts.tol > 0.0 && opts.tol < 1e-2) {
        return Err(HaffError::range("--tol", opts.tol, "must be in (0, 1e-2)"));
    }
    let rod = *nodes.rod();
    let t0 = start.mixture(beta);
    let s = Temperatures {
        t_s: start.t_s / t0,
        t_r: start.t_r / t0,
        theta: start.theta / t0,
    };
    let q = Method::Quadrature { rel_tol: 1e-12 };
    let g_o = cooling::gamma_tilde_o(beta, cooling::d_rr(&rod, q), cooling::d_rs(&rod, q), q).value;
    let tau_of = |t: f64| 0.5 * (1.0 - alpha * alpha) * opts.density * g_o * t; // T(0) = 1, m = 1
    let rhs = |z: &[f64; 3]| -> [f64; 3] {
        let t = Temperatures {
            t_s: z[0].exp(),
            t_r: z[1].exp(),
            theta: z[2].exp(),
        };
        let (r, _) = nodes.raw_rates(beta, alpha, &t);
        [
            opts.density * r[0] / t.t_s,
            opts.density * r[1] / t.t_r,
            opts.density * r[2] / t.theta,
        ]
    };
    let point = |time: f64, z: &[f64; 3]| {
        let temps = Temperatures {
            t_s: z[0].exp(),
            t_r: z[1].exp(),
            theta: z[2].exp(),
        };
        EvolutionPoint {
            time,
            tau: tau_of(time),
            t: temps.mixture(beta),
            temps,
        }
    };
    let mut z = [s.t_s.ln(), s.t_r.ln(), s.theta.ln()];
    let mut k0 = rhs(&z);
    let rate0 = k0
        .iter()
        .fold(0.0f64, |a, b| a.max(b.abs()))
        .max(opts.density * 1e-3);
    // first output at 1e-3 of the initial relaxation/cooling time, then log-spaced
    let t_first = 1e-3 / rate0;
    let ppd = opts.points_per_decade.max(1) as f64;
    let out_time = |k: usize| t_first * 10f64.powf(k as f64 / ppd);
    let mut points = vec![point(0.0, &z)];
    let mut next_out = 0usize;
    let mut t = 0.0;
    let mut h = 0.1 * t_first;
    let (mut accepted, mut rejected) = (0usize, 0usize);
    let t_end = opts.until_time.unwrap_or(f64::INFINITY);
    let mut stopped = None;
    loop {
        if accepted >= opts.max_steps {
            let p = point(t, &z);
            stopped = Some(format!(
                "step budget of {} steps (--max-steps) exhausted at t = {t:e}, T = {:e}: the ratios relax much faster than the gas cools (stiff; near xi = 1)",
                opts.max_steps, p.t
            ));
            if points.last().is_none_or(|q| q.time < t) {
                points.push(p);
            }
            break;
        }
        let target = out_time(next_out).min(t_end);
        let lands = h >= target - t;
        let hs = if lands { target - t } else { h };
        // one Dormand–Prince step of size hs
        let mut k = [[0.0; 3]; 7];
        k[0] = k0;
        for st in 1..7 {
            let mut zs = z;
            for (j, kj) in k.iter().enumerate().take(st) {
                for i in 0..3 {
                    zs[i] += hs * dp::A[st][j] * kj[i];
                }
            }
            k[st] = rhs(&zs);
        }
        let mut zn = z;
        let mut err = 0.0f64;
        for i in 0..3 {
            let mut e = 0.0;
            for st in 0..7 {
                zn[i] += hs * dp::B[st] * k[st][i];
                e += hs * dp::E[st] * k[st][i];
            }
            err = err.max(e.abs() / opts.tol);
        }
        if !err.is_finite() || zn.iter().any(|v| !v.is_finite()) {
            h = 0.25 * hs;
            rejected += 1;
            continue;
        }
        let factor = if err == 0.0 {
            5.0
        } else {
            (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
        };
        if err <= 1.0 {
            t = if lands { target } else { t + hs };
            z = zn;
            k0 = k[6]; // first same as last
            accepted += 1;
            let p = point(t, &z);
            on_step(&p);
            let done = p.t <= opts.until_temperature || t >= t_end;
            if lands || done {
                points.push(p);
                next_out += usize::from(lands);
            }
            if done {
                break;
            }
            // a step shortened to land on an output time says little about the next one
            h = if lands {
                h.max(hs * factor)
            } else {
                hs * factor
            };
        } else {
            rejected += 1;
            h = hs * factor;
        }
    }
    Ok(Evolution {
        points,
        gamma_tilde_o: g_o,
        steps: (accepted, rejected),
        stopped,
    })
}

/// The paper's start (Sec. IV; THEORY.md §6): equal energy per degree of freedom,
/// `T_S = T_R = 3θ/2`, normalised to `T(0) = 1` — `T_S = T_R = 3/(3 + 2β)`, `θ = 2/(3 + 2β)`.
pub fn paper_start(beta: f64) -> Temperatures {
    let t = 3.0 / (3.0 + 2.0 * beta);
    Temperatures {
        t_s: t,
        t_r: t,
        theta: 2.0 * t / 3.0,
    }
}
