// Velocity rescaling of the homogeneous cooling state (theory notes §7, src/theory/notes/simulation.md): v <- c v and, for
// rods, omega <- c omega, with c = params.scale. Twin: `twin::rescale`.
@compute @workgroup_size(WG)
fn rescale(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= params.n) {
        return;
    }
    let c = params.scale;
    vel[i] = vec4<f32>(vel[i].xyz * c, 0.0);
    if (HAS_RODS) {
        if (i >= params.n_spheres) {
            let k = i - params.n_spheres;
            omega[k] = vec4<f32>(omega[k].xyz * c, 0.0);
        }
    }
}
