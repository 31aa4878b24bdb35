use haff::dem::cpu::CpuSystem;
use haff::dem::init::initial_state;
use haff::dem::scene::Scene;
#[test]
#[ignore]
fn probe() {
    for &beta in &[0.0, 0.5] {
        for &skin in &[0.3, 0.6, 1.0, 1.5] {
            let sc = Scene { n: 4096, beta, xi: 3.0, eta: 0.007, until_time: Some(1.0), skin, ..Scene::default() };
            let m = sc.model().unwrap();
            let st = initial_state(&sc, &m).unwrap();
            let mut sys = CpuSystem::new(&m, &st, skin).unwrap();
            sys.step(2000);
            let s0 = sys.stats();
            let t = std::time::Instant::now();
            let n = 20000;
            sys.step(n);
            let el = t.elapsed().as_secs_f64();
            let s1 = sys.stats();
            eprintln!("beta {beta} skin {skin}: {:.2} us/step, {:.3e} particle-steps/s, epochs {}, active frac {:.4}, build {:.2} s, activate {:.2} s of {el:.2}", el / n as f64 * 1e6, 4096.0 * n as f64 / el, s1.epochs - s0.epochs, (s1.active_particle_steps - s0.active_particle_steps) as f64 / (n as f64 * 4096.0), s1.build_seconds - s0.build_seconds, s1.activate_seconds - s0.activate_seconds);
        }
    }
}
