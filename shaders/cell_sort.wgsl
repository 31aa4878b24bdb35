// Cell list, pass 7 of 7: insertion sort of each cell's particle indices, so that the
// force gather sums partners in a fixed order and a run is reproducible bit for bit.
// Cells hold a handful of particles in a dilute gas. One thread per cell.
// Twin: `twin::cell_sort`.
@compute @workgroup_size(WG)
fn cell_sort(@builtin(global_invocation_id) gid: vec3<u32>) {
    let c = gid.x;
    if (c >= params.n_cells) {
        return;
    }
    let begin = cell_start[c];
    let end = cell_start[c + 1u];
    for (var a = begin + 1u; a < end; a += 1u) {
        let key = cell_particles[a];
        var b = a;
        while (b > begin && cell_particles[b - 1u] > key) {
            cell_particles[b] = cell_particles[b - 1u];
            b -= 1u;
        }
        cell_particles[b] = key;
    }
}
