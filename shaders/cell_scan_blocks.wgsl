// Cell list, pass 4 of 7: prefix sum, phase 2 of 3. One workgroup turns the block totals
// into their exclusive prefix (block_sums[n_blocks] = N): thread t owns a contiguous run of
// blocks, the run totals are scanned in workgroup memory, then each thread writes its
// run's prefixes. Exact. Twin: `twin::cell_scan_blocks`.
var<workgroup> run_sum: array<u32, WG_SCAN>;

@compute @workgroup_size(WG_SCAN)
fn cell_scan_blocks(@builtin(local_invocation_id) lid: vec3<u32>) {
    let t = lid.x;
    let n_blocks = (params.n_cells + WG_SCAN - 1u) / WG_SCAN;
    let chunk = (n_blocks + WG_SCAN - 1u) / WG_SCAN;
    let begin = min(t * chunk, n_blocks);
    let end = min(begin + chunk, n_blocks);
    var total = 0u;
    for (var b = begin; b < end; b += 1u) {
        total += block_sums[b];
    }
    run_sum[t] = total;
    workgroupBarrier();
    for (var off = 1u; off < WG_SCAN; off = off * 2u) {
        var add = 0u;
        if (t >= off) {
            add = run_sum[t - off];
        }
        workgroupBarrier();
        run_sum[t] += add;
        workgroupBarrier();
    }
    var run = run_sum[t] - total;
    for (var b = begin; b < end; b += 1u) {
        let k = block_sums[b];
        block_sums[b] = run;
        run += k;
    }
    if (t == WG_SCAN - 1u) {
        block_sums[n_blocks] = run_sum[t];
    }
}
