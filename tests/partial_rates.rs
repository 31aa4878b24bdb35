//! Partial-temperature rates (theory notes §8, `src/theory/notes/partial_rates.md`) against what is known independently: the
//! total cooling of Eq. (12), the elastic limit, a brute-force Monte Carlo over velocities
//! and contact geometries with the actual collision rule, a second evaluator, and the
//! same numbers for any thread count.

mod support;

use haff::geometry::Rod;
use haff::geometry::excluded::{RrSurface, RsSurface, orthonormal_pair};
use haff::theory::partial::{self, NodeSet, PartialRates};
use haff::theory::sampling::Sampler;
use haff::theory::{Method, Temperatures, cooling};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::PI;

const Q: Method = Method::Quadrature { rel_tol: 1e-12 };
use support::{Mean, normal};

/// The six numbers of a [`PartialRates`] (the contributions that can be nonzero):
/// `[S.ss, S.rs, R.rs, R.rr, θ.rs, θ.rr]`, values and errors.
fn parts(r: &PartialRates) -> [(f64, f64); 6] {
    [
        r.t_s.ss, r.t_s.rs, r.t_r.rs, r.t_r.rr, r.theta.rs, r.theta.rr,
    ]
    .map(|e| (e.value, e.error))
}

fn random_state(rng: &mut Xoshiro256PlusPlus) -> (f64, f64, f64, Temperatures) {
    let xi = 1.0 + 9.0 * rng.random::<f64>().powi(2);
    let beta = rng.random::<f64>();
    let alpha = rng.random::<f64>();
    let lu = |rng: &mut Xoshiro256PlusPlus| 10f64.powf(2.0 * rng.random::<f64>() - 1.0); // log-uniform in [0.1, 10]
    (
        xi,
        beta,
        alpha,
        Temperatures {
            t_s: lu(rng),
            t_r: lu(rng),
            theta: lu(rng),
        },
    )
}

#[test]
fn weighted_sum_of_partial_rates_is_the_cooling_of_eq12() {
    // (1−β) dT_S/dt + β dT_R/dt + β dθ/dt = −(1−α²) Γ̃ (units n d² √(T/m) T, theory notes §8, `src/theory/notes/partial_rates.md`).
    // On one node set both sides are sums over the same nodes of expressions that are equal
    // point by point (Σ_d P_d = loss), so they agree to round-off: ~√N ε of the gross terms
    // (N ≈ 3000 nodes, gross/|value| ≤ (1+α)²/(1−α²) ≈ 10 here) — 1e-12 relative.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    for _ in 0..20 {
        let (xi, beta, alpha, t) = random_state(&mut rng);
        let alpha = alpha.min(0.95); // keep the loss (1−α²) ≥ 0.1 of the gross terms
        let rod = Rod::new(xi).unwrap();
        let nodes = NodeSet::new(&rod, partial::DEFAULT_NODES);
        let rates = nodes.partial_rates(beta, alpha, &t).unwrap();
        let [w_rr, w_rs, w_ss] = cooling::bracket_weights(beta, &t);
        let gamma = w_rr * nodes.bracket_rr(cooling::phi_rr(&rod, &t)).value
            + w_rs * nodes.bracket_rs(cooling::phi_rs(&rod, &t)).value
            + w_ss * haff::theory::brackets::ss();
        let expect = -(1.0 - alpha * alpha) * gamma;
        let got = rates.mixture(beta);
        assert!(
            (got - expect).abs() <= 1e-12 * expect.abs(),
            "ξ {xi} β {beta} α {alpha} {t:?}: {got} vs {expect}"
        );
        // and with the reference quadrature on both sides (independent rules, each within
        // its own error estimate)
        let rq = partial::partial_rates(&rod, beta, alpha, &t, Q).unwrap();
        let gq = cooling::gamma_tilde(&rod, beta, &t, Q).unwrap().gamma_tilde;
        let err =
            (1.0 - beta) * rq.t_s.total.error + beta * (rq.t_r.total.error + rq.theta.total.error);
        let diff = rq.mixture(beta) + (1.0 - alpha * alpha) * gq.value;
        assert!(
            diff.abs() <= err + (1.0 - alpha * alpha) * gq.error + 1e-13 * expect.abs(),
            "{diff} vs {err}"
        );
    }
}

#[test]
fn elastic_rates_vanish_at_equipartition_and_only_there() {
    // α = 1, T_S = T_R = 3θ/2: every P_d vanishes point by point (theory notes §8, `src/theory/notes/partial_rates.md`), so each
    // contribution is zero up to the round-off of its gross terms (√N ε ≈ 1e-14 relative).
    for xi in [1.0, 1.01, 1.5, 3.0, 20.0] {
        let rod = Rod::new(xi).unwrap();
        let nodes = NodeSet::new(&rod, partial::DEFAULT_NODES);
        for scale in [0.01, 1.0, 37.0] {
            let t = Temperatures {
                t_s: scale,
                t_r: scale,
                theta: 2.0 * scale / 3.0,
            };
            for beta in [0.0, 0.3, 1.0] {
                let r = nodes.partial_rates(beta, 1.0, &t).unwrap();
                let (raw, gross) = nodes.raw_rates(beta, 1.0, &t);
                for i in 0..3 {
                    assert!(
                        raw[i].abs() <= 1e-14 * gross[i],
                        "ξ {xi} β {beta}: {raw:?} vs {gross:?}"
                    );
                }
                for (v, _) in parts(&r) {
                    assert!(v.abs() < 1e-13, "ξ {xi} β {beta}: {r:?}");
                }
            }
        }
        // away from equipartition the hotter degrees of freedom lose energy to the colder:
        // T_S hot, T_R cold (β = 0.5); θ hot relative to T_R (ξ > 1 only: at ξ = 1 it is decoupled)
        let t = Temperatures {
            t_s: 2.0,
            t_r: 0.5,
            theta: 1.5,
        };
        let r = nodes.partial_rates(0.5, 1.0, &t).unwrap();
        assert!(
            r.t_s.total.value < -1e-3 && r.t_r.total.value > 1e-3,
            "{r:?}"
        );
        if xi > 1.0 {
            assert!(r.theta.total.value < 0.0, "{r:?}");
        } else {
            assert!(
                r.theta.total.value.abs() < 1e-14,
                "ξ = 1: rotation decoupled {r:?}"
            );
        }
        // elastic: the mixture energy is conserved exactly (to round-off)
        assert!(r.mixture(0.5).abs() < 1e-13, "{}", r.mixture(0.5));
    }
}

#[test]
fn node_set_agrees_with_quadrature_and_sampling() {
    // The Gauss–Legendre node set against the nested double-exponential reference, within
    // the sum of both error estimates plus 1e-13 of the gross gain and loss terms (the
    // round-off floor of both rules, see theory::reference::ROUNDOFF; the reference sets its
    // tolerance from the integrand's end points, which for a gain−loss integrand can be far
    // below the gross terms), over shapes and temperatures. For θ/T_R ≤ 10
    // the node set must moreover be converged to round-off (DEFAULT_NODES' claim): within
    // 1e-14 of the gross terms of the 128-point rule (measured: ≤ 3e-15, ξ up to 1e3);
    // at θ/T_R = 1e3 the root of s² = 0 comes within ~√(T_R/θ) of X = 0, the rule converges
    // slowly, and only its (conservative) estimate is asserted.
    let states = [
        (
            Temperatures {
                t_s: 1.0,
                t_r: 1.0,
                theta: 2.0 / 3.0,
            },
            true,
        ),
        (
            Temperatures {
                t_s: 0.2,
                t_r: 3.0,
                theta: 0.1,
            },
            true,
        ),
        (
            Temperatures {
                t_s: 1.0,
                t_r: 0.5,
                theta: 5.0,
            },
            true,
        ),
        (
            Temperatures {
                t_s: 5.0,
                t_r: 0.3,
                theta: 300.0,
            },
            false,
        ),
        (
            Temperatures {
                t_s: 1.0,
                t_r: 0.01,
                theta: 10.0,
            },
            false,
        ),
    ];
    for xi in [1.0 + 1e-6, 1.1, 1.5, 2.5, 6.0, 30.0] {
        let rod = Rod::new(xi).unwrap();
        let nodes = NodeSet::new(&rod, partial::DEFAULT_NODES);
        let fine = NodeSet::new(&rod, 128);
        for (t, accurate) in &states {
            for (beta, alpha) in [(0.5, 0.9), (0.2, 0.3)] {
                let a = nodes.partial_rates(beta, alpha, t).unwrap();
                let b = partial::partial_rates(&rod, beta, alpha, t, Q).unwrap();
                // round-off scale: the gross (gain + loss) terms of the rates, in the rates' units
                let (_, gross) = nodes.raw_rates(beta, alpha, t);
                let floor = 1e-13
                    * gross.iter().fold(0.0f64, |x, y| x.max(*y))
                    * t.mixture(beta).powf(-1.5);
                for ((va, ea), (vb, eb)) in parts(&a).into_iter().zip(parts(&b)) {
                    let tol = ea + eb + floor;
                    assert!(
                        (va - vb).abs() <= tol,
                        "ξ {xi} {t:?}: nodes {va} ± {ea} vs quadrature {vb} ± {eb}"
                    );
                }
                if *accurate {
                    let ((a32, g), (a128, _)) = (
                        nodes.raw_rates(beta, alpha, t),
                        fine.raw_rates(beta, alpha, t),
                    );
                    for i in 0..3 {
                        assert!(
                            (a32[i] - a128[i]).abs() <= 1e-14 * g[i],
                            "ξ {xi} {t:?}: {a32:?} vs {a128:?}"
                        );
                    }
                }
            }
        }
        let t = &states[1].0;
        let m = Method::Sampling {
            sampler: Sampler::Importance,
            samples: 40_000,
            seed: 3,
        };
        let s = partial::partial_rates(&rod, 0.5, 0.9, t, m).unwrap();
        let a = nodes.partial_rates(0.5, 0.9, t).unwrap();
        for ((va, _), (vs, es)) in parts(&a).into_iter().zip(parts(&s)) {
            assert!(
                (va - vs).abs() <= 4.0 * es + 1e-12,
                "ξ {xi}: nodes {va} vs sampling {vs} ± {es}"
            );
        }
    }
}

fn gaussian_vector(rng: &mut Xoshiro256PlusPlus, var: f64) -> Vector3<f64> {
    let s = var.sqrt();
    Vector3::new(normal(rng) * s, normal(rng) * s, normal(rng) * s)
}

/// Angular velocity perpendicular to the axis `u`, each of the two components with variance
/// `θ/(2I)` (theory notes §2, `src/theory/notes/conventions.md`: `θ = I⟨ω²⟩` over the two perpendicular rotations).
fn perpendicular_omega(rng: &mut Xoshiro256PlusPlus, u: &Vector3<f64>, var: f64) -> Vector3<f64> {
    let (e1, e2) = orthonormal_pair(u);
    let s = var.sqrt();
    e1 * (normal(rng) * s) + e2 * (normal(rng) * s)
}

/// A particle for the brute-force collision: velocity, angular velocity, lever arm from its
/// centre to the contact point (zero angular terms for spheres).
struct Body {
    v: Vector3<f64>,
    w: Vector3<f64>,
    r: Vector3<f64>,
    inv_i: f64,
}

/// The frictionless collision rule (theory notes §3, `src/theory/notes/collisions.md`) applied to bodies 1 and 2 with normal `n`
/// (from 1 to 2): returns `max(g, 0)·ΔE` for `[1 translation, 1 rotation, 2 translation,
/// 2 rotation]`, computed from the post-collision velocity vectors.
fn collide(b1: &Body, b2: &Body, n: &Vector3<f64>, alpha: f64) -> [f64; 4] {
    let vc1 = b1.v + b1.w.cross(&b1.r);
    let vc2 = b2.v + b2.w.cross(&b2.r);
    let g = (vc1 - vc2).dot(n);
    if g <= 0.0 {
        return [0.0; 4]; // receding: no collision, zero flux
    }
    let rn1 = b1.r.cross(n);
    let rn2 = b2.r.cross(n);
    let inv_mu = 2.0 + rn1.norm_squared() * b1.inv_i + rn2.norm_squared() * b2.inv_i; // m = 1
    let j = (1.0 + alpha) * g / inv_mu;
    let v1 = b1.v - n * j;
    let v2 = b2.v + n * j;
    let w1 = b1.w - rn1 * (j * b1.inv_i);
    let w2 = b2.w + rn2 * (j * b2.inv_i);
    let ke = |v: &Vector3<f64>| 0.5 * v.norm_squared();
    let re = |w: &Vector3<f64>, inv_i: f64| {
        if inv_i == 0.0 {
            0.0
        } else {
            0.5 * w.norm_squared() / inv_i
        }
    };
    [
        g * (ke(&v1) - ke(&b1.v)),
        g * (re(&w1, b1.inv_i) - re(&b1.w, b1.inv_i)),
        g * (ke(&v2) - ke(&b2.v)),
        g * (re(&w2, b2.inv_i) - re(&b2.w, b2.inv_i)),
    ]
}

#[test]
fn brute_force_monte_carlo_reproduces_every_partial_rate() {
    // Draw contact geometries from the geometric surface samplers (area-weighted), Gaussian
    // velocities and perpendicular angular velocities with the given temperatures, apply the
    // collision rule to the vectors, flux-weight by max(g, 0), and assemble the rates as in
    // theory notes §8, `src/theory/notes/partial_rates.md`. Each of the six contributions must agree with the node set within 4
    // standard errors (the node set's own error is below 1e-12, negligible).
    let n = 300_000;
    let (beta, alpha) = (0.4, 0.7);
    let t = Temperatures {
        t_s: 1.7,
        t_r: 0.6,
        theta: 1.3,
    };
    let scale = t.mixture(beta).powf(-1.5);
    for (seed, xi) in [(11u64, 1.3), (12, 2.5), (13, 6.0)] {
        let rod = Rod::new(xi).unwrap();
        let inv_i = 1.0 / rod.inertia;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        // SS: normal uniform, no lever arms; the surface is the sphere of radius d = 1
        let mut ss = Mean::default();
        for _ in 0..n {
            let nrm = haff::geometry::excluded::random_unit(&mut rng);
            let b1 = Body {
                v: gaussian_vector(&mut rng, t.t_s / 3.0),
                w: Vector3::zeros(),
                r: nrm * 0.5,
                inv_i: 0.0,
            };
            let b2 = Body {
                v: gaussian_vector(&mut rng, t.t_s / 3.0),
                w: Vector3::zeros(),
                r: -nrm * 0.5,
                inv_i: 0.0,
            };
            let p = collide(&b1, &b2, &nrm, alpha);
            ss.push(p[0] + p[2]);
        }
        // RS: rod 1 at the origin, sphere 2 on the spherocylinder of radius R = r + σ
        let rs_surf = RsSurface::new(rod);
        let (mut rs_s, mut rs_t, mut rs_r) = (Mean::default(), Mean::default(), Mean::default());
        for _ in 0..n {
            let p = rs_surf.sample(&mut rng);
            let lever = p.u * p.s + p.normal * rod.radius;
            let b1 = Body {
                v: gaussian_vector(&mut rng, t.t_r / 3.0),
                w: perpendicular_omega(&mut rng, &p.u, 0.5 * t.theta * inv_i),
                r: lever,
                inv_i,
            };
            let b2 = Body {
                v: gaussian_vector(&mut rng, t.t_s / 3.0),
                w: Vector3::zeros(),
                r: -p.normal * 0.5,
                inv_i: 0.0,
            };
            let e = collide(&b1, &b2, &p.normal, alpha);
            rs_t.push(e[0]);
            rs_r.push(e[1]);
            rs_s.push(e[2]);
        }
        // RR: rod 2's centre on P ⊕ Ball(2r); contact point at s₁u₁ + r n from rod 1
        let rr_surf = RrSurface::new(rod);
        let (mut rr_t, mut rr_r) = (Mean::default(), Mean::default());
        for _ in 0..n {
            let p = rr_surf.sample(&mut rng);
            let lever1 = p.u1 * p.s1 + p.normal * rod.radius;
            let lever2 = p.u2 * p.s2 - p.normal * rod.radius;
            let b1 = Body {
                v: gaussian_vector(&mut rng, t.t_r / 3.0),
                w: perpendicular_omega(&mut rng, &p.u1, 0.5 * t.theta * inv_i),
                r: lever1,
                inv_i,
            };
            let b2 = Body {
                v: gaussian_vector(&mut rng, t.t_r / 3.0),
                w: perpendicular_omega(&mut rng, &p.u2, 0.5 * t.theta * inv_i),
                r: lever2,
                inv_i,
            };
            // the sampled point must be a contact: centre₂ − centre₁ = lever₁ − lever₂
            assert!((p.centre2 - (lever1 - lever2)).norm() < 1e-12);
            let e = collide(&b1, &b2, &p.normal, alpha);
            rr_t.push(e[0] + e[2]);
            rr_r.push(e[1] + e[3]);
        }
        let (a_ss, a_rs, a_rr) = (4.0 * PI, rs_surf.area(), rr_surf.area());
        let mc = [
            ss.get((1.0 - beta) * a_ss * scale),
            rs_s.get(2.0 * beta * a_rs * scale),
            rs_t.get(2.0 * (1.0 - beta) * a_rs * scale),
            rr_t.get(beta * a_rr * scale),
            rs_r.get(2.0 * (1.0 - beta) * a_rs * scale),
            rr_r.get(beta * a_rr * scale),
        ];
        let nodes = NodeSet::new(&rod, partial::DEFAULT_NODES)
            .partial_rates(beta, alpha, &t)
            .unwrap();
        let largest = parts(&nodes).iter().fold(0.0f64, |a, p| a.max(p.0.abs()));
        let names = [
            "T_S from SS",
            "T_S from RS",
            "T_R from RS",
            "T_R from RR",
            "θ from RS",
            "θ from RR",
        ];
        for ((name, (v, _)), (m, se)) in names.iter().zip(parts(&nodes)).zip(mc) {
            assert!(
                (v - m).abs() <= 4.0 * se,
                "ξ {xi}, {name}: theory {v} vs Monte Carlo {m} ± {se}"
            );
            // the test has power: the standard error is below 2% of the largest contribution
            // (a single contribution may nearly cancel between its gain and loss terms)
            assert!(se < 0.02 * largest, "ξ {xi}, {name}: {m} ± {se}");
        }
    }
}

#[test]
fn sampled_rates_are_the_same_for_any_thread_count() {
    // The sampling evaluator splits its random streams per work item and reduces in item
    // order (theory::sampling), so the partial rates are bit-identical on 1 and 3 threads.
    let rod = Rod::new(2.5).unwrap();
    let t = Temperatures {
        t_s: 1.3,
        t_r: 0.7,
        theta: 0.9,
    };
    let run = |threads: usize, sampler: Sampler| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let m = Method::Sampling {
            sampler,
            samples: 50_000,
            seed: 9,
        };
        pool.install(|| partial::partial_rates(&rod, 0.4, 0.8, &t, m).unwrap())
    };
    for sampler in [Sampler::Importance, Sampler::Lattice] {
        assert_eq!(run(1, sampler), run(3, sampler));
    }
}
