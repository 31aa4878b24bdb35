// Cell list, pass 6 of 7: each particle takes a slot of its cell with an atomic add on the
// cursor. The order within a cell depends on thread timing; `cell_sort` fixes it.
// Twin: `twin::cell_scatter`.
@compute @workgroup_size(WG)
fn cell_scatter(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= params.n) {
        return;
    }
    let slot = atomicAdd(&cell_counter[particle_cell[i]], 1u);
    cell_particles[slot] = i;
}
