//! The homogeneous cooling state (HCS) predicted by the partial rates of
//! [`super::partial`] (theory notes [§8](crate::theory::notes::partial_rates)); its approach in time is [`super::evolution`].
//!
//! In the HCS every temperature decays at the same rate,
//! `d ln T_S/dt = d ln T_R/dt = d ln θ/dt = −ζ`: two equations for `x = T_R/T_S` and
//! `y = θ/T_R`, `F(ln x, ln y) = (d ln x/dt, d ln y/dt) = 0`. They are solved by Newton's
//! method with a backtracking line search in the log variables, from several starts; the
//! solution is accepted only if every converged start finds the same root and the residual
//! is at round-off. At `β = 1` there are no spheres: only `F₂(ln y) = 0` is solved and
//! `x` is undefined. At `β = 0` the rods are tracers in the sphere gas (`n_R → 0`).
//! The relaxation rates are the eigenvalues of the Jacobian `∂F/∂(ln x, ln y)` at the root.
//!
//! Units: temperatures in any common unit, rates and relaxation rates per `n d² √(T/m)`.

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
/// energy against the gain from rotation, theory notes [§8](crate::theory::notes::partial_rates)).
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
/// `alpha` (theory notes [§8](crate::theory::notes::partial_rates); module doc). Errors if no start converges to a root with a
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
        return Err(HaffError::NoCoolingState {
            xi: rod.xi,
            beta,
            alpha,
            starts: tried,
        });
    };
    // the root is fixed only up to the round-off of F: σ_z = |J⁻¹| · NOISE · gross
    let j = dyn_.jacobian(first.z);
    let (_, gross) = dyn_.eval(first.z);
    let sigma = response(&j, [NOISE * gross; 2], dim);
    for r in &roots {
        let close = |i: usize| (r.z[i] - first.z[i]).abs() <= SAME_ROOT + 10.0 * sigma[i];
        if !(close(1) && (dim == 1 || close(0))) {
            return Err(HaffError::SeveralCoolingStates {
                xi: rod.xi,
                beta,
                alpha,
                first: (first.z[0].exp(), first.z[1].exp()),
                second: (r.z[0].exp(), r.z[1].exp()),
            });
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
