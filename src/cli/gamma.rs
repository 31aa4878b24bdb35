//! `haff gamma`: the cooling coefficient Γ̃ of Eq. (12) with its error.

use super::{format::with_error, parse};
use crate::HaffError;
use crate::geometry::Rod;
use crate::theory::sampling::Sampler;
use crate::theory::{Estimate, GammaResult, Method, Temperatures, cooling};
use crate::units::UNITS_STATEMENT;

/// Which evaluator `--method` selects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodChoice {
    /// The fastest that meets `--tol`: quadrature (it reaches 1e-12 in well under a
    /// millisecond, see `haff accuracy`), or sampling when `--samples` is given.
    Auto,
    /// Deterministic nested quadrature (the reference).
    Quadrature,
    /// Monte Carlo over the excluded surfaces (importance sampling).
    Sampling,
}

/// Arguments of `haff gamma`.
#[derive(Debug, clap::Args)]
pub struct GammaArgs {
    /// Rod aspect ratio ξ = (l + 2r)/(2r), >= 1.
    #[arg(long, value_parser = parse::aspect_ratio)]
    pub xi: f64,
    /// Rod number fraction β = N_R/N, in [0, 1].
    #[arg(long, value_parser = parse::unit_interval)]
    pub beta: f64,
    /// Sphere translational temperature T_S (> 0; any unit, T_S = 1 by default).
    #[arg(long = "t-s", value_parser = parse::positive, default_value_t = 1.0)]
    pub t_s: f64,
    /// Rod translational temperature T_R (> 0; default 1, equipartition).
    #[arg(long = "t-r", value_parser = parse::positive, default_value_t = 1.0)]
    pub t_r: f64,
    /// Rod rotational temperature θ (> 0; default 2/3, equipartition).
    #[arg(long, value_parser = parse::positive, default_value_t = 2.0 / 3.0)]
    pub theta: f64,
    /// Restitution coefficient α in [0, 1]; adds the cooling rate ζ = (1−α²)Γ̃ to the output.
    #[arg(long, value_parser = parse::unit_interval)]
    pub alpha: Option<f64>,
    /// Evaluator.
    #[arg(long, value_enum, default_value_t = MethodChoice::Auto)]
    pub method: MethodChoice,
    /// Monte-Carlo estimator (with sampling).
    #[arg(long, value_enum, default_value_t = Sampler::Lattice)]
    pub sampler: Sampler,
    /// Target relative error of Γ̃ (> 0). Default 1e-10 (quadrature), 1e-4 (sampling).
    #[arg(long, value_parser = parse::positive, conflicts_with = "samples")]
    pub tol: Option<f64>,
    /// Points per bracket for sampling (>= 1; implies sampling under --method auto).
    #[arg(long, value_parser = parse::count)]
    pub samples: Option<u64>,
    /// Seed of the random streams (sampling).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Largest number of points per bracket the adaptive sampler will use for `--tol`.
const MAX_SAMPLES: u64 = 1 << 30;

/// Run `haff gamma`.
pub fn run(a: GammaArgs) -> anyhow::Result<()> {
    let rod = Rod::new(a.xi)?;
    let temps = Temperatures::new(a.t_s, a.t_r, a.theta)?;
    let beta = cooling::check_beta(a.beta)?;
    let sampling = match a.method {
        MethodChoice::Auto => a.samples.is_some(),
        MethodChoice::Quadrature => {
            if a.samples.is_some() {
                return Err(HaffError::range(
                    "--samples",
                    a.samples.unwrap_or(0),
                    "applies only to --method sampling",
                )
                .into());
            }
            false
        }
        MethodChoice::Sampling => true,
    };
    let start = std::time::Instant::now();
    let (result, method, met) = if sampling {
        match a.samples {
            Some(n) => {
                let m = Method::Sampling {
                    sampler: a.sampler,
                    samples: n,
                    seed: a.seed,
                };
                (cooling::gamma_tilde(&rod, beta, &temps, m)?, m, true)
            }
            None => {
                adaptive_sampling(&rod, beta, &temps, a.sampler, a.seed, a.tol.unwrap_or(1e-4))?
            }
        }
    } else {
        let m = Method::Quadrature {
            rel_tol: a.tol.unwrap_or(1e-10),
        };
        (cooling::gamma_tilde(&rod, beta, &temps, m)?, m, true)
    };
    let seconds = start.elapsed().as_secs_f64();
    let zeta = a.alpha.map(|al| result.gamma_tilde.scale(1.0 - al * al));
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&json(
                &a, beta, &temps, &result, method, seconds, zeta, met
            ))?
        );
    } else {
        print_text(&a, beta, &temps, &result, method, seconds, zeta, met);
    }
    Ok(())
}

/// Double the sample count until the relative standard error of Γ̃ is at most `tol`
/// (from 4096 points per bracket up to 2³⁰); also the Python package's `method="sampling"`.
pub fn adaptive_sampling(
    rod: &Rod,
    beta: f64,
    temps: &Temperatures,
    sampler: Sampler,
    seed: u64,
    tol: f64,
) -> anyhow::Result<(GammaResult, Method, bool)> {
    let mut n = 1u64 << 12;
    loop {
        let m = Method::Sampling {
            sampler,
            samples: n,
            seed,
        };
        let r = cooling::gamma_tilde(rod, beta, temps, m)?;
        let met = r.gamma_tilde.relative_error() <= tol;
        if met || n >= MAX_SAMPLES {
            return Ok((r, m, met));
        }
        n *= 2;
    }
}

#[allow(clippy::too_many_arguments)]
fn json(
    a: &GammaArgs,
    beta: f64,
    t: &Temperatures,
    r: &GammaResult,
    method: Method,
    seconds: f64,
    zeta: Option<Estimate>,
    met: bool,
) -> serde_json::Value {
    let samples = match method {
        Method::Sampling { samples, .. } => Some(samples),
        Method::Quadrature { .. } => None,
    };
    serde_json::json!({
        "xi": a.xi, "beta": beta, "t_s": t.t_s, "t_r": t.t_r, "theta": t.theta,
        "t_mixture": t.mixture(beta),
        "alpha": a.alpha,
        "gamma_tilde": r.gamma_tilde.value, "gamma_tilde_err": r.gamma_tilde.error,
        "gamma_tilde_o": r.gamma_tilde_o.value, "gamma_tilde_o_err": r.gamma_tilde_o.error,
        "bracket_rr": r.bracket_rr.value, "bracket_rr_err": r.bracket_rr.error,
        "bracket_rs": r.bracket_rs.value, "bracket_rs_err": r.bracket_rs.error,
        "bracket_ss": r.bracket_ss,
        "d_rr": r.d_rr.value, "d_rr_err": r.d_rr.error,
        "d_rs": r.d_rs.value, "d_rs_err": r.d_rs.error,
        "zeta": zeta.map(|z| z.value), "zeta_err": zeta.map(|z| z.error),
        "method": method.name(), "samples_per_bracket": samples, "tolerance_met": met,
        "error_kind": match method { Method::Quadrature { .. } => "quadrature error estimate", Method::Sampling { .. } => "one standard error" },
        "seconds": seconds,
        "units": format!("{UNITS_STATEMENT}; zeta = -dlnT/dt in n d^2 sqrt(T/m)"),
        "version": env!("CARGO_PKG_VERSION"),
    })
}

#[allow(clippy::too_many_arguments)]
fn print_text(
    a: &GammaArgs,
    beta: f64,
    t: &Temperatures,
    r: &GammaResult,
    method: Method,
    seconds: f64,
    zeta: Option<Estimate>,
    met: bool,
) {
    println!(
        "haff gamma: ξ = {}, β = {}, T_S = {}, T_R = {}, θ = {} (mixture T = {})",
        a.xi,
        beta,
        t.t_s,
        t.t_r,
        t.theta,
        t.mixture(beta)
    );
    let w = |e: Estimate| with_error(e.value, e.error);
    println!("  Γ̃        = {} d^2   (Eq. 12)", w(r.gamma_tilde));
    println!(
        "  Γ̃_o      = {} d^2   (Eq. 15, equipartition)",
        w(r.gamma_tilde_o)
    );
    println!("  ⟨Φ_RR⟩    = {} d^2", w(r.bracket_rr));
    println!("  ⟨Φ_RS⟩    = {} d^2", w(r.bracket_rs));
    println!("  ⟨1⟩_SS    = {} d^2", with_error(r.bracket_ss, 0.0));
    println!("  D_RR      = {} d^2", w(r.d_rr));
    println!("  D_RS      = {} d^2", w(r.d_rs));
    if let (Some(z), Some(al)) = (zeta, a.alpha) {
        println!(
            "  ζ         = {} n d^2 sqrt(T/m)   (−d ln T/dt = (1−α²) Γ̃, α = {al})",
            w(z)
        );
    }
    let kind = match method {
        Method::Quadrature { .. } => "quadrature error estimates".to_string(),
        Method::Sampling { samples, .. } => {
            format!("one standard error, {samples} points per bracket")
        }
    };
    println!(
        "  method {}, errors are {kind}; {:.3} ms",
        method.name(),
        seconds * 1e3
    );
    if !met {
        println!("  note: the sampler stopped at its sample cap before reaching --tol");
    }
    println!("  units: {UNITS_STATEMENT}");
}
