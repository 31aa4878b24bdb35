// Cell list, pass 3 of 5: exclusive prefix sum of the counts into `cell_start`, with
// cell_start[n_cells] = N, and the counters reset to the starts (the scatter cursors).
// One workgroup of WG_SCAN threads: thread t owns a contiguous block of cells, sums it,
// the block sums are scanned in workgroup memory (Hillis–Steele), then each thread writes
// its block's running sum. Integer arithmetic, so the result is exact.
// Twin: `twin::cell_scan`.
var<workgroup> block_sum: array<u32, WG_SCAN>;

@compute @workgroup_size(WG_SCAN)
fn cell_scan(@builtin(local_invocation_id) lid: vec3<u32>) {
    let t = lid.x;
    let n_cells = params.n_cells;
    let chunk = (n_cells + WG_SCAN - 1u) / WG_SCAN;
    let begin = min(t * chunk, n_cells);
    let end = min(begin + chunk, n_cells);
    var total = 0u;
    for (var c = begin; c < end; c += 1u) {
        total += atomicLoad(&cell_counter[c]);
    }
    block_sum[t] = total;
    workgroupBarrier();
    // Inclusive Hillis–Steele scan of the block sums.
    for (var off = 1u; off < WG_SCAN; off = off * 2u) {
        var add = 0u;
        if (t >= off) {
            add = block_sum[t - off];
        }
        workgroupBarrier();
        block_sum[t] += add;
        workgroupBarrier();
    }
    var run = block_sum[t] - total;
    for (var c = begin; c < end; c += 1u) {
        let k = atomicLoad(&cell_counter[c]);
        cell_start[c] = run;
        atomicStore(&cell_counter[c], run);
        run += k;
    }
    if (t == WG_SCAN - 1u) {
        cell_start[n_cells] = block_sum[t];
    }
}
