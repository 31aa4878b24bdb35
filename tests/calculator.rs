//! The calculator against what is known independently: limits, closed forms, the
//! hard-sphere Haff law, and the second evaluator.

use haff::geometry::Rod;
use haff::geometry::excluded::{RrSurface, RsSurface};
use haff::theory::sampling::Sampler;
use haff::theory::{Method, Temperatures, brackets, cooling, reference};
use std::f64::consts::PI;

const Q: Method = Method::Quadrature { rel_tol: 1e-13 };

fn four_pi() -> f64 {
    4.0 * PI
}

#[test]
fn sphere_limit_of_every_bracket() {
    // ξ = 1 + 1e-9: the rod is a sphere of radius 1/2 up to O(ε); every bracket of an
    // integrand with Φ(0) = 1 is the sphere value 4π d² up to O(ε²) = 1e-18 plus the
    // quadrature estimate.
    let rod = Rod::new(1.0 + 1e-9).unwrap();
    for temps in [
        Temperatures::equipartition(),
        Temperatures {
            t_s: 0.3,
            t_r: 2.0,
            theta: 5.0,
        },
    ] {
        let rr = brackets::rr(&rod, cooling::phi_rr(&rod, &temps), Q);
        let rs = brackets::rs(&rod, cooling::phi_rs(&rod, &temps), Q);
        for b in [rr, rs] {
            assert!(b.value.is_finite());
            assert!(
                (b.value - four_pi()).abs() <= b.error + 1e-14 * four_pi(),
                "{b:?}"
            );
        }
    }
}

#[test]
fn near_sphere_expansion_has_no_linear_term() {
    // theory notes §5, `src/theory/notes/cooling.md`: D_RR/4π = 1 + (29/24) ε² + O(ε³), D_RS/4π = 1 + (29/48) ε² + O(ε³).
    // f(ε) = (D/4π − 1)/ε² − c₂ must vanish linearly: f(ε)/ε is the same O(1) number at
    // ε = 1e-2 and 1e-3 to within O(ε) — a linear term in D would make f ~ 1/ε instead.
    let f = |eps: f64, which: usize| {
        let rod = Rod::new(1.0 + eps).unwrap();
        let (d, c2) = if which == 0 {
            (cooling::d_rr(&rod, Q), 29.0 / 24.0)
        } else {
            (cooling::d_rs(&rod, Q), 29.0 / 48.0)
        };
        // quadrature error of D enters f as error/(4π ε²) ≤ 1e-12/(4π·1e-6) ≈ 1e-7: negligible
        ((d.value / four_pi() - 1.0) / (eps * eps) - c2) / eps
    };
    for which in [0, 1] {
        let (a, b) = (f(1e-2, which), f(1e-3, which));
        assert!(
            a.abs() < 10.0 && b.abs() < 10.0,
            "third-order coefficient is O(1): {a} {b}"
        );
        // f/ε changes by O(ε) between the two points: |a − b| ≲ (coefficient of ε⁴) · 1e-2
        assert!((a - b).abs() < 0.1 * a.abs().max(1.0), "{a} vs {b}");
    }
}

#[test]
fn equipartition_reduces_eq12_to_eq15() {
    // At T_R = T_S = 3θ/2, Φ_RR → √(1 + kX), Φ_RS → √(1 + k a²): Eq. (12) = Eq. (15).
    // Same quadrature, different integrand expressions: agreement within the two error
    // estimates.
    for xi in [1.0, 1.3, 2.0, 3.0, 7.5, 50.0] {
        let rod = Rod::new(xi).unwrap();
        for beta in [0.0, 0.25, 0.5, 0.75, 1.0] {
            for scale in [1.0, 0.01, 40.0] {
                let t = Temperatures {
                    t_s: scale,
                    t_r: scale,
                    theta: 2.0 * scale / 3.0,
                };
                let g = cooling::gamma_tilde(&rod, beta, &t, Q).unwrap();
                let tol = g.gamma_tilde.error
                    + g.gamma_tilde_o.error
                    + 4.0 * f64::EPSILON * g.gamma_tilde.value;
                assert!(
                    (g.gamma_tilde.value - g.gamma_tilde_o.value).abs() <= tol,
                    "xi {xi} beta {beta}: {g:?}"
                );
            }
        }
    }
}

#[test]
fn d_rs_closed_form_equals_its_quadrature() {
    for xi in [1.0, 1.0 + 1e-9, 1.01, 1.25, 2.0, 3.0, 4.0, 10.0, 50.0, 1e3] {
        let rod = Rod::new(xi).unwrap();
        let k = rod.k();
        let q = reference::bracket_rs(&rod, |x| (1.0 + k * x).sqrt(), 1e-14);
        let exact = reference::d_rs_closed_form(&rod);
        assert!(
            ((q.value - exact) / exact).abs() < 1e-12,
            "xi {xi}: {} vs {exact}",
            q.value
        );
    }
}

#[test]
fn hard_sphere_haff_coefficient() {
    // theory notes §5, `src/theory/notes/cooling.md`: pure spheres obey dT_k/dt = −(4/3)√π (1−α²) n d² T_k^{3/2}/√m with
    // T_k = T/3 (the standard Maxwellian result). With dT/dt = −(1−α²) n T^{3/2} Γ̃/√m this
    // fixes Γ̃(β = 0) = 3 · (4/3)√π · 3^{-3/2} d² for every T_S and every ξ (rods absent).
    let expected = 4.0 * PI.sqrt() / 3f64.powf(1.5);
    for xi in [1.0, 3.0, 20.0] {
        let rod = Rod::new(xi).unwrap();
        for t_s in [1e-6, 1.0, 1e4] {
            let t = Temperatures {
                t_s,
                t_r: 7.0,
                theta: 0.1,
            };
            let g = cooling::gamma_tilde(&rod, 0.0, &t, Q).unwrap().gamma_tilde;
            assert!(((g.value - expected) / expected).abs() < 1e-14, "{g:?}");
            let dt_k = -(1.0 - 0.81) * g.value * t_s.powf(1.5) / 3.0; // n = m = 1, α = 0.9
            let standard = -(4.0 / 3.0) * PI.sqrt() * (1.0 - 0.81) * (t_s / 3.0).powf(1.5);
            assert!(((dt_k - standard) / standard).abs() < 1e-14);
        }
    }
}

#[test]
fn haff_law_and_tau() {
    // T(t)/T(0) = (1+τ)^{-2} solves dT/dt = −(1−α²) n T^{3/2} Γ̃/√m: check the derivative
    // by a central difference (error O(h²) ≈ 1e-10 relative at h = 1e-5).
    let (alpha, n, g, t0) = (0.9, 0.0134, 1.2437, 1.0);
    let temp = |t: f64| t0 * cooling::haff_temperature_ratio(cooling::haff_tau(alpha, n, g, t0, t));
    for t in [0.0, 10.0, 1e3] {
        let h = 1e-5 * (1.0 + t);
        let numeric = (temp(t + h) - temp(t - h)) / (2.0 * h);
        let exact = -(1.0 - alpha * alpha) * n * temp(t).powf(1.5) * g;
        assert!(
            ((numeric - exact) / exact).abs() < 1e-8,
            "t = {t}: {numeric} vs {exact}"
        );
    }
}

#[test]
fn long_rod_limits() {
    // theory notes §5, `src/theory/notes/cooling.md`: ξ → ∞, k L² → 3/2 and the faces (RR) / the cylinder (RS) dominate, so
    // D_RR/A_RR → ∫∫₀¹ √(1 + 3/2 (w₁² + w₂²)) = 1.396552… and
    // D_RS/A_RS → ∫₀¹ √(1 + 3/2 w²) = ½[√(5/2) + asinh(√(3/2))/√(3/2)] = 1.211767….
    let lim_rs = 0.5 * (2.5f64.sqrt() + 1.5f64.sqrt().asinh() / 1.5f64.sqrt());
    let lim_rr =
        reference::integrate_unit_square(|a, b| (1.0 + 1.5 * (a * a + b * b)).sqrt(), 1e-14).value;
    assert!(
        (lim_rs - 1.211_767).abs() < 5e-7 && (lim_rr - 1.396_552).abs() < 5e-7,
        "{lim_rr} {lim_rs}"
    );
    // The approach is slow: the relative weight of the caps and edges falls like
    // r/l ∝ ξ^{-1} (RR) and R/l ∝ ξ^{-2/3} (RS). Each decade of ξ must shrink the gap by
    // at least 10^{2/3}/1.5 ≈ 3 (a margin for the sub-leading terms).
    let gap = |xi: f64| {
        let rod = Rod::new(xi).unwrap();
        let rr = cooling::d_rr(&rod, Q).value / RrSurface::new(rod).area();
        let rs = cooling::d_rs(&rod, Q).value / RsSurface::new(rod).area();
        ((rr - lim_rr).abs(), (rs - lim_rs).abs())
    };
    let gaps: Vec<_> = [1e3, 1e4, 1e5, 1e6].iter().map(|&x| gap(x)).collect();
    for w in gaps.windows(2) {
        assert!(w[0].0 / w[1].0 > 3.0 && w[0].1 / w[1].1 > 3.0, "{gaps:?}");
    }
    assert!(gaps[3].0 < 1e-5 && gaps[3].1 < 1e-4, "{gaps:?}");
}

#[test]
fn orientation_averaged_areas() {
    // theory notes §5, `src/theory/notes/cooling.md`: A_RR = π l²/2 + 8π r l + 16π r², A_RS = 2π R l + 4π R²; the brackets
    // of Φ = 1 reproduce them by quadrature and by sampling (exactly: Φ is constant).
    for xi in [1.0, 2.5, 12.0] {
        let rod = Rod::new(xi).unwrap();
        let (r, l, rr) = (rod.radius, rod.length, rod.rs_contact_radius());
        let a_rr = PI * l * l / 2.0 + 8.0 * PI * r * l + 16.0 * PI * r * r;
        let a_rs = 2.0 * PI * rr * l + 4.0 * PI * rr * rr;
        let q = brackets::rr(&rod, |_| 1.0, Q);
        assert!((q.value - a_rr).abs() <= q.error + 1e-14 * a_rr);
        let q = brackets::rs(&rod, |_| 1.0, Q);
        assert!((q.value - a_rs).abs() <= q.error + 1e-14 * a_rs);
        for sampler in [Sampler::Lattice, Sampler::Importance] {
            let s = brackets::rr(
                &rod,
                |_| 1.0,
                Method::Sampling {
                    sampler,
                    samples: 5000,
                    seed: 3,
                },
            );
            assert!((s.value - a_rr).abs() < 1e-12 * a_rr, "{sampler:?}");
        }
    }
}

/// Configurations for the two-evaluator comparisons: (ξ, β, T_S, T_R, θ).
const CASES: [(f64, f64, f64, f64, f64); 5] = [
    (3.0, 0.5, 1.0, 1.0, 2.0 / 3.0),
    (3.0, 0.5, 1.0, 0.8, 0.4),
    (1.25, 0.25, 2.0, 1.0, 1.5),
    (6.0, 0.75, 0.2, 1.0, 0.05),
    (1.05, 1.0, 1.0, 1.0, 3.0),
];

#[test]
fn samplers_agree_with_quadrature_within_four_standard_errors() {
    // 5 configurations × 2 brackets × 20 seeds × 3 estimators = 600 comparisons at 4σ:
    // a chance failure has probability ≈ 600 · 6.3e-5 ≈ 4% for a fixed seed list — and
    // the seed list is fixed, so the outcome is deterministic.
    for &(xi, _beta, t_s, t_r, theta) in &CASES {
        let rod = Rod::new(xi).unwrap();
        let t = Temperatures { t_s, t_r, theta };
        let (prr, prs) = (cooling::phi_rr(&rod, &t), cooling::phi_rs(&rod, &t));
        let ref_rr = brackets::rr(&rod, prr, Q);
        let ref_rs = brackets::rs(&rod, prs, Q);
        for sampler in [Sampler::Importance, Sampler::Lattice, Sampler::Naive] {
            for seed in 0..20u64 {
                let m = Method::Sampling {
                    sampler,
                    samples: 20_000,
                    seed,
                };
                for (est, reference) in [
                    (brackets::rr(&rod, prr, m), ref_rr),
                    (brackets::rs(&rod, prs, m), ref_rs),
                ] {
                    let z = (est.value - reference.value) / est.error.hypot(reference.error);
                    assert!(
                        z.abs() < 4.0,
                        "xi {xi} {sampler:?} seed {seed}: z = {z}, {est:?} vs {reference:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn gamma_by_sampling_agrees_with_quadrature() {
    for &(xi, beta, t_s, t_r, theta) in &CASES {
        let rod = Rod::new(xi).unwrap();
        let t = Temperatures { t_s, t_r, theta };
        let q = cooling::gamma_tilde(&rod, beta, &t, Q).unwrap().gamma_tilde;
        for seed in 0..20u64 {
            let m = Method::Sampling {
                sampler: Sampler::Importance,
                samples: 10_000,
                seed,
            };
            let s = cooling::gamma_tilde(&rod, beta, &t, m).unwrap().gamma_tilde;
            let z = (s.value - q.value) / s.error.hypot(q.error);
            assert!(z.abs() < 4.0, "xi {xi} beta {beta} seed {seed}: z = {z}");
        }
    }
}

#[test]
fn standard_error_falls_as_inverse_square_root() {
    // Importance sampling: SE(N)/SE(16N) = 4. The sampled SE has relative spread
    // ≈ √((κ−1)/(4N)) ≈ 0.7% at N = 1e4 for kurtosis κ ≈ 3; 5% is > 6 of those.
    let rod = Rod::new(3.0).unwrap();
    let k = rod.k();
    let f = move |x: f64| (1.0 + k * x).sqrt();
    for seed in [1, 2, 3] {
        let se = |n| {
            brackets::rr(
                &rod,
                f,
                Method::Sampling {
                    sampler: Sampler::Importance,
                    samples: n,
                    seed,
                },
            )
            .error
        };
        let ratio = se(10_000) / se(160_000);
        assert!(
            (ratio / 4.0 - 1.0).abs() < 0.05,
            "seed {seed}: ratio {ratio}"
        );
    }
    // The lattice estimator converges faster than N^{-1/2}: 16× the points must cut its
    // error by far more than 4 (second order would give ~256).
    let se = |n| {
        brackets::rr(
            &rod,
            f,
            Method::Sampling {
                sampler: Sampler::Lattice,
                samples: n,
                seed: 1,
            },
        )
        .error
    };
    assert!(se(16_000) / se(256_000) > 16.0);
}

#[test]
fn same_seed_same_numbers_for_any_thread_count() {
    let rod = Rod::new(2.0).unwrap();
    let t = Temperatures {
        t_s: 1.0,
        t_r: 0.7,
        theta: 0.9,
    };
    let run = |threads: usize, sampler| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            cooling::gamma_tilde(
                &rod,
                0.4,
                &t,
                Method::Sampling {
                    sampler,
                    samples: 100_000,
                    seed: 42,
                },
            )
            .unwrap()
            .gamma_tilde
        })
    };
    for sampler in [Sampler::Importance, Sampler::Lattice, Sampler::Naive] {
        let (a, b, c) = (run(1, sampler), run(2, sampler), run(3, sampler));
        assert_eq!(a.value.to_bits(), b.value.to_bits(), "{sampler:?}");
        assert_eq!(a.value.to_bits(), c.value.to_bits(), "{sampler:?}");
        assert_eq!(a.error.to_bits(), b.error.to_bits());
    }
}

#[test]
fn hard_cases_stay_finite_and_smooth() {
    let check = |xi: f64, t: Temperatures| {
        let rod = Rod::new(xi).unwrap();
        let g = cooling::gamma_tilde(&rod, 0.5, &t, Q).unwrap();
        assert!(
            g.gamma_tilde.value.is_finite() && g.gamma_tilde.value > 0.0,
            "{xi} {t:?}"
        );
        assert!(
            g.gamma_tilde.error.is_finite() && g.gamma_tilde.relative_error() < 1e-10,
            "{g:?}"
        );
        g.gamma_tilde.value
    };
    // θ/T_R → 0: Γ̃ is continuous; between θ = 1e-12 and 1e-9 it moves by O(1e-9) relative
    let a = check(
        3.0,
        Temperatures {
            t_s: 1.0,
            t_r: 1.0,
            theta: 1e-12,
        },
    );
    let b = check(
        3.0,
        Temperatures {
            t_s: 1.0,
            t_r: 1.0,
            theta: 1e-9,
        },
    );
    assert!(((a - b) / a).abs() < 1e-8);
    // θ/T_R large, T_S ≪ T_R
    check(
        3.0,
        Temperatures {
            t_s: 1.0,
            t_r: 1.0,
            theta: 1e6,
        },
    );
    check(
        3.0,
        Temperatures {
            t_s: 1e-9,
            t_r: 1.0,
            theta: 0.5,
        },
    );
    // near-spheres and long rods
    let s1 = check(1.0 + 1e-9, Temperatures::equipartition());
    let s0 = check(1.0, Temperatures::equipartition());
    assert!(((s1 - s0) / s0).abs() < 1e-12);
    check(
        50.0,
        Temperatures {
            t_s: 1.0,
            t_r: 3.0,
            theta: 0.01,
        },
    );
}

#[test]
fn bad_input_is_rejected_with_the_flag_named() {
    let rod = Rod::new(2.0).unwrap();
    let e = cooling::gamma_tilde(&rod, 1.5, &Temperatures::equipartition(), Q)
        .unwrap_err()
        .to_string();
    assert!(e.contains("--beta") && e.contains("[0, 1]"), "{e}");
    for (ts, tr, th, flag) in [
        (0.0, 1.0, 1.0, "--t-s"),
        (1.0, f64::NAN, 1.0, "--t-r"),
        (1.0, 1.0, -2.0, "--theta"),
    ] {
        let e = Temperatures::new(ts, tr, th).unwrap_err().to_string();
        assert!(e.contains(flag) && e.contains("> 0"), "{e}");
    }
    assert!(
        cooling::check_alpha(1.1)
            .unwrap_err()
            .to_string()
            .contains("--alpha")
    );
}
