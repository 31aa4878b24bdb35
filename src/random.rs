//! Random deviates, stated once: the standard normal deviate and the isotropic unit
//! vector used by the DEM's initial state, the samplers, the synthetic calibration gas and
//! the tests. Written here because the crate set has no `rand_distr`.

use rand::Rng;
use std::f64::consts::TAU;

/// A standard normal deviate by Box–Muller (`1 − U ∈ (0, 1]` keeps the logarithm finite;
/// one deviate per two uniforms, the second of the pair is not kept so that the stream a
/// caller consumes does not depend on call parity).
pub fn normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (TAU * u2).cos()
}

/// An isotropic unit vector: a normalised triple of normal deviates (the DEM's draw of rod
/// axes; the samplers draw orientations by Archimedes' theorem instead, see
/// [`unit_vector_archimedes`]).
pub fn unit_vector<R: Rng + ?Sized>(rng: &mut R) -> [f64; 3] {
    loop {
        let v = [normal(rng), normal(rng), normal(rng)];
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if n > 1e-6 {
            return [v[0] / n, v[1] / n, v[2] / n];
        }
    }
}

/// An isotropic unit vector from two uniforms (Archimedes: `z` uniform on `[−1, 1]`, the
/// azimuth uniform): the draw of the excluded-surface samplers, kept beside
/// [`unit_vector`] because the samplers' seeded results are reproduced bit for bit.
pub fn unit_vector_archimedes<R: Rng + ?Sized>(rng: &mut R) -> [f64; 3] {
    let z = 2.0 * rng.random::<f64>() - 1.0;
    let phi = TAU * rng.random::<f64>();
    let rho = (1.0 - z * z).max(0.0).sqrt();
    [rho * phi.cos(), rho * phi.sin(), z]
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// Moments of 10⁵ deviates: mean 0 and variance 1 of the normal, `⟨u⟩ = 0` and
    /// `⟨u_z²⟩ = 1/3` of both unit vectors, within 5 standard errors (`1/√N`, `√2/√N` for
    /// the variance, `√(4/45)/√N` for `⟨u_z²⟩`).
    #[test]
    fn moments_are_those_of_the_distributions() {
        let n = 100_000;
        let se = 1.0 / (n as f64).sqrt();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let x: Vec<f64> = (0..n).map(|_| normal(&mut rng)).collect();
        let m = x.iter().sum::<f64>() / n as f64;
        let v = x.iter().map(|a| (a - m) * (a - m)).sum::<f64>() / n as f64;
        assert!(
            m.abs() < 5.0 * se && (v - 1.0).abs() < 5.0 * 2f64.sqrt() * se,
            "{m} {v}"
        );
        for draw in [unit_vector::<Xoshiro256PlusPlus>, unit_vector_archimedes] {
            let u: Vec<[f64; 3]> = (0..n).map(|_| draw(&mut rng)).collect();
            for k in 0..3 {
                let mk = u.iter().map(|a| a[k]).sum::<f64>() / n as f64;
                assert!(mk.abs() < 5.0 * se / 3f64.sqrt(), "component {k}: {mk}");
            }
            let z2 = u.iter().map(|a| a[2] * a[2]).sum::<f64>() / n as f64;
            assert!(
                (z2 - 1.0 / 3.0).abs() < 5.0 * (4.0f64 / 45.0).sqrt() * se,
                "{z2}"
            );
            assert!(
                u.iter()
                    .all(|a| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2] - 1.0).abs() < 1e-15)
            );
        }
    }
}
