//! The lazy free flight of the CPU backend (`src/dem/cpu/schedule.rs`) against its own
//! assumptions and against stepping every particle:
//! - the run-time check of the schedule counts no missed contact start in a healthy gas,
//!   and fires (and stops the run with a one-line message) when the schedule's speed
//!   bound is deliberately violated through the test hook;
//! - statistically, the lazy scheme gives the cooling history of stepping every particle.

use haff::dem::cpu::CpuSystem;
use haff::dem::init::initial_state;
use haff::dem::run::{DriverState, RunSetup, run};
use haff::dem::scene::Scene;

fn scene(n: u64, eta: f64, seed: u64) -> Scene {
    Scene {
        n,
        beta: 0.5,
        xi: 3.0,
        alpha: 0.9,
        eta,
        seed,
        until_time: Some(20.0),
        output_interval: Some(1.0),
        ..Scene::default()
    }
}

/// A healthy mixture at η = 0.1 (many contacts) runs 20 000 steps with no missed contact;
/// the same gas with the schedule told that every particle is 20 times slower than it is
/// misses contacts, and the check counts them.
#[test]
fn the_schedule_check_is_silent_when_healthy_and_fires_when_its_bound_is_violated() {
    let sc = scene(400, 0.1, 3);
    let m = sc.model().unwrap();
    let st = initial_state(&sc, &m).unwrap();
    let mut ok = CpuSystem::new(&m, &st, sc.skin).unwrap();
    ok.step(20_000);
    assert!(ok.collisions() > 100, "collisions: {}", ok.collisions());
    assert_eq!(
        ok.schedule_misses(),
        0,
        "first: {:?}",
        ok.first_schedule_miss()
    );
    let mut bad = CpuSystem::new(&m, &st, sc.skin).unwrap();
    bad.understate_speeds_for_test(0.05);
    bad.step(20_000);
    assert!(
        bad.schedule_misses() > 0,
        "the violated bound went unnoticed"
    );
    let (i, j) = bad.first_schedule_miss().unwrap();
    assert!(i < j && (j as usize) < st.len());
}

/// Through the run driver the first missed contact stops the run with a one-line error
/// and run.json reports the count.
#[test]
fn a_missed_contact_stops_the_run_and_is_reported_in_run_json() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scene(400, 0.1, 3);
    let m = sc.model().unwrap();
    let st = initial_state(&sc, &m).unwrap();
    let setup = RunSetup {
        scene: &sc,
        model: &m,
        out: Some(dir.path()),
        notes: vec![],
    };
    let mut bad = CpuSystem::new(&m, &st, sc.skin).unwrap();
    bad.understate_speeds_for_test(0.05);
    let e = run(&mut bad, &setup, DriverState::fresh(), &mut |_| true)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("lazy free-flight schedule missed") && !e.contains('\n'),
        "{e}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("run.json")).unwrap())
            .unwrap();
    assert!(
        json["status"]
            .as_str()
            .unwrap()
            .starts_with("stopped: the lazy")
    );
    let m_json = json["health"]["lazy_schedule_check"]["missed_contact_starts"]
        .as_u64()
        .unwrap();
    assert!(m_json > 0 && m_json == bad.schedule_misses());
    // the healthy run reports 0
    let dir2 = tempfile::tempdir().unwrap();
    let setup2 = RunSetup {
        out: Some(dir2.path()),
        ..setup
    };
    let mut ok = CpuSystem::new(&m, &st, sc.skin).unwrap();
    run(&mut ok, &setup2, DriverState::fresh(), &mut |_| true).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir2.path().join("run.json")).unwrap())
            .unwrap();
    assert_eq!(
        json["health"]["lazy_schedule_check"]["missed_contact_starts"].as_u64(),
        Some(0)
    );
}

/// Per run: energy per particle at four times, collisions, and the translational
/// temperature ratio θ = T_R/T_S averaged over the second half (the plateau).
fn history(sc: &Scene, every: bool) -> ([f64; 4], f64, f64) {
    let m = sc.model().unwrap();
    let st = initial_state(sc, &m).unwrap();
    let mut sys = CpuSystem::new(&m, &st, sc.skin).unwrap();
    sys.step_every_particle(every);
    let (ns, nr) = (sc.n_spheres() as f64, sc.n_rods() as f64);
    let mut e = [0.0; 4];
    let (mut theta, mut k_theta) = (0.0, 0.0);
    for block in 0..20 {
        sys.step(5_000);
        let s = sys.sums();
        if block % 5 == 4 {
            e[block / 5] = (s.sphere_mv2 + s.rod_mv2 + s.rod_iw2) / (ns + nr);
        }
        if block >= 10 {
            theta += (s.rod_mv2 / nr) / (s.sphere_mv2 / ns);
            k_theta += 1.0;
        }
    }
    assert_eq!(sys.schedule_misses(), 0);
    (e, sys.collisions() as f64, theta / k_theta)
}

fn mean_se(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = x.iter().map(|a| (a - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (v / n).sqrt())
}

/// The lazy free flight against stepping every particle (same contact law, same Verlet
/// step), 10⁵ steps, 8 seeds of a mixture (β = 0.5, ξ = 3) of `n` particles at `eta`: the
/// energy at four times, the collision count and the θ plateau agree within 3 combined
/// standard errors of the seed-to-seed spread (the pairs share their initial state, so
/// this tolerance for independent runs is conservative; a systematic error of the lazy
/// scheme larger than the spread of 8 gases fails it).
fn lazy_against_every_particle(eta: f64, n: u64, min_collisions: f64) {
    use rayon::prelude::*;
    let runs: Vec<_> = (0..8u64)
        .into_par_iter()
        .map(|seed| {
            let sc = scene(n, eta, 100 + seed);
            (history(&sc, false), history(&sc, true))
        })
        .collect();
    let mut report = Vec::new();
    let mut compare = |name: String, f: &dyn Fn(&([f64; 4], f64, f64)) -> f64| {
        let lazy: Vec<f64> = runs.iter().map(|r| f(&r.0)).collect();
        let every: Vec<f64> = runs.iter().map(|r| f(&r.1)).collect();
        let (ml, sl) = mean_se(&lazy);
        let (me, se) = mean_se(&every);
        report.push(format!(
            "{name}: lazy {ml:.5e} ± {sl:.1e}, every {me:.5e} ± {se:.1e}"
        ));
        assert!(
            (ml - me).abs() <= 3.0 * (sl * sl + se * se).sqrt(),
            "eta = {eta}, {name}: lazy {ml:e} ± {sl:e} vs every particle {me:e} ± {se:e}"
        );
    };
    for k in 0..4 {
        compare(format!("E/N at step {}", 25_000 * (k + 1)), &|r| r.0[k]);
    }
    compare("collisions".into(), &|r| r.1);
    compare("theta plateau".into(), &|r| r.2);
    let coll = runs.iter().map(|r| r.0.1).sum::<f64>() / 8.0;
    assert!(
        coll > min_collisions,
        "eta = {eta}: only {coll} collisions per run"
    );
    eprintln!("eta = {eta}, N = {n}: {}", report.join("; "));
}

/// CI size (~30 s): N = 300 at η = 0.007 (~40 collisions per run), N = 150 at η = 0.1
/// (~350).
#[test]
fn lazy_free_flight_equals_stepping_every_particle_statistically() {
    lazy_against_every_particle(0.007, 300, 30.0);
    lazy_against_every_particle(0.1, 150, 200.0);
}

/// Larger gases (several minutes on 2 cores: stepping every particle of a dilute gas is
/// what the lazy scheme exists to avoid); run with `cargo test --release --test dem_lazy
/// -- --ignored`.
#[test]
#[ignore = "several minutes: the CI-size variant above covers the same comparison"]
fn lazy_free_flight_equals_stepping_every_particle_large() {
    lazy_against_every_particle(0.007, 1000, 100.0);
    lazy_against_every_particle(0.1, 600, 1000.0);
}
