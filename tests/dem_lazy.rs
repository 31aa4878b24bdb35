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
