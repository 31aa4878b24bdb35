// Cell list, pass 3 of 7: prefix sum of the cell counts, phase 1 of 3. Each workgroup
// scans its block of WG_SCAN cells in workgroup memory (Hillis–Steele, inclusive), writes
// the block-local exclusive prefix to `cell_start` and the block total to `block_sums`.
// Integer arithmetic: exact. Twin: `twin::cell_scan`.
var<workgroup> scan_tmp: array<u32, WG_SCAN>;

@compute @workgroup_size(WG_SCAN)
fn cell_scan(@builtin(global_invocation_id) gid: vec3<u32>,
             @builtin(local_invocation_id) lid: vec3<u32>,
             @builtin(workgroup_id) wid: vec3<u32>) {
    let c = gid.x;
    let t = lid.x;
    var k = 0u;
    if (c < params.n_cells) {
        k = atomicLoad(&cell_counter[c]);
    }
    scan_tmp[t] = k;
    workgroupBarrier();
    for (var off = 1u; off < WG_SCAN; off = off * 2u) {
        var add = 0u;
        if (t >= off) {
            add = scan_tmp[t - off];
        }
        workgroupBarrier();
        scan_tmp[t] += add;
        workgroupBarrier();
    }
    if (c < params.n_cells) {
        cell_start[c] = scan_tmp[t] - k;
    }
    if (t == WG_SCAN - 1u) {
        block_sums[wid.x] = scan_tmp[t];
    }
}
