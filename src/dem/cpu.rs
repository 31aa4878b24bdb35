//! The CPU backend: the model contract of [`crate::dem`] in f64 with rayon.
//!
//! # Algorithm
//! Velocity Verlet exactly as in the contract: half kick, drift (wrap), rotation of the
//! axis about `ω̂` by `|ω|Δt` (Rodrigues, renormalised), new forces, half kick, with
//! `ω ← ω − (ω·u)u` after each kick. The dashpot sees the velocities available when the
//! forces are evaluated, i.e. the half-step velocities `v(t + Δt/2)`.
//!
//! The gas is dilute, so most particles fly freely most of the time. Work is organised in
//! *epochs*: at the start of an epoch a cell list (cells at least as large as the contact
//! range plus the skin `s`) yields the Verlet lists of all pairs whose surfaces are closer
//! than `s`. Particles with an empty list cannot touch anything while every particle has
//! moved less than `s/2`, so during the epoch only the *active* particles (those with a
//! neighbour) are integrated step by step, in compact local arrays; a free particle's
//! force is zero, and its exact Verlet trajectory over `k` steps is the free flight
//! `x += v kΔt`, `u` rotated by `|ω| kΔt` about the fixed `ω̂`, applied once at the end of
//! the epoch. The epoch ends when `2 · max(displacement bound) ≥ s/2` (displacement bound of
//! a particle: Σ (|v| + L|ω|) Δt over the steps, a bound on the motion of every point of its
//! core segment); the other half of the skin guards against one step's motion
//! (`v Δt < s/4`, i.e. speeds below about `160 d √(T(0)/m)` at the default step, far
//! beyond anything the overlap check lets through). Every `step(n)` call starts a new epoch
//! and ends synchronised.
//!
//! # Determinism
//! Each particle gathers its own force from its neighbour list, sorted by particle index,
//! and each pair is evaluated with the lower index first (so the force on the partner is the
//! exact negative). Pairs not in contact contribute nothing, so the result does not depend
//! on how the lists were built. Reductions run over fixed-size chunks in a fixed order.
//! Hence the numbers are bitwise identical for any rayon thread count, and a run that
//! restarts from a checkpoint written after a `step(n)` call reproduces the uninterrupted
//! run bitwise when it makes the same `step(n)` calls.

use crate::dem::contact::{Body, ContactLaw, cross, dot, pair_force, sphere_pair_force};
use crate::dem::scene::contact_range;
use crate::dem::state::{Model, State, Sums};
use crate::error::{HaffError, Result};
use crate::geometry::Rod;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Fixed chunk length of the reductions and of the parallel loops (independent of the
/// thread count, so sums are formed in the same order always).
const CHUNK: usize = 1024;
/// Active sets smaller than this are stepped on one thread (the work would not pay for
/// the synchronisation); the arithmetic is the same either way.
const PAR_MIN_ACTIVE: usize = 4096;
const FREE: u32 = u32::MAX;

/// Counters of the work done (for benchmarks and the run report).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct CpuStats {
    /// Neighbour-list builds (epochs).
    pub epochs: u64,
    /// Time steps taken.
    pub steps: u64,
    /// Σ over steps of the number of particles integrated step by step.
    pub active_particle_steps: u64,
}

/// The exact internal state of the CPU backend, for checkpoints: the state, the forces of
/// the last evaluation (they enter the next half kick), the collision counter. Floats are
/// stored as IEEE bit patterns so that a resumed run is bitwise identical.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CpuCheckpoint {
    /// Number of spheres.
    pub n_spheres: usize,
    /// `pos`, `vel`, `force` per particle; `axis`, `omega`, `torque` per rod, as bits.
    pub pos: Vec<[u64; 3]>,
    /// Velocities (bits).
    pub vel: Vec<[u64; 3]>,
    /// Forces of the last evaluation (bits).
    pub force: Vec<[u64; 3]>,
    /// Rod axes (bits).
    pub axis: Vec<[u64; 3]>,
    /// Rod angular velocities (bits).
    pub omega: Vec<[u64; 3]>,
    /// Rod torques of the last evaluation (bits).
    pub torque: Vec<[u64; 3]>,
    /// Collisions so far.
    pub collisions: u64,
    /// Contacts and largest overlap at the last evaluation (bits).
    pub last_contacts: u64,
    /// Largest overlap at the last evaluation (bits).
    pub last_max_overlap: u64,
}

fn to_bits(v: &[[f64; 3]]) -> Vec<[u64; 3]> {
    v.iter()
        .map(|a| [a[0].to_bits(), a[1].to_bits(), a[2].to_bits()])
        .collect()
}
fn from_bits(v: &[[u64; 3]]) -> Vec<[f64; 3]> {
    v.iter()
        .map(|a| {
            [
                f64::from_bits(a[0]),
                f64::from_bits(a[1]),
                f64::from_bits(a[2]),
            ]
        })
        .collect()
}

/// The CPU system (f64, rayon).
#[derive(Debug, Clone)]
pub struct CpuSystem {
    model: Model,
    law: ContactLaw,
    ns: usize,
    pos: Vec<[f64; 3]>,
    vel: Vec<[f64; 3]>,
    force: Vec<[f64; 3]>,
    axis: Vec<[f64; 3]>,
    omega: Vec<[f64; 3]>,
    torque: Vec<[f64; 3]>,
    skin: f64,
    /// `2σ`, `σ + r + L`, `2r + 2L`: centre-distance reach of SS, RS, RR contacts.
    reach: [f64; 3],
    gamma_ss: f64,
    collisions: u64,
    last_contacts: u64,
    last_max_overlap: f64,
    peak_overlap: f64,
    local: Vec<u32>,
    stats: CpuStats,
}

/// Per-epoch compact arrays of the active particles (local index `l`, ascending global id).
struct Epoch {
    ids: Vec<u32>,
    x: Vec<[f64; 3]>,
    v: Vec<[f64; 3]>,
    f: Vec<[f64; 3]>,
    /// rods only (empty when the scene has no rods): axis, ω, torque; zeros for spheres.
    u: Vec<[f64; 3]>,
    w: Vec<[f64; 3]>,
    t: Vec<[f64; 3]>,
    is_rod: Vec<bool>,
    disp: Vec<f64>,
    off: Vec<u32>,
    nbr: Vec<u32>,
    touching: Vec<bool>,
    free_speed: f64,
}

#[derive(Clone, Copy, Default)]
struct ForceStats {
    new_contacts: u64,
    contacts: u64,
    max_overlap: f64,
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

#[inline(always)]
fn rotate(u: [f64; 3], w: [f64; 3], h: f64) -> [f64; 3] {
    let wn = dot(w, w).sqrt();
    let phi = wn * h;
    if phi == 0.0 {
        return u;
    }
    let k = [w[0] / wn, w[1] / wn, w[2] / wn];
    let (s, c) = phi.sin_cos();
    let kxu = cross(k, u);
    let ku = dot(k, u) * (1.0 - c);
    let r = [
        u[0] * c + kxu[0] * s + k[0] * ku,
        u[1] * c + kxu[1] * s + k[1] * ku,
        u[2] * c + kxu[2] * s + k[2] * ku,
    ];
    let n = dot(r, r).sqrt();
    [r[0] / n, r[1] / n, r[2] / n]
}

#[inline(always)]
fn project_perp(w: &mut [f64; 3], u: [f64; 3]) {
    let p = dot(*w, u);
    w[0] -= p * u[0];
    w[1] -= p * u[1];
    w[2] -= p * u[2];
}

#[inline(always)]
fn wrap(x: &mut [f64; 3], b: f64) {
    for c in x.iter_mut() {
        if *c >= b {
            *c -= b;
        } else if *c < 0.0 {
            *c += b;
        }
    }
}

impl CpuSystem {
    /// A CPU system for `model` starting from `state`, with Verlet skin `skin` (units of
    /// `d`). Forces are evaluated once at the start (with the given velocities).
    pub fn new(model: &Model, state: &State, skin: f64) -> Result<Self> {
        let n = state.len();
        let nr = state.n_rods();
        let ns = state.n_spheres;
        if ns + nr != n || state.vel.len() != n || state.omega.len() != nr {
            return Err(HaffError::Numerical(
                "inconsistent DEM state: array lengths differ".into(),
            ));
        }
        let mut s = Self::bare(model, ns, skin);
        s.pos = state.pos.clone();
        s.vel = state.vel.clone();
        s.axis = state.axis.clone();
        s.omega = state.omega.clone();
        s.force = vec![[0.0; 3]; n];
        s.torque = vec![[0.0; 3]; nr];
        s.local = vec![FREE; n];
        let mut ep = s.build_epoch();
        let fs = s.forces(&mut ep);
        s.last_contacts = fs.contacts;
        s.last_max_overlap = fs.max_overlap;
        s.peak_overlap = fs.max_overlap;
        s.scatter(&ep);
        Ok(s)
    }

    fn bare(model: &Model, ns: usize, skin: f64) -> Self {
        let (sg, r, l) = (model.sphere_radius, model.rod_radius, model.rod_half_length);
        let law = ContactLaw::new(model);
        CpuSystem {
            model: *model,
            law,
            ns,
            pos: vec![],
            vel: vec![],
            force: vec![],
            axis: vec![],
            omega: vec![],
            torque: vec![],
            skin,
            reach: [2.0 * sg, sg + r + l, 2.0 * (r + l)],
            gamma_ss: (law.gamma_coef / 2.0).sqrt(),
            collisions: 0,
            last_contacts: 0,
            last_max_overlap: 0.0,
            peak_overlap: 0.0,
            local: vec![],
            stats: CpuStats::default(),
        }
        .with_reduced_ss()
    }

    fn with_reduced_ss(mut self) -> Self {
        if self.law.reduced_mass {
            self.gamma_ss = self.law.gamma_reduced;
        }
        self
    }

    /// Restore from a checkpoint (bitwise).
    pub fn from_checkpoint(model: &Model, c: &CpuCheckpoint, skin: f64) -> Result<Self> {
        let mut s = Self::bare(model, c.n_spheres, skin);
        s.pos = from_bits(&c.pos);
        s.vel = from_bits(&c.vel);
        s.force = from_bits(&c.force);
        s.axis = from_bits(&c.axis);
        s.omega = from_bits(&c.omega);
        s.torque = from_bits(&c.torque);
        if s.vel.len() != s.pos.len()
            || s.force.len() != s.pos.len()
            || s.omega.len() != s.axis.len()
            || s.torque.len() != s.axis.len()
        {
            return Err(HaffError::Numerical(
                "corrupt checkpoint: array lengths differ".into(),
            ));
        }
        s.collisions = c.collisions;
        s.last_contacts = c.last_contacts;
        s.last_max_overlap = f64::from_bits(c.last_max_overlap);
        s.peak_overlap = s.last_max_overlap;
        s.local = vec![FREE; s.pos.len()];
        Ok(s)
    }

    /// The exact internal state (see [`CpuCheckpoint`]).
    pub fn checkpoint(&self) -> CpuCheckpoint {
        CpuCheckpoint {
            n_spheres: self.ns,
            pos: to_bits(&self.pos),
            vel: to_bits(&self.vel),
            force: to_bits(&self.force),
            axis: to_bits(&self.axis),
            omega: to_bits(&self.omega),
            torque: to_bits(&self.torque),
            collisions: self.collisions,
            last_contacts: self.last_contacts,
            last_max_overlap: self.last_max_overlap.to_bits(),
        }
    }

    /// The model being integrated.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Work counters.
    pub fn stats(&self) -> CpuStats {
        self.stats
    }

    /// Collisions (contacts that began) so far.
    pub fn collisions(&self) -> u64 {
        self.collisions
    }

    /// Largest overlap seen at any force evaluation since the last call (units of `d`).
    pub fn take_peak_overlap(&mut self) -> f64 {
        let p = self.peak_overlap;
        self.peak_overlap = self.last_max_overlap;
        p
    }

    /// A copy of the particle state.
    pub fn state(&self) -> State {
        State {
            n_spheres: self.ns,
            pos: self.pos.clone(),
            vel: self.vel.clone(),
            axis: self.axis.clone(),
            omega: self.omega.clone(),
        }
    }

    /// Multiply every velocity and angular velocity by `c` (THEORY.md §7 rescaling).
    pub fn rescale(&mut self, c: f64) {
        self.vel.par_iter_mut().with_min_len(CHUNK).for_each(|v| {
            for x in v.iter_mut() {
                *x *= c;
            }
        });
        self.omega.par_iter_mut().with_min_len(CHUNK).for_each(|w| {
            for x in w.iter_mut() {
                *x *= c;
            }
        });
    }

    /// Raw sums (simulated units) at the current, synchronised state.
    pub fn sums(&self) -> Sums {
        let ns = self.ns;
        let chunk_sum = |vs: &[[f64; 3]]| -> (f64, [f64; 3]) {
            let parts: Vec<(f64, [f64; 3])> = vs
                .par_chunks(CHUNK)
                .map(|c| {
                    let mut e = 0.0;
                    let mut p = [0.0; 3];
                    for v in c {
                        e += dot(*v, *v);
                        p[0] += v[0];
                        p[1] += v[1];
                        p[2] += v[2];
                    }
                    (e, p)
                })
                .collect();
            let mut e = 0.0;
            let mut p = [0.0; 3];
            for (a, b) in parts {
                e += a;
                p[0] += b[0];
                p[1] += b[1];
                p[2] += b[2];
            }
            (e, p)
        };
        let (es, ps) = chunk_sum(&self.vel[..ns]);
        let (er, pr) = chunk_sum(&self.vel[ns..]);
        let (ew, _) = chunk_sum(&self.omega);
        Sums {
            sphere_mv2: es,
            rod_mv2: er,
            rod_iw2: self.model.rod_inertia * ew,
            momentum: [ps[0] + pr[0], ps[1] + pr[1], ps[2] + pr[2]],
            max_overlap: self.last_max_overlap,
            contacts: self.last_contacts,
        }
    }

    /// Advance `n` time steps of `Δt`.
    pub fn step(&mut self, n: u64) {
        let mut left = n;
        let dt = self.model.dt;
        let lh = self.model.rod_half_length;
        while left > 0 {
            let mut ep = self.build_epoch();
            let quarter = 0.25 * self.skin;
            let max_free = if ep.free_speed > 0.0 {
                ((quarter / (ep.free_speed * dt)).floor() as u64).max(1)
            } else {
                u64::MAX
            };
            let budget = left.min(max_free);
            let mut k = 0;
            while k < budget {
                let fs = self.one_step(&mut ep, dt, lh);
                k += 1;
                self.collisions += fs.new_contacts;
                self.last_contacts = fs.contacts;
                self.last_max_overlap = fs.max_overlap;
                self.peak_overlap = self.peak_overlap.max(fs.max_overlap);
                let dmax = ep.disp.iter().fold(0.0f64, |a, &b| a.max(b));
                if 2.0 * dmax >= quarter * 2.0 {
                    break;
                }
            }
            self.stats.epochs += 1;
            self.stats.steps += k;
            self.stats.active_particle_steps += k * ep.ids.len() as u64;
            self.drift_free(k as f64 * dt);
            self.scatter(&ep);
            left -= k;
        }
    }

    /// Gather the active set and its Verlet lists at the current positions.
    fn build_epoch(&mut self) -> Epoch {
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
        let nc_n = ((n as f64).cbrt().round() as usize).max(3);
        let nc = nc_max.min(nc_n);
        let lists: Vec<Vec<u32>> = if nc < 3 {
            (0..n)
                .into_par_iter()
                .with_min_len(64)
                .map(|i| {
                    (0..n)
                        .filter(|&j| j != i && self.listed(i, j))
                        .map(|j| j as u32)
                        .collect()
                })
                .collect()
        } else {
            let cell_of = |x: &[f64; 3]| -> usize {
                let f = |c: f64| (((c / b) * nc as f64) as usize).min(nc - 1);
                (f(x[0]) * nc + f(x[1])) * nc + f(x[2])
            };
            let cells: Vec<u32> = self
                .pos
                .par_iter()
                .with_min_len(CHUNK)
                .map(|x| cell_of(x) as u32)
                .collect();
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
            let pos = &self.pos;
            (0..n)
                .into_par_iter()
                .with_min_len(CHUNK)
                .map(|i| {
                    let c = cells[i] as usize;
                    let (cx, cy, cz) = (c / (nc * nc), (c / nc) % nc, c % nc);
                    let mut out: Vec<u32> = Vec::new();
                    for dx in [nc - 1, 0, 1] {
                        for dy in [nc - 1, 0, 1] {
                            for dz in [nc - 1, 0, 1] {
                                let k =
                                    (((cx + dx) % nc) * nc + (cy + dy) % nc) * nc + (cz + dz) % nc;
                                for &j in &sorted[start[k] as usize..start[k + 1] as usize] {
                                    let j = j as usize;
                                    if j != i && self.listed_near(i, j, pos) {
                                        out.push(j as u32);
                                    }
                                }
                            }
                        }
                    }
                    out.sort_unstable();
                    out
                })
                .collect()
        };
        // active set, ascending global index
        let ids: Vec<u32> = (0..n as u32)
            .filter(|&i| !lists[i as usize].is_empty())
            .collect();
        for &i in &ids {
            debug_assert_eq!(self.local[i as usize], FREE);
        }
        for (l, &i) in ids.iter().enumerate() {
            self.local[i as usize] = l as u32;
        }
        let lh = self.model.rod_half_length;
        let free_speed = (0..n)
            .into_par_iter()
            .with_min_len(CHUNK)
            .filter(|&i| lists[i].is_empty())
            .map(|i| {
                let v = self.vel[i];
                let mut s = dot(v, v).sqrt();
                if i >= ns {
                    let w = self.omega[i - ns];
                    s += lh * dot(w, w).sqrt();
                }
                s
            })
            .reduce(|| 0.0, f64::max);
        let a = ids.len();
        let mut off = Vec::with_capacity(a + 1);
        let mut nbr = Vec::new();
        off.push(0u32);
        for &i in &ids {
            for &j in &lists[i as usize] {
                nbr.push(self.local[j as usize]);
            }
            off.push(nbr.len() as u32);
        }
        let has_rods = nr > 0;
        let x: Vec<[f64; 3]> = ids.iter().map(|&i| self.pos[i as usize]).collect();
        let v: Vec<[f64; 3]> = ids.iter().map(|&i| self.vel[i as usize]).collect();
        let f: Vec<[f64; 3]> = ids.iter().map(|&i| self.force[i as usize]).collect();
        let is_rod: Vec<bool> = ids.iter().map(|&i| i as usize >= ns).collect();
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
        let (u, w, t) = (pick(&self.axis), pick(&self.omega), pick(&self.torque));
        let mut ep = Epoch {
            ids,
            x,
            v,
            f,
            u,
            w,
            t,
            is_rod,
            disp: vec![0.0; a],
            touching: Vec::new(),
            off,
            nbr,
            free_speed,
        };
        // Contact flags from the current geometry (= that of the last force evaluation).
        let mut flags = Vec::with_capacity(ep.nbr.len());
        for l in 0..a {
            for e in ep.off[l] as usize..ep.off[l + 1] as usize {
                let m = ep.nbr[e] as usize;
                let (lo, hi) = if l < m { (l, m) } else { (m, l) };
                flags.push(
                    self.pair(&ep.x, &ep.v, &ep.u, &ep.w, &ep.is_rod, lo, hi)
                        .is_some(),
                );
            }
        }
        ep.touching = flags;
        ep
    }

    /// Is the pair (i, j) within the skin (surface gap < s)? Exact segment distance.
    fn listed(&self, i: usize, j: usize) -> bool {
        self.listed_near(i, j, &self.pos)
    }

    #[inline]
    fn listed_near(&self, i: usize, j: usize, pos: &[[f64; 3]]) -> bool {
        let ns = self.ns;
        let b = self.model.box_len;
        let d = crate::dem::contact::min_image(pos[i], pos[j], b);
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

    fn body_global(&self, i: usize) -> Body {
        let m = &self.model;
        if i >= self.ns {
            let k = i - self.ns;
            Body {
                x: self.pos[i],
                v: self.vel[i],
                u: self.axis[k],
                w: self.omega[k],
                half_len: m.rod_half_length,
                radius: m.rod_radius,
                rod: true,
            }
        } else {
            Body {
                x: self.pos[i],
                v: self.vel[i],
                u: [0.0, 0.0, 1.0],
                w: [0.0; 3],
                half_len: 0.0,
                radius: m.sphere_radius,
                rod: false,
            }
        }
    }

    /// Write the epoch's particles back and mark them free again.
    fn scatter(&mut self, ep: &Epoch) {
        let ns = self.ns;
        for (l, &i) in ep.ids.iter().enumerate() {
            let i = i as usize;
            self.pos[i] = ep.x[l];
            self.vel[i] = ep.v[l];
            self.force[i] = ep.f[l];
            if i >= ns {
                self.axis[i - ns] = ep.u[l];
                self.omega[i - ns] = ep.w[l];
                self.torque[i - ns] = ep.t[l];
            }
            self.local[i] = FREE;
        }
    }

    /// Free flight over time `h` of the particles that are not in the epoch's active set
    /// (call before [`Self::scatter`], while `local` marks the active ones).
    fn drift_free(&mut self, h: f64) {
        if h == 0.0 {
            return;
        }
        let b = self.model.box_len;
        let ns = self.ns;
        let CpuSystem {
            pos,
            vel,
            axis,
            omega,
            local,
            ..
        } = self;
        let local = &*local;
        pos.par_iter_mut()
            .zip(vel.par_iter())
            .enumerate()
            .with_min_len(CHUNK)
            .for_each(|(i, (x, v))| {
                if local[i] == FREE {
                    x[0] += v[0] * h;
                    x[1] += v[1] * h;
                    x[2] += v[2] * h;
                    wrap(x, b);
                }
            });
        axis.par_iter_mut()
            .zip(omega.par_iter())
            .enumerate()
            .with_min_len(CHUNK)
            .for_each(|(k, (u, w))| {
                if local[ns + k] == FREE {
                    *u = rotate(*u, *w, h);
                }
            });
    }

    #[inline(always)]
    fn local_body(
        &self,
        ep_x: &[[f64; 3]],
        ep_v: &[[f64; 3]],
        ep_u: &[[f64; 3]],
        ep_w: &[[f64; 3]],
        is_rod: bool,
        l: usize,
    ) -> Body {
        let m = &self.model;
        if is_rod {
            Body {
                x: ep_x[l],
                v: ep_v[l],
                u: ep_u[l],
                w: ep_w[l],
                half_len: m.rod_half_length,
                radius: m.rod_radius,
                rod: true,
            }
        } else {
            Body {
                x: ep_x[l],
                v: ep_v[l],
                u: [0.0, 0.0, 1.0],
                w: [0.0; 3],
                half_len: 0.0,
                radius: m.sphere_radius,
                rod: false,
            }
        }
    }

    /// Contact force of the local pair `(lo, hi)`, `lo < hi`: force on `hi`, torques on
    /// `lo` and `hi`, overlap; `None` when not touching.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn pair(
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
    fn forces(&self, ep: &mut Epoch) -> ForceStats {
        let a = ep.ids.len();
        let has_rods = !ep.u.is_empty();
        let Epoch {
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
        let parts: Vec<ForceStats> = if a >= PAR_MIN_ACTIVE {
            pieces.into_par_iter().map(work).collect()
        } else {
            pieces.into_iter().map(work).collect()
        };
        parts
            .into_iter()
            .fold(ForceStats::default(), ForceStats::merge)
    }

    /// One velocity-Verlet step of the active set.
    fn one_step(&self, ep: &mut Epoch, dt: f64, lh: f64) -> ForceStats {
        let b = self.model.box_len;
        let hdt = 0.5 * dt;
        let hi = 0.5 * dt * self.law.inv_inertia;
        let par = ep.ids.len() >= PAR_MIN_ACTIVE;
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
