//! Health checks of the run driver: a run stops with a clear message, keeping what it has
//! written, when an overlap exceeds its bound or a value turns non-finite.

use haff::dem::cpu::CpuSystem;
use haff::dem::init::initial_state;
use haff::dem::run::{DriverState, RunSetup, run};
use haff::dem::scene::Scene;

fn scene() -> Scene {
    Scene {
        n: 200,
        beta: 0.5,
        eta: 0.05,
        until_time: Some(50.0),
        output_interval: Some(0.5),
        ..Scene::default()
    }
}

#[test]
fn too_fast_a_collision_stops_the_run_and_keeps_the_files() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scene();
    let m = sc.model().unwrap();
    let mut st = initial_state(&sc, &m).unwrap();
    // Particle 0 flies at 60 √(T0/m) (15 × the design speed v*): its first contact
    // overlaps ~15 ε, beyond the bound of 3 ε. Momentum is not conserved, which is fine.
    st.vel[0] = [60.0, 0.0, 0.0];
    let mut sys = CpuSystem::new(&m, &st, sc.skin).unwrap();
    let setup = RunSetup {
        scene: &sc,
        model: &m,
        out: Some(dir.path()),
        notes: vec![],
    };
    let e = run(&mut sys, &setup, DriverState::fresh(), &mut |_| true)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("overlap") && e.contains("--overlap-tol") && !e.contains('\n'),
        "{e}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("run.json")).unwrap())
            .unwrap();
    assert!(
        json["status"]
            .as_str()
            .unwrap()
            .starts_with("stopped: an overlap")
    );
    let csv = std::fs::read_to_string(dir.path().join("timeseries.csv")).unwrap();
    assert!(
        csv.lines().filter(|l| !l.starts_with('#')).count() >= 2,
        "the t = 0 row is kept"
    );
}

#[test]
fn non_finite_values_stop_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scene();
    let m = sc.model().unwrap();
    let mut st = initial_state(&sc, &m).unwrap();
    st.vel[3] = [f64::NAN, 0.0, 0.0];
    let mut sys = CpuSystem::new(&m, &st, sc.skin).unwrap();
    let setup = RunSetup {
        scene: &sc,
        model: &m,
        out: Some(dir.path()),
        notes: vec![],
    };
    let e = run(&mut sys, &setup, DriverState::fresh(), &mut |_| true)
        .unwrap_err()
        .to_string();
    assert!(e.contains("not finite"), "{e}");
}
