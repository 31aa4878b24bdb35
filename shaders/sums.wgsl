// Reductions for the observables (`Sums` of src/dem/state.rs), in f32 per workgroup of
// WG_SUMS particles by a fixed binary tree; the host adds the workgroup partials in f64 in
// workgroup order. Per particle: m v^2 (m = 1) into the sphere or rod sum, I w^2 for rods,
// the momentum v, the particle's largest overlap (force.w) and its contacts with higher
// indices (each pair counted once). It also harvests the health counters (binding 14:
// contacts begun, peak overlap since the last harvest) and zeroes them, so every begun
// contact and every overlap is counted once however often `sums` runs.
// Twin: `twin::sums`.
var<workgroup> red_a: array<vec4<f32>, WG_SUMS>;
var<workgroup> red_b: array<vec4<f32>, WG_SUMS>;
var<workgroup> red_c: array<u32, WG_SUMS>;
var<workgroup> red_h: array<vec2<u32>, WG_SUMS>;

@compute @workgroup_size(WG_SUMS)
fn sums(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(local_invocation_id) lid: vec3<u32>,
        @builtin(workgroup_id) wid: vec3<u32>) {
    let i = gid.x;
    let t = lid.x;
    var a = vec4<f32>(0.0);
    var b = vec4<f32>(0.0);
    var c = 0u;
    var h = vec2<u32>(0u);
    if (i < params.n) {
        let v = vel[i].xyz;
        let v2 = dot(v, v);
        if (HAS_RODS && i >= params.n_spheres) {
            let w = omega[i - params.n_spheres].xyz;
            a.y = v2;
            a.z = dot(w, w) * params.inertia;
        } else {
            a.x = v2;
        }
        a.w = force[i].w;
        b = vec4<f32>(v, 0.0);
        c = contact_count[i];
        h = health[i];
        health[i] = vec2<u32>(0u);
    }
    red_a[t] = a;
    red_b[t] = b;
    red_c[t] = c;
    red_h[t] = h;
    workgroupBarrier();
    for (var half = WG_SUMS / 2u; half > 0u; half = half / 2u) {
        if (t < half) {
            let p = red_a[t];
            let q = red_a[t + half];
            red_a[t] = vec4<f32>(p.xyz + q.xyz, max(p.w, q.w));
            red_b[t] = red_b[t] + red_b[t + half];
            red_c[t] = red_c[t] + red_c[t + half];
            let g = red_h[t];
            let k = red_h[t + half];
            red_h[t] = vec2<u32>(g.x + k.x, max(g.y, k.y));
        }
        workgroupBarrier();
    }
    if (t == 0u) {
        partials[3u * wid.x] = red_a[0];
        partials[3u * wid.x + 1u] = vec4<f32>(red_b[0].xyz, bitcast<f32>(red_c[0]));
        partials[3u * wid.x + 2u] = vec4<f32>(bitcast<f32>(red_h[0].x), bitcast<f32>(red_h[0].y), 0.0, 0.0);
    }
}
