//! Gas-level properties of the CPU backend: bitwise determinism across thread counts,
//! bitwise resume from a checkpoint, energy conservation of an elastic gas, relaxation to
//! equipartition (theory notes §2, `src/theory/notes/conventions.md`).

use haff::dem::cpu::CpuSystem;
use haff::dem::init::initial_state;
use haff::dem::run::{DriverState, Event, RunSetup, load_checkpoint, run};
use haff::dem::scene::Scene;
use haff::dem::state::State;

fn scene(n: u64, beta: f64, alpha: f64, eta: f64) -> Scene {
    Scene {
        n,
        beta,
        xi: 3.0,
        alpha,
        eta,
        seed: 5,
        until_time: Some(1.0),
        ..Scene::default()
    }
}

fn bits(s: &State) -> Vec<u64> {
    let mut v = Vec::new();
    for a in s.pos.iter().chain(&s.vel).chain(&s.axis).chain(&s.omega) {
        v.extend(a.iter().map(|x| x.to_bits()));
    }
    v
}

#[test]
fn same_seed_same_numbers_with_one_and_two_threads() {
    // A dense mixture (η = 0.1, many simultaneous contacts), with every loop forced onto
    // the parallel code paths (list build, force gather, kicks; the sums always are).
    let sc = scene(3000, 0.5, 0.9, 0.1);
    let m = sc.model().unwrap();
    let st = initial_state(&sc, &m).unwrap();
    let go = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut sys = CpuSystem::new(&m, &st, sc.skin).unwrap();
            sys.parallel_everywhere();
            sys.step(3000);
            (
                bits(&sys.state()),
                sys.sums(),
                sys.collisions(),
                sys.stats(),
            )
        })
    };
    let (a, sa, ca, ta) = go(1);
    let (b, sb, cb, _) = go(2);
    assert!(ta.active_particle_steps > 0);
    assert_eq!(ca, cb);
    assert!(a == b, "states differ between 1 and 2 threads");
    assert_eq!(format!("{sa:?}"), format!("{sb:?}"));
}

#[test]
fn resumed_run_is_bitwise_identical() {
    let dir = tempfile::tempdir().unwrap();
    let sc = Scene {
        until_time: Some(8.0),
        outputs_per_decade: 5,
        first_output: 0.5,
        ..scene(256, 0.5, 0.8, 0.05)
    };
    let m = sc.model().unwrap();
    let st0 = initial_state(&sc, &m).unwrap();
    // uninterrupted
    let full = dir.path().join("full");
    let mut sys = CpuSystem::new(&m, &st0, sc.skin).unwrap();
    let setup = RunSetup {
        scene: &sc,
        model: &m,
        out: Some(&full),
        notes: vec![],
    };
    run(&mut sys, &setup, DriverState::fresh(), &mut |_| true).unwrap();
    // interrupted after 20 progress events (100 000 of ~200 000 steps), then resumed
    let part = dir.path().join("part");
    let mut sys = CpuSystem::new(&m, &st0, sc.skin).unwrap();
    let setup2 = RunSetup {
        scene: &sc,
        model: &m,
        out: Some(&part),
        notes: vec![],
    };
    let mut k = 0;
    let e = run(&mut sys, &setup2, DriverState::fresh(), &mut |ev| {
        if matches!(ev, Event::Progress { .. }) {
            k += 1;
        }
        k < 20
    });
    assert!(e.unwrap_err().to_string().contains("--resume"));
    let ck = load_checkpoint(&part).unwrap();
    assert!(
        ck.driver.steps > 0 && ck.driver.time() < 8.0,
        "checkpoint at t = {}",
        ck.driver.time()
    );
    let mut sys = CpuSystem::from_checkpoint(&m, ck.cpu.as_ref().unwrap(), sc.skin).unwrap();
    run(&mut sys, &setup2, ck.driver, &mut |_| true).unwrap();
    let a = std::fs::read(full.join("timeseries.csv")).unwrap();
    let b = std::fs::read(part.join("timeseries.csv")).unwrap();
    if a != b {
        let (a, b) = (String::from_utf8_lossy(&a), String::from_utf8_lossy(&b));
        for (x, y) in a.lines().zip(b.lines()) {
            if x != y {
                eprintln!("full: {x}\npart: {y}");
            }
        }
        panic!("time series differ after resume");
    }
    let ca = load_checkpoint(&full).unwrap();
    let cb = load_checkpoint(&part).unwrap();
    assert!(
        ca.cpu == cb.cpu && ca.driver == cb.driver,
        "final states differ after resume"
    );
}

/// Kinetic energy (simulated units, twice the energy) when no contact is open.
fn free_energy(sys: &mut CpuSystem, max_tries: usize) -> f64 {
    for _ in 0..max_tries {
        let s = sys.sums();
        if s.contacts == 0 {
            return s.sphere_mv2 + s.rod_mv2 + s.rod_iw2;
        }
        sys.step(10);
    }
    panic!("no contact-free moment found");
}

#[test]
fn elastic_mixture_conserves_energy() {
    // α = 1, no dashpot; the kinetic energy equals the total energy whenever no contact is
    // open. Velocity Verlet's energy error per contact is O((Δt/t_c)²) of the contact's
    // energy ≈ 4e-4 · (μ v²/2) at 50 steps/contact and averages out over the contact; over
    // ~600 contacts in N = 128 particles (η = 0.1) the drift is a random walk of such
    // terms, ~√600 · 4e-4 · (1/128) ≈ 8e-5 at worst for head-on contacts and far less
    // typically (measured 1e-5 to 2e-5), below the required 1e-4.
    let sc = Scene {
        ..scene(128, 0.5, 1.0, 0.1)
    };
    let m = sc.model().unwrap();
    let st = initial_state(&sc, &m).unwrap();
    let mut sys = CpuSystem::new(&m, &st, sc.skin).unwrap();
    let e0 = free_energy(&mut sys, 1000);
    sys.step(200_000);
    let e1 = free_energy(&mut sys, 1000);
    assert!(
        sys.collisions() > 300,
        "too few collisions to test anything: {}",
        sys.collisions()
    );
    let rel = (e1 - e0).abs() / e0;
    eprintln!(
        "elastic: {} collisions, relative energy change {rel:.2e}",
        sys.collisions()
    );
    assert!(rel < 1e-4, "relative energy change {rel:e}");
}

/// Block-average a ratio time series: mean and standard error from `nb` block means.
fn block_mean(x: &[f64], nb: usize) -> (f64, f64) {
    let len = x.len() / nb;
    let means: Vec<f64> = (0..nb)
        .map(|b| x[b * len..(b + 1) * len].iter().sum::<f64>() / len as f64)
        .collect();
    let m = means.iter().sum::<f64>() / nb as f64;
    let var = means.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (nb as f64 - 1.0);
    (m, (var / nb as f64).sqrt())
}

fn equipartition(beta: f64) {
    // Elastic gas started far from equipartition: rotation ×2 in amplitude (θ/T_R = 8/3),
    // spheres ×0.5 (T_S/T_R = 1/4). Denser (η = 0.1) and softer (ε = 0.03, 20 steps per
    // contact: the equilibrium ratios do not depend on the stiffness) so it relaxes fast.
    let sc = Scene {
        overlap_tol: 0.03,
        steps_per_contact: 20.0,
        seed: 3,
        ..scene(400, beta, 1.0, 0.1)
    };
    let m = sc.model().unwrap();
    let mut st = initial_state(&sc, &m).unwrap();
    for w in &mut st.omega {
        for x in w.iter_mut() {
            *x *= 2.0;
        }
    }
    for v in &mut st.vel[..st.n_spheres] {
        for x in v.iter_mut() {
            *x *= 0.5;
        }
    }
    let (ns, nr) = (st.n_spheres, st.n_rods());
    let mut sys = CpuSystem::new(&m, &st, sc.skin).unwrap();
    // relax (≈ 30 collisions per particle), then sample
    let mut r_theta = Vec::new();
    let mut r_ts = Vec::new();
    let relax = 400;
    for k in 0..1200 {
        sys.step(500);
        if k >= relax {
            let s = sys.sums();
            let t_r = s.rod_mv2 / nr as f64;
            r_theta.push(s.rod_iw2 / nr as f64 / t_r);
            if ns > 0 {
                r_ts.push(t_r / (s.sphere_mv2 / ns as f64));
            }
        }
    }
    // 8 blocks of 100 samples; the block means are independent when a block spans many
    // collision times (each block ≈ 10 collisions per particle). Accept within 4 standard
    // errors (t-distribution with 7 degrees of freedom: p ≈ 0.005).
    let (m1, e1) = block_mean(&r_theta, 8);
    eprintln!(
        "beta {beta}: theta/T_R = {m1:.4} ± {e1:.4}, collisions {}",
        sys.collisions()
    );
    assert!(e1 < 0.05, "statistical error too large to test: {e1}");
    assert!(
        (m1 - 2.0 / 3.0).abs() < 4.0 * e1,
        "theta/T_R = {m1} ± {e1}, want 2/3"
    );
    if ns > 0 {
        let (m2, e2) = block_mean(&r_ts, 8);
        eprintln!("beta {beta}: T_R/T_S = {m2:.4} ± {e2:.4}");
        assert!(e2 < 0.05);
        assert!((m2 - 1.0).abs() < 4.0 * e2, "T_R/T_S = {m2} ± {e2}, want 1");
    }
}

#[test]
fn elastic_rod_gas_relaxes_to_equipartition() {
    equipartition(1.0);
}

#[test]
fn elastic_mixture_relaxes_to_equipartition() {
    equipartition(0.5);
}
