// Cell list, pass 5 of 7: prefix sum, phase 3 of 3. Adds each block's offset to its cells'
// starts, sets the scatter cursors to the starts, and writes cell_start[n_cells] = N.
// One thread per cell. Twin: `twin::cell_scan_add`.
@compute @workgroup_size(WG)
fn cell_scan_add(@builtin(global_invocation_id) gid: vec3<u32>) {
    let c = gid.x;
    if (c >= params.n_cells) {
        return;
    }
    let start = cell_start[c] + block_sums[c / WG_SCAN];
    cell_start[c] = start;
    atomicStore(&cell_counter[c], start);
    if (c == 0u) {
        let n_blocks = (params.n_cells + WG_SCAN - 1u) / WG_SCAN;
        cell_start[params.n_cells] = block_sums[n_blocks];
    }
}
