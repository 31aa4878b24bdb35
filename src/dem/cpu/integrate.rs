//! Integration of the active set: compact window arrays, contact forces, the Verlet step.

use super::lists::Lists;
use super::{ACTIVE_MARK, CHUNK, CpuSystem, FREE};
use crate::dem::contact::{Body, dot, pair_force, sphere_pair_force};
use crate::dem::flight::{project_perp, rotate, wrap};
use rayon::prelude::*;

/// Per-window compact arrays of the active particles (local index `l`, ascending global id).
pub(super) struct Window {
    pub(super) ids: Vec<u32>,
    pub(super) x: Vec<[f64; 3]>,
    pub(super) v: Vec<[f64; 3]>,
    pub(super) f: Vec<[f64; 3]>,
    /// rods only (empty when the scene has no rods): axis, ω, torque; zeros for spheres.
    pub(super) u: Vec<[f64; 3]>,
    pub(super) w: Vec<[f64; 3]>,
    pub(super) t: Vec<[f64; 3]>,
    pub(super) is_rod: Vec<bool>,
    pub(super) disp: Vec<f64>,
    pub(super) off: Vec<u32>,
    pub(super) nbr: Vec<u32>,
    pub(super) touching: Vec<bool>,
    pub(super) gidx: Vec<u32>,
}

#[derive(Clone, Copy, Default)]
pub(super) struct ForceStats {
    pub(super) new_contacts: u64,
    pub(super) contacts: u64,
    pub(super) max_overlap: f64,
}

impl ForceStats {
    fn merge(self, o: ForceStats) -> ForceStats {
        ForceStats {
            new_contacts: self.new_contacts + o.new_contacts,
            contacts: self.contacts + o.contacts,
            max_overlap: self.max_overlap.max(o.max_overlap),
        }
    }
}

impl CpuSystem {
    /// Compact arrays of the active set, with the pairs among active particles.
    pub(super) fn gather(&mut self, lists: &Lists, ids: &[u32]) -> Window {
        let ns = self.ns;
        for (l, &i) in ids.iter().enumerate() {
            self.local[i as usize] = l as u32;
        }
        let a = ids.len();
        let mut off = Vec::with_capacity(a + 1);
        let mut nbr = Vec::new();
        let mut gidx = Vec::new();
        let mut touching = Vec::new();
        off.push(0u32);
        for &i in ids {
            let i = i as usize;
            for e in lists.off[i] as usize..lists.off[i + 1] as usize {
                let j = lists.nbr[e] as usize;
                let lj = self.local[j];
                if lj != FREE && lj != ACTIVE_MARK {
                    nbr.push(lj);
                    gidx.push(e as u32);
                    touching.push(lists.flags[e]);
                }
            }
            off.push(nbr.len() as u32);
        }
        let has_rods = !self.axis.is_empty();
        let pick = |src: &Vec<[f64; 3]>| -> Vec<[f64; 3]> {
            if !has_rods {
                return Vec::new();
            }
            ids.iter()
                .map(|&i| {
                    if i as usize >= ns {
                        src[i as usize - ns]
                    } else {
                        [0.0; 3]
                    }
                })
                .collect()
        };
        Window {
            x: ids.iter().map(|&i| self.pos[i as usize]).collect(),
            v: ids.iter().map(|&i| self.vel[i as usize]).collect(),
            f: ids.iter().map(|&i| self.force[i as usize]).collect(),
            u: pick(&self.axis),
            w: pick(&self.omega),
            t: pick(&self.torque),
            is_rod: ids.iter().map(|&i| i as usize >= ns).collect(),
            disp: vec![0.0; a],
            ids: ids.to_vec(),
            off,
            nbr,
            gidx,
            touching,
        }
    }

    #[inline(always)]
    pub(super) fn local_body(
        &self,
        ep_x: &[[f64; 3]],
        ep_v: &[[f64; 3]],
        ep_u: &[[f64; 3]],
        ep_w: &[[f64; 3]],
        is_rod: bool,
        l: usize,
    ) -> Body {
        let p = self.model.particles();
        if is_rod {
            Body::new(&p, true, ep_x[l], ep_v[l], ep_u[l], ep_w[l])
        } else {
            Body::new(&p, false, ep_x[l], ep_v[l], [0.0; 3], [0.0; 3])
        }
    }

    /// Contact force of the local pair `(lo, hi)`, `lo < hi`: force on `hi`, torques on
    /// `lo` and `hi`, overlap; `None` when not touching.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn pair(
        &self,
        x: &[[f64; 3]],
        v: &[[f64; 3]],
        u: &[[f64; 3]],
        w: &[[f64; 3]],
        is_rod: &[bool],
        lo: usize,
        hi: usize,
    ) -> Option<([f64; 3], [f64; 3], [f64; 3], f64)> {
        let b = self.model.box_len;
        if !is_rod[lo] && !is_rod[hi] {
            let c = 2.0 * self.model.sphere_radius;
            return sphere_pair_force(x[lo], v[lo], x[hi], v[hi], c, b, self.gamma_ss, self.law.k)
                .map(|(f, d)| (f, [0.0; 3], [0.0; 3], d));
        }
        let a = self.local_body(x, v, u, w, is_rod[lo], lo);
        let c = self.local_body(x, v, u, w, is_rod[hi], hi);
        pair_force(&a, &c, b, &self.law).map(|p| (p.force, p.torque_a, p.torque_b, p.overlap))
    }

    /// Forces and torques of the active set at its current positions and velocities;
    /// updates the contact flags and counts contacts that began.
    pub(super) fn forces(&self, ep: &mut Window) -> ForceStats {
        let a = ep.ids.len();
        let has_rods = !ep.u.is_empty();
        let Window {
            x,
            v,
            f,
            u,
            w,
            t,
            is_rod,
            off,
            nbr,
            touching,
            ..
        } = ep;
        let (x, v, u, w, is_rod, off, nbr) = (&*x, &*v, &*u, &*w, &*is_rod, &*off, &*nbr);
        let mut pieces = Vec::with_capacity(a.div_ceil(CHUNK));
        let (mut fr, mut tr, mut cr) = (&mut f[..], &mut t[..], &mut touching[..]);
        let mut l0 = 0;
        while l0 < a {
            let l1 = (l0 + CHUNK).min(a);
            let (fp, fq) = std::mem::take(&mut fr).split_at_mut(l1 - l0);
            fr = fq;
            let (tp, tq) = if has_rods {
                std::mem::take(&mut tr).split_at_mut(l1 - l0)
            } else {
                (&mut [][..], &mut [][..])
            };
            tr = tq;
            let (cp, cq) = std::mem::take(&mut cr).split_at_mut((off[l1] - off[l0]) as usize);
            cr = cq;
            pieces.push((l0, l1, fp, tp, cp));
            l0 = l1;
        }
        let work = |(l0, l1, fp, tp, cp): (
            usize,
            usize,
            &mut [[f64; 3]],
            &mut [[f64; 3]],
            &mut [bool],
        )|
         -> ForceStats {
            let mut st = ForceStats::default();
            let base = off[l0] as usize;
            for l in l0..l1 {
                let mut fi = [0.0; 3];
                let mut ti = [0.0; 3];
                for e in off[l] as usize..off[l + 1] as usize {
                    let m = nbr[e] as usize;
                    let i_lo = l < m;
                    let (lo, hi) = if i_lo { (l, m) } else { (m, l) };
                    match self.pair(x, v, u, w, is_rod, lo, hi) {
                        Some((fo, ta, tb, d)) => {
                            if i_lo {
                                st.contacts += 1;
                                if !cp[e - base] {
                                    st.new_contacts += 1;
                                }
                                fi[0] -= fo[0];
                                fi[1] -= fo[1];
                                fi[2] -= fo[2];
                                ti[0] += ta[0];
                                ti[1] += ta[1];
                                ti[2] += ta[2];
                            } else {
                                fi[0] += fo[0];
                                fi[1] += fo[1];
                                fi[2] += fo[2];
                                ti[0] += tb[0];
                                ti[1] += tb[1];
                                ti[2] += tb[2];
                            }
                            cp[e - base] = true;
                            st.max_overlap = st.max_overlap.max(d);
                        }
                        None => cp[e - base] = false,
                    }
                }
                fp[l - l0] = fi;
                if has_rods {
                    tp[l - l0] = ti;
                }
            }
            st
        };
        let parts: Vec<ForceStats> = if a >= self.par_min.0 {
            pieces.into_par_iter().map(work).collect()
        } else {
            pieces.into_iter().map(work).collect()
        };
        parts
            .into_iter()
            .fold(ForceStats::default(), ForceStats::merge)
    }

    /// One velocity-Verlet step of the active set.
    pub(super) fn one_step(&self, ep: &mut Window, dt: f64, lh: f64) -> ForceStats {
        let b = self.model.box_len;
        let hdt = 0.5 * dt;
        let hi = 0.5 * dt * self.law.inv_inertia;
        let par = ep.ids.len() >= self.par_min.0;
        let has_rods = !ep.u.is_empty();
        {
            let kd = |(((x, v), f), d): (((&mut [f64; 3], &mut [f64; 3]), &[f64; 3]), &mut f64)| {
                for c in 0..3 {
                    v[c] += f[c] * hdt;
                    x[c] += v[c] * dt;
                }
                wrap(x, b);
                *d += dot(*v, *v).sqrt() * dt;
            };
            let it = (ep.x.iter_mut().zip(ep.v.iter_mut()))
                .zip(ep.f.iter())
                .zip(ep.disp.iter_mut());
            if par {
                ep.x.par_iter_mut()
                    .zip(ep.v.par_iter_mut())
                    .zip(ep.f.par_iter())
                    .zip(ep.disp.par_iter_mut())
                    .with_min_len(CHUNK)
                    .for_each(kd);
            } else {
                it.for_each(kd);
            }
        }
        if has_rods {
            let rk = |((((u, w), t), d), r): (
                (((&mut [f64; 3], &mut [f64; 3]), &[f64; 3]), &mut f64),
                &bool,
            )| {
                if *r {
                    for c in 0..3 {
                        w[c] += t[c] * hi;
                    }
                    project_perp(w, *u);
                    *u = rotate(*u, *w, dt);
                    *d += lh * dot(*w, *w).sqrt() * dt;
                }
            };
            if par {
                ep.u.par_iter_mut()
                    .zip(ep.w.par_iter_mut())
                    .zip(ep.t.par_iter())
                    .zip(ep.disp.par_iter_mut())
                    .zip(ep.is_rod.par_iter())
                    .with_min_len(CHUNK)
                    .for_each(rk);
            } else {
                ep.u.iter_mut()
                    .zip(ep.w.iter_mut())
                    .zip(ep.t.iter())
                    .zip(ep.disp.iter_mut())
                    .zip(ep.is_rod.iter())
                    .for_each(rk);
            }
        }
        let fs = self.forces(ep);
        let k = |(v, f): (&mut [f64; 3], &[f64; 3])| {
            for c in 0..3 {
                v[c] += f[c] * hdt;
            }
        };
        if par {
            ep.v.par_iter_mut()
                .zip(ep.f.par_iter())
                .with_min_len(CHUNK)
                .for_each(k);
        } else {
            ep.v.iter_mut().zip(ep.f.iter()).for_each(k);
        }
        if has_rods {
            let rk = |(((w, t), u), r): (((&mut [f64; 3], &[f64; 3]), &[f64; 3]), &bool)| {
                if *r {
                    for c in 0..3 {
                        w[c] += t[c] * hi;
                    }
                    project_perp(w, *u);
                }
            };
            if par {
                ep.w.par_iter_mut()
                    .zip(ep.t.par_iter())
                    .zip(ep.u.par_iter())
                    .zip(ep.is_rod.par_iter())
                    .with_min_len(CHUNK)
                    .for_each(rk);
            } else {
                ep.w.iter_mut()
                    .zip(ep.t.iter())
                    .zip(ep.u.iter())
                    .zip(ep.is_rod.iter())
                    .for_each(rk);
            }
        }
        fs
    }
}
