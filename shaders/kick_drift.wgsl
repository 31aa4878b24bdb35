// Velocity Verlet, first half: half kick (`half_kick` in common.wgsl), then drift
// x += v dt in fixed point (the step rounded to the nearest unit B/2^32; the wrapping u32
// add is the periodic wrap), and for rods
// u <- u rotated about omega by |omega| dt (Rodrigues), renormalised.
// Twin: `twin::kick_drift`.

// (`rotate_axis` is in common.wgsl: `forces` also uses it.)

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
