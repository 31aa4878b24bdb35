//! Events per second of the event-driven engine (issue 8) for spheres (β = 0) and the
//! mixture (β = 0.5, ξ = 3), η = 0.007, α = 0.9, N ∈ {4096, 32768, 262144}. One iteration
//! = 2N events from the same equilibrated state (a clone, not timed). Criterion's
//! throughput is in events; the collisions among them are printed once per scene.

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use haff::dem::event::EventEngine;
use haff::dem::init::initial_state;
use haff::dem::scene::{EngineChoice, Scene};

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("event_engine_events");
    g.sample_size(10);
    let sizes: Vec<u64> = std::env::var("HAFF_BENCH_N")
        .ok()
        .map(|s| s.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or_else(|| vec![4096, 32768, 262144]);
    for &n in &sizes {
        for &beta in &[0.0, 0.5] {
            let sc = Scene {
                n,
                beta,
                xi: 3.0,
                alpha: 0.9,
                eta: 0.007,
                until_time: Some(1.0),
                engine: EngineChoice::Event,
                ..Scene::default()
            };
            let m = sc.model().unwrap();
            let st = initial_state(&sc, &m).unwrap();
            let mut e = EventEngine::new(&m.particles(), &st).unwrap();
            // equilibrate: 2 events per particle
            e.run_until(f64::INFINITY, 2 * n);
            let per = 2 * n;
            let mut probe = e.clone();
            let (c0, t0) = (probe.stats().collisions, std::time::Instant::now());
            probe.run_until(f64::INFINITY, per);
            eprintln!(
                "N={n} beta={beta}: {} collisions in {per} events ({:.3} s once)",
                probe.stats().collisions - c0,
                t0.elapsed().as_secs_f64()
            );
            g.throughput(Throughput::Elements(per));
            g.bench_function(format!("N{n}_beta{beta}"), |b| {
                b.iter_batched(
                    || e.clone(),
                    |mut s| s.run_until(f64::INFINITY, per),
                    BatchSize::LargeInput,
                )
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
