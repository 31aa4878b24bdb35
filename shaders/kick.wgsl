// Velocity Verlet, second half: half kick with the new forces (`half_kick` in
// common.wgsl). Twin: `twin::kick`.
@compute @workgroup_size(WG)
fn kick(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= params.n) {
        return;
    }
    half_kick(i);
}
