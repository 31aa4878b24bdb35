// Cell list, pass 2 of 7: each particle finds its cell and counts itself in with an atomic
// add (the counts do not depend on the order). Twin: `twin::cell_count`.
@compute @workgroup_size(WG)
fn cell_count(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= params.n) {
        return;
    }
    let c = cell_of(pos[i].xyz);
    particle_cell[i] = c;
    atomicAdd(&cell_counter[c], 1u);
}
