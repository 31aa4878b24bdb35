//! Particle-steps per second of the CPU backend for N ∈ {4096, 32768}, β ∈ {0, 0.5, 1},
//! ξ = 3, η = 0.007, α = 0.9 (default stiffness and step). One iteration = 2000 steps from an
//! equilibrated start (the same start every iteration); criterion's throughput is in
//! particle-steps, counting the dormant particles (see `dem::cpu`).

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use haff::dem::cpu::CpuSystem;
use haff::dem::init::initial_state;
use haff::dem::scene::Scene;

const STEPS: u64 = 2000;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("dem_cpu_particle_steps");
    g.sample_size(10);
    for &n in &[4096u64, 32768] {
        for &beta in &[0.0, 0.5, 1.0] {
            let sc = Scene {
                n,
                beta,
                xi: 3.0,
                alpha: 0.9,
                eta: 0.007,
                until_time: Some(1.0),
                ..Scene::default()
            };
            let m = sc.model().unwrap();
            let st = initial_state(&sc, &m).unwrap();
            let mut sys = CpuSystem::new(&m, &st, sc.skin).unwrap();
            sys.step(STEPS);
            g.throughput(Throughput::Elements(n * STEPS));
            // every iteration starts from the same equilibrated state (a clone, not timed), so
            // the gas does not cool down over the measurement
            g.bench_function(format!("N{n}_beta{beta}"), |b| {
                b.iter_batched(|| sys.clone(), |mut s| s.step(STEPS), BatchSize::LargeInput)
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
