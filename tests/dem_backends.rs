//! The CPU backend (f64, rayon) and the GPU backend (f32, wgpu — Mesa's lavapipe in CI)
//! run the same model contract: from the same initial state, through the same `Backend`
//! seam the run driver uses, their observables agree within the f32 budget; and the CPU
//! backend agrees with the independent all-pairs f64 reference of the GPU tests to f64
//! round-off. Fails (never skips) without a Vulkan adapter.

mod gpu_support;

use gpu_support::{RefSim, box_side, f32_kinetic_budget, gas, kinetic, model};
use haff::dem::backend::Backend;
use haff::dem::cpu::CpuSystem;
use haff::dem::gpu::GpuSystem;
use haff::dem::state::{Damping, Model, State};

fn scene(n: usize, beta: f64, seed: u64, damping: Damping) -> (Model, State) {
    let m = model(3.0, 0.9, box_side(n, 0.2), damping);
    let st = gas(n, beta, &m, seed, 0.0);
    (m, st)
}

fn both(m: &Model, st: &State) -> (Box<dyn Backend>, Box<dyn Backend>) {
    let cpu = CpuSystem::new(m, st, 1.0).expect("cpu backend");
    let gpu = GpuSystem::new(m, st)
        .expect("the GPU backend needs a Vulkan adapter (mesa-vulkan-drivers in CI)");
    (Box::new(cpu), Box::new(gpu))
}

#[test]
fn cpu_and_gpu_backends_agree_within_the_f32_budget() {
    for (beta, damping, seed) in [
        (0.5, Damping::ContactMass, 3),
        (0.0, Damping::ContactMass, 4),
        (1.0, Damping::ReducedMass, 5),
    ] {
        let n_steps = 1200u64;
        let (m, st) = scene(300, beta, seed, damping);
        let (mut cpu, mut gpu) = both(&m, &st);
        assert_eq!(gpu.name(), "gpu");
        cpu.step(n_steps).unwrap();
        gpu.step(n_steps).unwrap();
        let (c, g) = (cpu.sums().unwrap(), gpu.sums().unwrap());
        let (cc, gc) = (cpu.collisions().unwrap(), gpu.collisions().unwrap());
        let (cp, gp) = (
            cpu.take_peak_overlap().unwrap(),
            gpu.take_peak_overlap().unwrap(),
        );
        println!("beta {beta}: collisions cpu {cc} gpu {gc}, peak overlap cpu {cp} gpu {gp}");
        // Both backends count contacts that begin and track the largest overlap at every
        // step. The trajectories agree to the f32 budget, so the counts can differ only
        // through a contact that grazes within that position error (≲ 10⁻⁶ d) on one
        // backend and misses on the other; none does in these seeded scenes. The peaks
        // differ by the f32 round-off of an overlap, ≤ 32 ε₃₂ times the contact distance.
        assert!(cc > 5, "β {beta}: too few collisions ({cc}) to compare");
        assert_eq!(cc, gc, "β {beta}: collisions cpu {cc} gpu {gc}");
        let c_max = haff::dem::gpu::max_contact_distance(&m, st.n_spheres, st.n_rods());
        assert!(
            (cp - gp).abs() <= 32.0 * gpu_support::EPS32 * c_max,
            "β {beta}: peak overlap cpu {cp} gpu {gp}"
        );
        // the budget's contact-steps and largest speed come from the f64 reference run
        let mut r = RefSim::new(m, st.clone());
        r.step(n_steps as usize);
        assert!(
            r.contact_steps > 500,
            "too few contacts ({}) for the comparison to mean anything",
            r.contact_steps
        );
        let (ks0, kr0, kw0) = kinetic(&m, &st);
        let lever = m.rod_half_length / m.rod_inertia.sqrt();
        let budget = |lev: f64, init: f64| {
            f32_kinetic_budget(
                &m,
                r.contact_steps,
                r.max_speed,
                n_steps as usize,
                lev,
                init,
            )
        };
        let (b_s, b_r, b_w) = (budget(1.0, ks0), budget(1.0, kr0), budget(lever, kw0));
        assert!(
            (c.sphere_mv2 - g.sphere_mv2).abs() <= b_s,
            "β {beta}: Σv² spheres cpu {} gpu {} budget {b_s:e}",
            c.sphere_mv2,
            g.sphere_mv2
        );
        assert!(
            (c.rod_mv2 - g.rod_mv2).abs() <= b_r,
            "β {beta}: Σv² rods cpu {} gpu {} budget {b_r:e}",
            c.rod_mv2,
            g.rod_mv2
        );
        assert!(
            (c.rod_iw2 - g.rod_iw2).abs() <= b_w,
            "β {beta}: ΣIω² cpu {} gpu {} budget {b_w:e}",
            c.rod_iw2,
            g.rod_iw2
        );
        // The run dissipates far more than the budget, so the comparison tests the dashpot.
        let lost = ks0 + kr0 + kw0 - (c.sphere_mv2 + c.rod_mv2 + c.rod_iw2);
        assert!(
            lost > 20.0 * (b_s + b_r + b_w),
            "β {beta}: dissipated {lost} not resolved"
        );

        // CPU backend against the independent f64 reference: same contract, both f64.
        // Over ≲ 0.2 collisions per particle trajectories do not diverge; the difference is
        // round-off growth, bounded by the f32 budget scaled to f64 (ε₆₄/ε₃₂ = 2⁻²⁹).
        let (ks, kr, kw) = kinetic(&m, &r.state);
        let scale = 2f64.powi(-29);
        for (a, b, bud) in [
            (c.sphere_mv2, ks, b_s),
            (c.rod_mv2, kr, b_r),
            (c.rod_iw2, kw, b_w),
        ] {
            assert!(
                (a - b).abs() <= bud * scale + 1e-12 * b.abs(),
                "β {beta}: cpu {a} vs f64 reference {b}"
            );
        }
    }
}

#[test]
fn rescaling_acts_the_same_on_both_backends() {
    let (m, st) = scene(200, 0.5, 9, Damping::ContactMass);
    let (mut cpu, mut gpu) = both(&m, &st);
    let (c0, g0) = (cpu.sums().unwrap(), gpu.sums().unwrap());
    cpu.rescale(1.7).unwrap();
    gpu.rescale(1.7).unwrap();
    let (c, g) = (cpu.sums().unwrap(), gpu.sums().unwrap());
    // one correctly rounded f32 multiply per component: relative 2 ε₃₂ on v², plus the
    // f32 rounding of the initial state
    let eps = f32::EPSILON as f64;
    for (a0, a, b0, b) in [
        (c0.sphere_mv2, c.sphere_mv2, g0.sphere_mv2, g.sphere_mv2),
        (c0.rod_iw2, c.rod_iw2, g0.rod_iw2, g.rod_iw2),
    ] {
        assert!((a / a0 - 1.7 * 1.7).abs() < 1e-12);
        assert!((b / b0 - 1.7 * 1.7).abs() < 8.0 * eps);
        assert!((a - b).abs() < 8.0 * eps * a);
    }
}

#[test]
fn haff_dem_runs_on_the_gpu_backend() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("g");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_haff"))
        .args([
            "dem",
            "--n",
            "128",
            "--beta",
            "0.5",
            "--eta",
            "0.05",
            "--until-time",
            "0.3",
            "--backend",
            "gpu",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(json["backend"], "gpu");
    assert!(json["status"].as_str().unwrap().starts_with("finished"));
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let last: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .take(6)
        .map(|x| x.parse().unwrap())
        .collect();
    // started at T(0) = 1 and cooled (α = 0.9), still finite
    assert!(last[2] > 0.0 && last[2] < 1.0, "{last:?}");
}
