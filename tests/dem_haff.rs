//! Pure spheres (β = 0) follow the hard-sphere Haff law of theory notes §5, `src/theory/notes/cooling.md` with the
//! Carnahan–Starling contact value χ(η) = (1 − η/2)/(1 − η)³ and no fitted parameter;
//! rescaled runs (several rescalings) and unrescaled runs of independent seeds, stopped
//! at the same temperature, agree within their statistical error.

use haff::dem::cpu::CpuSystem;
use haff::dem::init::initial_state;
use haff::dem::run::{DriverState, RunSetup, run};
use haff::dem::scene::Scene;
use rayon::prelude::*;

/// Seeds of the rescaled runs; the unrescaled runs use independent ones (`+ 100`), so
/// the two sets are independent gases and the comparison's tolerance is theirs.
const SEEDS: [u64; 8] = [11, 12, 13, 14, 15, 16, 17, 18];
/// Both sets stop at this temperature: the rescaled runs rescale at T = 1/2 and 1/4.
const T_STOP: f64 = 0.2;

/// Slope `a = 1/t₀` of `T^{-1/2} − 1 = t/t₀` (Haff: `T/T(0) = (1 + t/t₀)^{-2}`) by least
/// squares through the origin over all outputs.
fn haff_slope(rescale: bool, seed: u64, until_t: f64) -> (f64, u64) {
    let sc = Scene {
        n: 1500,
        beta: 0.0,
        alpha: 0.9,
        eta: 0.007,
        seed,
        rescale,
        until_temperature: Some(until_t),
        output_interval: Some(10.0),
        ..Scene::default()
    };
    let m = sc.model().unwrap();
    let st = initial_state(&sc, &m).unwrap();
    let mut sys = CpuSystem::new(&m, &st, sc.skin).unwrap();
    let setup = RunSetup {
        scene: &sc,
        model: &m,
        out: None,
        notes: vec![],
    };
    let s = run(&mut sys, &setup, DriverState::fresh(), &mut |_| true).unwrap();
    let rows = s.driver.rows_f64();
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for r in &rows {
        let (t, temp) = (r[0].unwrap(), r[2].unwrap());
        sxy += t * (temp.powf(-0.5) - 1.0);
        sxx += t * t;
    }
    (sxy / sxx, s.driver.rescales)
}

fn mean_se(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = x.iter().map(|a| (a - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (v / n).sqrt())
}

#[test]
fn spheres_follow_haff_law_and_rescaling_changes_nothing() {
    let alpha: f64 = 0.9;
    let eta: f64 = 0.007;
    let n = eta * 6.0 / std::f64::consts::PI;
    let chi = (1.0 - eta / 2.0) / (1.0 - eta).powi(3);
    // Γ̃_o of hard spheres (theory notes §5, `src/theory/notes/cooling.md`): 4π d²/(√π 3^{3/2}); 1/t₀ = (1 − α²)/2 n Γ̃ χ.
    let gamma = 4.0 * std::f64::consts::PI / (std::f64::consts::PI.sqrt() * 3f64.powf(1.5));
    let predicted = 0.5 * (1.0 - alpha * alpha) * n * gamma * chi;
    let resc_runs: Vec<(f64, u64)> = SEEDS
        .par_iter()
        .map(|&s| haff_slope(true, s, T_STOP))
        .collect();
    let unre_runs: Vec<(f64, u64)> = SEEDS
        .par_iter()
        .map(|&s| haff_slope(false, s + 100, T_STOP))
        .collect();
    assert!(
        resc_runs.iter().all(|r| r.1 >= 2),
        "rescalings: {resc_runs:?}"
    );
    assert!(unre_runs.iter().all(|r| r.1 == 0));
    let resc: Vec<f64> = resc_runs.iter().map(|r| r.0).collect();
    let unre: Vec<f64> = unre_runs.iter().map(|r| r.0).collect();
    let (mr, er) = mean_se(&resc);
    let (mu, eu) = mean_se(&unre);
    eprintln!(
        "Haff: predicted 1/t0 = {predicted:.5e}; rescaled {mr:.5e} ± {er:.1e}; unrescaled {mu:.5e} ± {eu:.1e}"
    );
    // The seed-to-seed scatter (8 independent gases of 1500 spheres, ~10⁴ collisions each
    // by T = 0.2) gives the standard error; it must be small enough for a 2 % test to
    // mean something (2 % ≥ 3 standard errors).
    assert!(
        er / mr < 0.02 / 3.0,
        "statistical error {:.2} % too large",
        100.0 * er / mr
    );
    // No fitted parameter: the cooling time scale agrees with Haff's law within 2 %.
    assert!(
        (mr / predicted - 1.0).abs() < 0.02,
        "1/t0 = {mr:e} vs predicted {predicted:e}"
    );
    // Rescaled (2 rescalings) and unrescaled, independent seeds, same final temperature:
    // same physics within 3 combined standard errors of independent runs.
    assert!(
        (mr - mu).abs() < 3.0 * (er * er + eu * eu).sqrt(),
        "rescaled {mr:e} ± {er:e} vs unrescaled {mu:e} ± {eu:e}"
    );
}
