// Cell list, pass 1 of 7: zero the per-cell counters. One thread per cell.
// Twin: `twin::cell_clear`.
@compute @workgroup_size(WG)
fn cell_clear(@builtin(global_invocation_id) gid: vec3<u32>) {
    let c = gid.x;
    if (c >= params.n_cells) {
        return;
    }
    atomicStore(&cell_counter[c], 0u);
}
