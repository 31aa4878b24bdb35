//! Extended-XYZ snapshots (readable by OVITO): one frame per file with the periodic cell,
//! species, position, velocity, orientation quaternion and shape of every particle.

use crate::dem::state::{Model, State};
use std::fmt::Write;

/// Quaternion `(x, y, z, w)` of the rotation taking `ẑ` to the unit vector `u`.
pub fn quaternion_z_to(u: [f64; 3]) -> [f64; 4] {
    // q = (ẑ × u, 1 + ẑ·u) normalised; antiparallel case: rotate by π about x.
    let w = 1.0 + u[2];
    if w < 1e-12 {
        return [1.0, 0.0, 0.0, 0.0];
    }
    let q = [-u[1], u[0], 0.0, w];
    let n = (q[0] * q[0] + q[1] * q[1] + q[3] * q[3]).sqrt();
    [q[0] / n, q[1] / n, 0.0, q[3] / n]
}

/// One extended-XYZ frame. Physical velocities (`v_sim / C`); lengths in `d`. Shape column:
/// radius and half-length of the core segment (spheres: `σ, 0`), aspherical shape for OVITO
/// as the semi-axes `(R, R, R + L)` of the enclosing ellipsoid.
pub fn extended_xyz(s: &State, m: &Model, time: f64, scale: f64) -> String {
    let b = m.box_len;
    let mut out = String::new();
    let _ = writeln!(out, "{}", s.len());
    let _ = writeln!(
        out,
        "Lattice=\"{b} 0 0 0 {b} 0 0 0 {b}\" Origin=\"0 0 0\" pbc=\"T T T\" Time={time:e} Properties=species:S:1:pos:R:3:velo:R:3:orientation:R:4:aspherical_shape:R:3:radius:R:1"
    );
    for i in 0..s.len() {
        let x = s.pos[i];
        let v = s.vel[i];
        let (sp, q, sh, r) = if i >= s.n_spheres {
            let u = s.axis[i - s.n_spheres];
            let r = m.rod_radius;
            ("R", quaternion_z_to(u), [r, r, r + m.rod_half_length], r)
        } else {
            let r = m.sphere_radius;
            ("S", [0.0, 0.0, 0.0, 1.0], [r, r, r], r)
        };
        let _ = writeln!(
            out,
            "{sp} {:.9} {:.9} {:.9} {:.6e} {:.6e} {:.6e} {:.9} {:.9} {:.9} {:.9} {} {} {} {}",
            x[0],
            x[1],
            x[2],
            v[0] / scale,
            v[1] / scale,
            v[2] / scale,
            q[0],
            q[1],
            q[2],
            q[3],
            sh[0],
            sh[1],
            sh[2],
            r
        );
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn quaternion_rotates_z_onto_the_axis() {
        for u in [
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0],
            [0.0, 0.6, 0.8],
            [0.0, 0.0, -1.0],
            [0.48, -0.6, 0.64],
        ] {
            let [x, y, z, w] = super::quaternion_z_to(u);
            // rotate ẑ: R(q) ẑ = (2(xz + wy), 2(yz − wx), 1 − 2(x² + y²))
            let r = [
                2.0 * (x * z + w * y),
                2.0 * (y * z - w * x),
                1.0 - 2.0 * (x * x + y * y),
            ];
            for c in 0..3 {
                assert!((r[c] - u[c]).abs() < 1e-12, "{u:?} -> {r:?}");
            }
        }
    }
}
