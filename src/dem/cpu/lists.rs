//! Cell list and Verlet lists of an epoch.

use super::{CHUNK, CpuSystem};
use crate::dem::contact::{dot, pair_force, sphere_pair_force};
use crate::dem::scene::contact_range;
use crate::geometry::Rod;
use rayon::prelude::*;

/// Verlet lists of one epoch (global indices, CSR over all particles).
pub(super) struct Lists {
    pub(super) off: Vec<u32>,
    pub(super) nbr: Vec<u32>,
    /// Owner `i` of each entry `(i → j)`.
    pub(super) owner: Vec<u32>,
    /// Index of the reverse entry `(j → i)`.
    pub(super) twin: Vec<u32>,
    pub(super) flags: Vec<bool>,
    pub(super) listed: Vec<u32>,
}

impl CpuSystem {
    /// Verlet lists of all pairs whose surfaces are closer than the skin, at the current
    /// positions (sorted by partner index), with their contact flags.
    pub(super) fn build_lists(&mut self) -> Lists {
        let n = self.pos.len();
        let ns = self.ns;
        let b = self.model.box_len;
        let nr = n - ns;
        let rod = Rod {
            xi: 1.0,
            radius: self.model.rod_radius,
            length: 2.0 * self.model.rod_half_length,
            inertia: self.model.rod_inertia,
        };
        let cut = contact_range(ns, nr, &rod) + self.skin;
        let nc_max = (b / cut).floor() as usize;
        // about one cell per particle or more: few candidates, cheap empty cells
        let nc_n = (2.0 * (n as f64).cbrt()).round().max(3.0) as usize;
        let nc = nc_max.min(nc_n);
        let par = n >= self.par_min.1;
        // forward neighbours (j > i) of every particle
        let pairs: Vec<(u32, u32)> = if nc < 3 {
            let mut out = Vec::new();
            for i in 0..n {
                for j in i + 1..n {
                    if self.listed_near(i, j) {
                        out.push((i as u32, j as u32));
                    }
                }
            }
            out
        } else {
            let cell_of = |x: &[f64; 3]| -> usize {
                let f = |c: f64| (((c / b) * nc as f64) as usize).min(nc - 1);
                (f(x[0]) * nc + f(x[1])) * nc + f(x[2])
            };
            let cells: Vec<u32> = self.pos.iter().map(|x| cell_of(x) as u32).collect();
            let mut start = vec![0u32; nc * nc * nc + 1];
            for &c in &cells {
                start[c as usize + 1] += 1;
            }
            for c in 0..nc * nc * nc {
                start[c + 1] += start[c];
            }
            let mut fill = start.clone();
            let mut sorted = vec![0u32; n];
            for (i, &c) in cells.iter().enumerate() {
                sorted[fill[c as usize] as usize] = i as u32;
                fill[c as usize] += 1;
            }
            let around = |c: usize| -> [usize; 3] {
                [
                    if c == 0 { nc - 1 } else { c - 1 },
                    c,
                    if c + 1 == nc { 0 } else { c + 1 },
                ]
            };
            let search = |i: usize, out: &mut Vec<(u32, u32)>| {
                let c = cells[i] as usize;
                let (xs, ys, zs) = (around(c / (nc * nc)), around((c / nc) % nc), around(c % nc));
                for &cx in &xs {
                    for &cy in &ys {
                        let row = (cx * nc + cy) * nc;
                        for &cz in &zs {
                            let k = row + cz;
                            for &j in &sorted[start[k] as usize..start[k + 1] as usize] {
                                let j = j as usize;
                                if j > i && self.listed_near(i, j) {
                                    out.push((i as u32, j as u32));
                                }
                            }
                        }
                    }
                }
            };
            if par {
                let parts: Vec<Vec<(u32, u32)>> = (0..n.div_ceil(CHUNK))
                    .into_par_iter()
                    .map(|c| {
                        let mut out = Vec::new();
                        for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                            search(i, &mut out);
                        }
                        out
                    })
                    .collect();
                parts.concat()
            } else {
                let mut out = Vec::new();
                for i in 0..n {
                    search(i, &mut out);
                }
                out
            }
        };
        // symmetric CSR, each list sorted by partner index
        let mut deg = vec![0u32; n + 1];
        for &(i, j) in &pairs {
            deg[i as usize + 1] += 1;
            deg[j as usize + 1] += 1;
        }
        for i in 0..n {
            deg[i + 1] += deg[i];
        }
        let off = deg;
        let mut fillp: Vec<u32> = off[..n].to_vec();
        let mut nbr = vec![0u32; off[n] as usize];
        for &(i, j) in &pairs {
            nbr[fillp[i as usize] as usize] = j;
            fillp[i as usize] += 1;
            nbr[fillp[j as usize] as usize] = i;
            fillp[j as usize] += 1;
        }
        let mut listed = Vec::new();
        for i in 0..n {
            let (o0, o1) = (off[i] as usize, off[i + 1] as usize);
            if o1 > o0 {
                nbr[o0..o1].sort_unstable();
                listed.push(i as u32);
            }
        }
        let mut owner = vec![0u32; nbr.len()];
        let mut twin = vec![0u32; nbr.len()];
        for &i in &listed {
            let i = i as usize;
            for e in off[i] as usize..off[i + 1] as usize {
                owner[e] = i as u32;
                let j = nbr[e] as usize;
                let (o0, o1) = (off[j] as usize, off[j + 1] as usize);
                let p = nbr[o0..o1]
                    .binary_search(&(i as u32))
                    .expect("Verlet lists are symmetric");
                twin[e] = (o0 + p) as u32;
            }
        }
        // contact flags from the current geometry (= that of the last force evaluation)
        let mut flags = vec![false; nbr.len()];
        for &i in &listed {
            let i = i as usize;
            for e in off[i] as usize..off[i + 1] as usize {
                let j = nbr[e] as usize;
                if j < i {
                    continue;
                }
                let (a, c) = (self.body_global(i), self.body_global(j));
                let t = if !a.rod && !c.rod {
                    sphere_pair_force(
                        a.x,
                        a.v,
                        c.x,
                        c.v,
                        2.0 * self.model.sphere_radius,
                        b,
                        self.gamma_ss,
                        self.law.k,
                    )
                    .is_some()
                } else {
                    pair_force(&a, &c, b, &self.law).is_some()
                };
                flags[e] = t;
                flags[twin[e] as usize] = t;
            }
        }
        Lists {
            off,
            nbr,
            owner,
            twin,
            flags,
            listed,
        }
    }

    /// Is the pair (i, j) within the skin (surface gap < s)? Exact segment distance.
    #[inline]
    pub(super) fn listed_near(&self, i: usize, j: usize) -> bool {
        let ns = self.ns;
        let b = self.model.box_len;
        let d = crate::dem::contact::min_image(self.pos[i], self.pos[j], b);
        let r2 = dot(d, d);
        let kind = (i >= ns) as usize + (j >= ns) as usize;
        let reach = self.reach[kind] + self.skin;
        if r2 >= reach * reach {
            return false;
        }
        if kind == 0 {
            return true;
        }
        let bi = self.body_global(i);
        let bj = self.body_global(j);
        let g = crate::dem::contact::geometry(&bi, &bj, b);
        g.dist < bi.radius + bj.radius + self.skin
    }
}
