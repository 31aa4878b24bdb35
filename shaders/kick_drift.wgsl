// Velocity Verlet, first half: half kick (`half_kick` in common.wgsl), then drift
// x += v dt in fixed point (the step rounded to the nearest unit B/2^32; the wrapping u32
// add is the periodic wrap), and for rods
// u <- u rotated about omega by |omega| dt (Rodrigues), renormalised.
// Twin: `twin::kick_drift`.

// Rodrigues with w = omega dt, th = |w|: u' = u + (sin th/th) (w x u)
// + ((1 - cos th)/th^2) (w x (w x u)). For th^2 < 1/16 both coefficients come from their
// Taylor series to th^6 (truncation < 1e-9, below f32 round-off), which avoids the
// loosely specified precision of GPU sin/cos at the small angles of every step.
fn rotate_axis(u: vec3<f32>, w: vec3<f32>) -> vec3<f32> {
    let th2 = dot(w, w);
    var sa = 0.0;
    var cb = 0.0;
    if (th2 < 0.0625) {
        sa = 1.0 - th2 * 0.16666667 * (1.0 - th2 * 0.05 * (1.0 - th2 * 0.023809524));
        cb = 0.5 * (1.0 - th2 * 0.083333333 * (1.0 - th2 * 0.033333333 * (1.0 - th2 * 0.017857143)));
    } else {
        let th = sqrt(th2);
        sa = sin(th) / th;
        cb = (1.0 - cos(th)) / th2;
    }
    let wxu = cross(w, u);
    let r = u + sa * wxu + cb * cross(w, wxu);
    return r * inverseSqrt(dot(r, r));
}

@compute @workgroup_size(WG)
fn kick_drift(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= params.n) {
        return;
    }
    half_kick(i);
    // |v dt| < B/2, so the step fits an i32.
    let step = vec3<i32>(round(vel[i].xyz * params.drift_units));
    pos[i] = vec4<u32>(pos[i].xyz + bitcast<vec3<u32>>(step), 0u);
    if (HAS_RODS) {
        if (i >= params.n_spheres) {
            let k = i - params.n_spheres;
            axis[k] = vec4<f32>(rotate_axis(axis[k].xyz, omega[k].xyz * params.dt), 0.0);
        }
    }
}
