//! Partial-temperature rates, the predicted cooling state and the mean-field evolution
//! (THEORY.md §8) against what is known independently: the total cooling of Eq. (12),
//! the elastic limit, a brute-force Monte Carlo over velocities and contact geometries with
//! the actual collision rule, a second evaluator, Haff's law, and the solver's own claims.

use haff::geometry::Rod;
use haff::geometry::excluded::{RrSurface, RsSurface, orthonormal_pair};
use haff::theory::hcs::{self, EvolveOptions, HcsOptions};
use haff::theory::partial::{self, NodeSet, PartialRates};
use haff::theory::sampling::Sampler;
use haff::theory::{Method, Temperatures, cooling};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::PI;

const Q: Method = Method::Quadrature { rel_tol: 1e-12 };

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
    // (1−β) dT_S/dt + β dT_R/dt + β dθ/dt = −(1−α²) Γ̃ (units n d² √(T/m) T, THEORY.md §8).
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
    // α = 1, T_S = T_R = 3θ/2: every P_d vanishes point by point (THEORY.md §8), so each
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

/// Standard normal deviate by Box–Muller (the crate set has no `rand_distr`).
fn normal(rng: &mut Xoshiro256PlusPlus) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

fn gaussian_vector(rng: &mut Xoshiro256PlusPlus, var: f64) -> Vector3<f64> {
    let s = var.sqrt();
    Vector3::new(normal(rng) * s, normal(rng) * s, normal(rng) * s)
}

/// Angular velocity perpendicular to the axis `u`, each of the two components with variance
/// `θ/(2I)` (THEORY.md §2: `θ = I⟨ω²⟩` over the two perpendicular rotations).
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

/// The frictionless collision rule (THEORY.md §3) applied to bodies 1 and 2 with normal `n`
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

/// Mean and standard error of a stream of values.
#[derive(Default)]
struct Mean {
    n: f64,
    s: f64,
    s2: f64,
}
impl Mean {
    fn push(&mut self, x: f64) {
        self.n += 1.0;
        self.s += x;
        self.s2 += x * x;
    }
    fn get(&self, scale: f64) -> (f64, f64) {
        let m = self.s / self.n;
        let var = (self.s2 / self.n - m * m) * self.n / (self.n - 1.0);
        (scale * m, scale * (var / self.n).sqrt())
    }
}

#[test]
fn brute_force_monte_carlo_reproduces_every_partial_rate() {
    // Draw contact geometries from the geometric surface samplers (area-weighted), Gaussian
    // velocities and perpendicular angular velocities with the given temperatures, apply the
    // collision rule to the vectors, flux-weight by max(g, 0), and assemble the rates as in
    // THEORY.md §8. Each of the six contributions must agree with the node set within 4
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
fn cooling_state_is_unique_at_round_off_and_attracting() {
    // Every converged start lands on the same root (the solver refuses otherwise), at
    // least two starts converge, the residual is at round-off (ACCEPT_RESIDUAL), the state
    // is attracting, and the root checks out with the independent quadrature evaluator:
    // its three log rates agree within the quadrature error estimates.
    for xi in [1.1, 1.5, 3.0, 8.0] {
        let rod = Rod::new(xi).unwrap();
        for beta in [0.0, 0.5, 1.0] {
            for alpha in [0.5, 0.9, 0.99] {
                let st = hcs::cooling_state(xi, beta, alpha, HcsOptions::default()).unwrap();
                assert!(st.converged_starts >= 2, "{st:?}");
                assert!(st.residual <= hcs::ACCEPT_RESIDUAL, "{st:?}");
                assert!(st.relaxation_rates.iter().all(|&r| r < 0.0), "{st:?}");
                assert_eq!(st.relaxation_rates.len(), if beta == 1.0 { 1 } else { 2 });
                assert_eq!(st.t_r_over_t_s.is_none(), beta == 1.0);
                let t =
                    hcs::temperatures_at(beta, st.t_r_over_t_s.unwrap_or(1.0), st.theta_over_t_r);
                let q = partial::partial_rates(&rod, beta, alpha, &t, Q).unwrap();
                let l = q.log_rates(beta, &t);
                let el = [
                    q.t_s.total.error / t.t_s,
                    q.t_r.total.error / t.t_r,
                    q.theta.total.error / t.theta,
                ];
                // the reference rule's tolerance follows the integrand's end-point values,
                // which for these gain−loss integrands can lie far below their gross terms:
                // allow the round-off of the gross terms too, 1e-12 of them (√N ε, N ~ 1e4)
                let (_, gross) =
                    NodeSet::new(&rod, partial::DEFAULT_NODES).raw_rates(beta, alpha, &t);
                let g = [gross[0] / t.t_s, gross[1] / t.t_r, gross[2] / t.theta];
                let ok = |a: usize, b: usize| {
                    (l[a] - l[b]).abs() <= el[a] + el[b] + 1e-12 * (g[a] + g[b])
                };
                assert!(ok(1, 2), "ξ {xi} β {beta} α {alpha}: {l:?}");
                if beta < 1.0 {
                    assert!(ok(0, 1), "ξ {xi} β {beta} α {alpha}: {l:?}");
                }
                // ζ = (1−α²) Γ̃ (Eq. 12 at the state; node set against quadrature)
                let z = (1.0 - alpha * alpha) * st.gamma_tilde.value;
                assert!(
                    (st.zeta.value - z).abs() <= 1e-11 * z,
                    "{} vs {z}",
                    st.zeta.value
                );
                assert!(
                    (-l[1] - z).abs() <= el[1] + 1e-12 * g[1] + 1e-11 * z,
                    "−d ln T_R/dt = ζ: {} vs {z}",
                    -l[1]
                );
            }
        }
    }
    // a start-independent check: the Newton iteration from a far start, by hand
    let nodes = NodeSet::new(&Rod::new(2.0).unwrap(), partial::DEFAULT_NODES);
    let st = hcs::cooling_state_on(&nodes, 0.5, 0.9, HcsOptions::default()).unwrap();
    let d = hcs::RatioDynamics::new(&nodes, 0.5, 0.9);
    let (f, _) = d.eval([st.t_r_over_t_s.unwrap().ln(), st.theta_over_t_r.ln()]);
    assert!(f[0].abs() < 1e-13 && f[1].abs() < 1e-13, "{f:?}");
}

#[test]
fn elastic_cooling_state_is_equipartition() {
    // α = 1: the fixed point is equipartition, T_R/T_S = 1, θ/T_R = 2/3, T_R/T = 1/((1−β)+5β/3),
    // to the solver's round-off (1e-12 relative: residual 1e-15 over relaxation rates O(1)).
    for xi in [1.05, 2.0, 10.0] {
        for beta in [0.0, 0.25, 1.0] {
            let st = hcs::cooling_state(xi, beta, 1.0, HcsOptions::default()).unwrap();
            assert!((st.theta_over_t_r - 2.0 / 3.0).abs() < 1e-12, "{st:?}");
            if let Some(x) = st.t_r_over_t_s {
                assert!((x - 1.0).abs() < 1e-12, "{st:?}");
            }
            assert!((st.t_r_over_t - 1.0 / ((1.0 - beta) + 5.0 * beta / 3.0)).abs() < 1e-12);
            assert!(
                (st.gamma_tilde_over_gamma_o - 1.0).abs() < 1e-11,
                "Eq. 12 = Eq. 15 at equipartition"
            );
            assert!(st.zeta.value.abs() < 1e-13);
        }
    }
}

#[test]
fn extreme_aspect_ratios_stay_finite() {
    // ξ = 1e3 (long thin rods) and ξ = 1 + 1e-6 (rotation all but decoupled, θ/T_R huge).
    for xi in [1e3, 1.0 + 1e-6] {
        for beta in [0.0, 0.5, 1.0] {
            let st = hcs::cooling_state(xi, beta, 0.9, HcsOptions::default()).unwrap();
            let all = [
                st.theta_over_t_r,
                st.t_r_over_t,
                st.zeta.value,
                st.gamma_tilde.value,
                st.gamma_tilde_over_gamma_o,
            ];
            assert!(all.iter().all(|v| v.is_finite() && *v > 0.0), "{st:?}");
            assert!(
                st.relaxation_rates
                    .iter()
                    .all(|r| r.is_finite() && *r < 0.0),
                "{st:?}"
            );
            assert!(st.residual <= hcs::ACCEPT_RESIDUAL);
        }
    }
    // near spheres the rotation couples through a² ∝ ε² (ε = ξ − 1), so θ/T_R grows like
    // 1/ε² (β = 1, balance of THEORY.md §8 as in hcs::starts): ε² θ/T_R is the same at
    // ε = 1e-5 and 1e-6 up to the O(ε) corrections of the shape (r, I depend on ε linearly).
    let y = |eps: f64| {
        hcs::cooling_state(1.0 + eps, 1.0, 0.9, HcsOptions::default())
            .unwrap()
            .theta_over_t_r
            * eps
            * eps
    };
    let (a, b) = (y(1e-5), y(1e-6));
    assert!((a - b).abs() < 1e-4 * b, "{a} vs {b}");
    // ξ = 1 exactly has no cooling state: an error naming --xi, not a number
    let e = hcs::cooling_state(1.0, 0.5, 0.9, HcsOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("--xi"), "{e}");
}

#[test]
fn pure_sphere_evolution_follows_haff_law() {
    // β = 0: T = T_S and Γ̃ = Γ̃_SS is constant, so T(t) = (1 + τ)^{−2} exactly (Eq. 4). The
    // integrator's global error is below ~steps × tol = 1e3 × 1e-10 on ln T.
    let nodes = NodeSet::new(&Rod::new(2.0).unwrap(), partial::DEFAULT_NODES);
    let opts = EvolveOptions {
        until_temperature: 1e-3,
        ..EvolveOptions::default()
    };
    let ev = hcs::evolve(&nodes, 0.0, 0.8, hcs::paper_start(0.0), opts).unwrap();
    assert!(ev.points.len() > 50);
    let last = ev.points.last().unwrap();
    assert!(last.t <= 1e-3 && last.t > 0.5e-3, "{last:?}");
    for p in &ev.points {
        let haff = cooling::haff_temperature_ratio(p.tau);
        assert!(
            (p.t / haff - 1.0).abs() < 1e-7,
            "t = {}: T = {} vs Haff {haff}",
            p.time,
            p.t
        );
    }
    // τ uses Γ̃_o of pure spheres, 4π/(3√3 √π) · ... = Γ̃_SS: τ(t) = 0.18 n Γ̃_SS t
    let g_ss = 3f64.sqrt() / (9.0 * PI.sqrt()) * 4.0 * PI;
    assert!((ev.gamma_tilde_o - g_ss).abs() < 1e-13 * g_ss);
    // density scales time: the same curve at n = 4 takes a quarter of the time
    let ev4 = hcs::evolve(
        &nodes,
        0.0,
        0.8,
        hcs::paper_start(0.0),
        EvolveOptions {
            density: 4.0,
            ..opts
        },
    )
    .unwrap();
    let (p1, p4) = (ev.points.last().unwrap(), ev4.points.last().unwrap());
    assert!(
        (p4.tau - p1.tau).abs() < 1e-6 * p1.tau && (4.0 * p4.time / p1.time - 1.0).abs() < 1e-6
    );
}

#[test]
fn elastic_start_relaxes_to_equipartition() {
    // α = 1 from T_S = 2, T_R = 0.5, θ = 1: energy is conserved (to the integrator's error,
    // ~steps × tol), and the ratios approach equipartition like exp(λ t √T) with the slowest
    // relaxation rate λ of the elastic cooling state.
    let (xi, beta) = (2.0, 0.5);
    let nodes = NodeSet::new(&Rod::new(xi).unwrap(), partial::DEFAULT_NODES);
    let st = hcs::cooling_state_on(&nodes, beta, 1.0, HcsOptions::default()).unwrap();
    let slow = st
        .relaxation_rates
        .iter()
        .fold(f64::NEG_INFINITY, |a, &b| a.max(b));
    let t_end = 20.0 / slow.abs(); // e^{−20} ≈ 2e-9 of the initial deviation
    let opts = EvolveOptions {
        until_time: Some(t_end),
        ..EvolveOptions::default()
    };
    let ev = hcs::evolve(
        &nodes,
        beta,
        1.0,
        Temperatures {
            t_s: 2.0,
            t_r: 0.5,
            theta: 1.0,
        },
        opts,
    )
    .unwrap();
    let e_tol = 1e-10 * ev.steps.0 as f64;
    for p in &ev.points {
        assert!(
            (p.t - 1.0).abs() < e_tol.max(1e-12),
            "T = {} at t = {}",
            p.t,
            p.time
        );
    }
    let last = ev.points.last().unwrap();
    assert!((last.time - t_end).abs() < 1e-12 * t_end);
    let dev = (last.temps.t_r / last.temps.t_s - 1.0)
        .abs()
        .max((last.temps.theta / last.temps.t_r - 2.0 / 3.0).abs());
    assert!(dev < 1e-7, "deviation {dev} after {t_end}");
    // and it was far from equipartition at the start
    let first = ev.points[0];
    assert!((first.temps.t_r / first.temps.t_s - 1.0).abs() > 0.5);
}

#[test]
fn evolution_reaches_the_cooling_state() {
    // From the paper's start the ratios approach the hcs values; the remaining deviation
    // falls like (T/T0)^{|λ_slow|/ζ} (ratios relax at λ√T while T decays at ζ√T), so the
    // expected deviation at the end is δ₀ (T_end)^{|λ|/ζ}, plus the integrator's error
    // ~steps × tol. Tolerance: 10× that estimate, at least 1e-7.
    for (xi, beta, alpha, until) in [
        (2.0, 0.5, 0.9, 1e-2),
        (1.25, 0.75, 0.9, 1e-3),
        (4.0, 0.0, 0.8, 1e-2),
        (3.0, 1.0, 0.95, 1e-2),
    ] {
        let nodes = NodeSet::new(&Rod::new(xi).unwrap(), partial::DEFAULT_NODES);
        let st = hcs::cooling_state_on(&nodes, beta, alpha, HcsOptions::default()).unwrap();
        let opts = EvolveOptions {
            until_temperature: until,
            ..EvolveOptions::default()
        };
        let ev = hcs::evolve(&nodes, beta, alpha, hcs::paper_start(beta), opts).unwrap();
        let (first, last) = (ev.points[0], *ev.points.last().unwrap());
        let slow = st
            .relaxation_rates
            .iter()
            .fold(f64::NEG_INFINITY, |a, &b| a.max(b))
            .abs();
        let y0 = first.temps.theta / first.temps.t_r;
        let d0 = (y0 / st.theta_over_t_r - 1.0).abs().max(0.5);
        let expect = d0 * last.t.powf(slow / st.zeta.value) + 1e-10 * ev.steps.0 as f64;
        let tol = (10.0 * expect).max(1e-7);
        let y = last.temps.theta / last.temps.t_r;
        assert!(
            (y / st.theta_over_t_r - 1.0).abs() < tol,
            "ξ {xi} β {beta}: θ/T_R {y} vs {} (tol {tol})",
            st.theta_over_t_r
        );
        if let Some(x) = st.t_r_over_t_s {
            let xe = last.temps.t_r / last.temps.t_s;
            assert!(
                (xe / x - 1.0).abs() < tol,
                "ξ {xi} β {beta}: T_R/T_S {xe} vs {x}"
            );
        }
        // the cooling rate at the end is ζ: d ln T / dt · 1/√T from the last two rows
        let n = ev.points.len();
        let (p, q) = (ev.points[n - 3], ev.points[n - 2]);
        let rate = -(q.t.ln() - p.t.ln()) / (q.time - p.time) / (p.t * q.t).powf(0.25);
        assert!(
            (rate / st.zeta.value - 1.0).abs() < 1e-2,
            "ζ {rate} vs {}",
            st.zeta.value
        );
    }
}

fn haff(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_haff"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn hcs_cli_json_and_bad_input() {
    let o = haff(&[
        "hcs", "--xi", "2", "--beta", "0.5", "--alpha", "0.9", "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in [
        "t_r_over_t_s",
        "theta_over_t_r",
        "t_r_over_t",
        "gamma_tilde",
        "gamma_tilde_over_gamma_o",
        "relaxation_rates",
        "zeta",
        "units",
        "version",
        "method",
    ] {
        assert!(v.get(key).is_some(), "missing {key}: {v}");
    }
    // the CLI prints what the library computes
    let st = hcs::cooling_state(2.0, 0.5, 0.9, HcsOptions::default()).unwrap();
    assert_eq!(v["theta_over_t_r"].as_f64().unwrap(), st.theta_over_t_r);
    assert_eq!(v["relaxation_rates"].as_array().unwrap().len(), 2);
    // no spheres: T_R/T_S is null, one relaxation rate
    let o = haff(&[
        "hcs", "--xi", "3", "--beta", "1", "--alpha", "0.9", "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        v["t_r_over_t_s"].is_null() && v["relaxation_rates"].as_array().unwrap().len() == 1,
        "{v}"
    );
    // bad input: one line naming the flag, exit status 2, no panic
    for (args, flag) in [
        (
            vec!["hcs", "--xi", "0.5", "--beta", "0.5", "--alpha", "0.9"],
            "--xi",
        ),
        (
            vec!["hcs", "--xi", "2", "--beta", "1.5", "--alpha", "0.9"],
            "--beta",
        ),
        (
            vec!["hcs", "--xi", "2", "--beta", "0.5", "--alpha=-0.1"],
            "--alpha",
        ),
        (
            vec!["hcs", "--xi", "1", "--beta", "0.5", "--alpha", "0.9"],
            "--xi",
        ),
        (
            vec![
                "hcs", "--xi", "2", "--beta", "0.5", "--alpha", "0.9", "--nodes", "2",
            ],
            "--nodes",
        ),
    ] {
        let o = haff(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(one_message(&err), "{err}");
        assert!(err.contains(flag) && !err.contains("panicked"), "{err}");
    }
}

#[test]
fn evolve_cli_writes_the_dem_columns() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("evolve.csv");
    let o = haff(&[
        "evolve",
        "--xi",
        "2",
        "--beta",
        "1",
        "--alpha",
        "0.9",
        "--until-temperature",
        "0.1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.lines()
            .take_while(|l| l.starts_with('#'))
            .any(|l| l.contains("units"))
    );
    let mut rows = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = rows.next().unwrap().split(',').collect();
    assert_eq!(
        header,
        [
            "time [d sqrt(m/T0)]",
            "tau [1]",
            "T [T0]",
            "T_S [T0]",
            "T_R [T0]",
            "theta [T0]"
        ]
    );
    let data: Vec<Vec<&str>> = rows.map(|l| l.split(',').collect()).collect();
    assert!(data.len() > 20);
    // T(0) = 1 at equal energy per degree of freedom; no spheres: T_S empty, never 0
    let first: Vec<f64> = [0, 1, 2, 4, 5]
        .iter()
        .map(|&i| data[0][i].parse().unwrap())
        .collect();
    assert_eq!(first[..3], [0.0, 0.0, 1.0]);
    assert!((first[4] / first[3] - 2.0 / 3.0).abs() < 1e-14);
    assert!(data.iter().all(|r| r[3].is_empty()));
    let last_t: f64 = data.last().unwrap()[2].parse().unwrap();
    assert!(last_t <= 0.1 && last_t > 0.05);
    // bad input
    for (args, flag) in [
        (
            vec![
                "evolve", "--xi", "2", "--beta", "0.5", "--alpha", "1", "--out",
            ],
            "--until-time",
        ),
        (
            vec![
                "evolve",
                "--xi",
                "2",
                "--beta",
                "0.5",
                "--alpha",
                "0.9",
                "--until-temperature",
                "2",
                "--out",
            ],
            "--until-temperature",
        ),
        (
            vec![
                "evolve", "--xi", "2", "--beta", "0.5", "--alpha", "0.9", "--theta0", "0", "--out",
            ],
            "--theta0",
        ),
    ] {
        let mut args = args.clone();
        args.push(out.to_str().unwrap());
        let o = haff(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(flag) && one_message(&err), "{err}");
    }
}

#[test]
fn cooling_state_is_converged_in_the_node_count_and_the_table_is_current() {
    // 32 against 64 Gauss–Legendre points per direction: the rates are converged to
    // round-off (node_set_agrees_…), so the roots agree to the solver's precision,
    // residual/|λ| ≈ 1e-15/0.1 — asserted at 1e-11 relative.
    for (xi, beta) in [(1.1, 0.5), (2.0, 0.0), (6.0, 1.0), (10.0, 0.75)] {
        let a = hcs::cooling_state(xi, beta, 0.9, HcsOptions::default()).unwrap();
        let b = hcs::cooling_state(
            xi,
            beta,
            0.9,
            HcsOptions {
                nodes: 64,
                ..HcsOptions::default()
            },
        )
        .unwrap();
        assert!(
            (a.theta_over_t_r / b.theta_over_t_r - 1.0).abs() < 1e-11,
            "{a:?} {b:?}"
        );
        if let (Some(x), Some(y)) = (a.t_r_over_t_s, b.t_r_over_t_s) {
            assert!((x / y - 1.0).abs() < 1e-11);
        }
    }
    // the committed table is what the solver gives now (13 significant digits printed)
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tables/hcs_ratios.csv"
    ))
    .unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(rows.len(), 12 * 5 * 4);
    for r in rows.iter().step_by(17) {
        let f = |name: &str| r[col(name)].parse::<f64>().unwrap();
        let st = hcs::cooling_state(f("xi"), f("beta"), f("alpha"), HcsOptions::default()).unwrap();
        assert!(
            (f("theta_over_t_r") / st.theta_over_t_r - 1.0).abs() < 1e-11,
            "{r:?}"
        );
        assert_eq!(r[col("t_r_over_t_s")].is_empty(), f("beta") == 1.0);
    }
}

#[test]
fn hard_corners_are_found_or_honestly_uncertain() {
    // Tracer rods (β = 0) of nearly spherical shape at strong or weak dissipation: the
    // standard starts miss (θ/T_R ~ 1e11, T_R/T_S ~ 1e20); the continuation in ln(ξ − 1)
    // finds the root, at round-off, attracting.
    for (xi, alpha) in [(1.0 + 1e-6, 0.0), (1.0 + 1e-4, 0.9999), (1.01, 0.99)] {
        let st = hcs::cooling_state(xi, 0.0, alpha, HcsOptions::default()).unwrap();
        assert!(
            st.residual <= hcs::ACCEPT_RESIDUAL && st.relaxation_rates.iter().all(|r| *r < 0.0),
            "{st:?}"
        );
        assert!(
            st.theta_over_t_r > 1e3 && st.theta_over_t_r.is_finite(),
            "{st:?}"
        );
    }
    // α = 1 at ξ = 1 + 1e-6: the rotation couples at O(ε²) = 1e-12, so F depends on θ/T_R
    // only at that level and the root is fixed to ~round-off/ε² ≈ 1e-2; the solver reports
    // equipartition with an error bar that says so, rather than failing or claiming digits.
    let st = hcs::cooling_state(1.0 + 1e-6, 0.5, 1.0, HcsOptions::default()).unwrap();
    assert!(
        (st.theta_over_t_r - 2.0 / 3.0).abs() <= st.theta_over_t_r_err,
        "{st:?}"
    );
    assert!(
        st.theta_over_t_r_err > 1e-6 && st.theta_over_t_r_err < 0.1,
        "{st:?}"
    );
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

#[test]
fn rates_at_cli_prints_the_library_rates() {
    let o = haff(&[
        "hcs",
        "--xi",
        "3",
        "--beta",
        "0.5",
        "--alpha",
        "0.9",
        "--rates-at",
        "1,0.5,2",
        "--method",
        "quadrature",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rod = Rod::new(3.0).unwrap();
    let t = Temperatures {
        t_s: 1.0,
        t_r: 0.5,
        theta: 2.0,
    };
    let r = partial::partial_rates(&rod, 0.5, 0.9, &t, Q).unwrap();
    assert_eq!(v["dtheta_dt"]["rr"].as_f64().unwrap(), r.theta.rr.value);
    assert_eq!(v["dt_s_dt"]["total"].as_f64().unwrap(), r.t_s.total.value);
    // a malformed state is a one-line usage error naming the flag
    let o = haff(&[
        "hcs",
        "--xi",
        "3",
        "--beta",
        "0.5",
        "--alpha",
        "0.9",
        "--rates-at",
        "1,0.5",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(err.contains("--rates-at") && one_message(&err), "{err}");
}

#[test]
fn a_stiff_evolution_stops_at_its_budget_and_keeps_its_rows() {
    // ξ = 1 + 1e-6: the translations relax ~1e10 times faster than θ decays, so the explicit
    // integrator cannot reach T = 0.01; it stops at --max-steps and returns what it computed.
    let nodes = NodeSet::new(&Rod::new(1.0 + 1e-6).unwrap(), partial::DEFAULT_NODES);
    let opts = EvolveOptions {
        max_steps: 2000,
        ..EvolveOptions::default()
    };
    let ev = hcs::evolve(&nodes, 0.5, 0.9, hcs::paper_start(0.5), opts).unwrap();
    let why = ev.stopped.as_deref().unwrap();
    assert!(why.contains("--max-steps"), "{why}");
    assert_eq!(ev.steps.0, 2000);
    let last = ev.points.last().unwrap();
    assert!(last.t > 0.01 && last.time > 0.0 && ev.points.len() > 10);
    assert!(
        ev.points.windows(2).all(|w| w[1].time > w[0].time),
        "rows in time order"
    );
}

/// A bad-input message: its first line names the problem (flag and allowed range); what
/// follows, if anything, is only clap's usage context (issue 12 keeps clap's full text).
fn one_message(err: &str) -> bool {
    let mut lines = err.trim_end().lines();
    let first = lines.next().unwrap_or("");
    (first.starts_with("error: ") || first.starts_with("Error: "))
        && lines.all(|l| {
            l.trim().is_empty()
                || l.starts_with("  ")
                || l.starts_with("Usage:")
                || l.starts_with("For more information")
        })
}
