//! The CPU backend: the model contract of [`crate::dem`] in f64 with rayon.
//!
//! # Algorithm
//! Velocity Verlet exactly as in the contract: half kick, drift (wrap), rotation of the
//! axis about `ω̂` by `|ω|Δt` (Rodrigues, renormalised), new forces, half kick, with
//! `ω ← ω − (ω·u)u` after each kick. The dashpot sees the velocities available when the
//! forces are evaluated, i.e. the half-step velocities `v(t + Δt/2)`.
//!
//! The gas is dilute, so almost every particle flies freely almost all the time, and
//! for a free particle the Verlet step with zero force *is* free flight (`x += v Δt`,
//! `u` rotated about the fixed `ω̂`). Work is organised in two levels:
//!
//! - **Epochs.** A cell list (cells at least the contact range plus the skin `s`) yields
//!   the Verlet lists of all pairs whose surfaces are closer than `s`. They stay valid
//!   while every particle has moved less than `s/2` (displacement bound of a particle:
//!   Σ (|v| + L|ω|) Δt, which bounds the motion of every point of its core segment).
//! - **Windows** of `W = 10` steps inside an epoch. Only the particles that can touch
//!   something within the window are integrated step by step, in compact local arrays;
//!   the others are *dormant* and their positions are advanced lazily (exact free flight
//!   from the step they were last synchronised). A listed pair of dormant particles with
//!   surface gap `g` and point speeds `S_i, S_j` cannot touch before `g/(S_i + S_j)`, so it
//!   is put into the bucket of the window before that moment and not looked at until
//!   then; the pairs of particles that were active in the last window (whose velocities
//!   changed) are re-evaluated every window, and the neighbours of active particles are
//!   woken with a capped speed that bounds what collisions within the window can produce
//!   (see `activate`). The result is the same trajectory as stepping every particle, up
//!   to the round-off of adding `v kΔt` at once instead of `v Δt` k times.
//!
//! Every `step(n)` call starts a new epoch and ends with all particles synchronised.
//!
//! # Determinism
//! Each particle gathers its own force from its neighbour list, sorted by particle index,
//! and each pair is evaluated with the lower index first (so the force on the partner is the
//! exact negative). Pairs not in contact contribute nothing, so the result does not depend
//! on how the lists were built. Reductions run over fixed-size chunks in a fixed order.
//! Hence the numbers are bitwise identical for any rayon thread count, and a run that
//! restarts from a checkpoint written after a `step(n)` call reproduces the uninterrupted
//! run bitwise when it makes the same `step(n)` calls.

use crate::dem::contact::{Body, ContactLaw, dot, pair_force, sphere_pair_force};
use crate::dem::flight::{project_perp, rotate, wrap};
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
const ACTIVE_MARK: u32 = u32::MAX - 1;
/// Steps per activity window.
const WINDOW: u64 = 10;
/// Particles whose energy an active particle may collect within one window (see `activate`).
const WAKE_CLUSTER: f64 = 3.0;
/// Systems smaller than this build their lists on one thread.
const PAR_MIN_BUILD: usize = 16384;

/// Counters of the work done (for benchmarks and the run report).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct CpuStats {
    /// Neighbour-list builds (epochs).
    pub epochs: u64,
    /// Time steps taken.
    pub steps: u64,
    /// Σ over steps of the number of particles integrated step by step.
    pub active_particle_steps: u64,
    /// Wall time spent building neighbour lists (s).
    pub build_seconds: f64,
    /// Wall time spent choosing the active sets (s).
    pub activate_seconds: f64,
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

/// Vectors as their exact bit patterns, for checkpoints (shared by both engines).
pub(crate) fn to_bits(v: &[[f64; 3]]) -> Vec<[u64; 3]> {
    v.iter()
        .map(|a| [a[0].to_bits(), a[1].to_bits(), a[2].to_bits()])
        .collect()
}
/// Inverse of [`to_bits`].
pub(crate) fn from_bits(v: &[[u64; 3]]) -> Vec<[f64; 3]> {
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
    slot: Vec<u32>,
    stats: CpuStats,
    /// Smallest active set / system stepped / built on several threads.
    par_min: (usize, usize),
}

/// Verlet lists of one epoch (global indices, CSR over all particles).
struct Lists {
    off: Vec<u32>,
    nbr: Vec<u32>,
    /// Owner `i` of each entry `(i → j)`.
    owner: Vec<u32>,
    /// Index of the reverse entry `(j → i)`.
    twin: Vec<u32>,
    flags: Vec<bool>,
    listed: Vec<u32>,
}

/// Per-epoch bookkeeping of the activity windows.
struct Schedule {
    /// Step (within the epoch) at which each particle's stored position is current.
    kref: Vec<u64>,
    /// Largest point speed `|v| + L|ω|` of each particle (constant while dormant).
    speed: Vec<f64>,
    /// Displacement bound of each particle at step `kref`.
    disp_ref: Vec<f64>,
    /// Version of each canonical pair entry's schedule (stale bucket entries are skipped).
    stamp: Vec<u32>,
    /// Pairs to evaluate at the start of each window.
    buckets: Vec<Vec<(u32, u32)>>,
    /// Particles active in the last window.
    prev_active: Vec<u32>,
    /// Scratch marks.
    mark: Vec<bool>,
    /// Largest `m v² + I ω²` seen this epoch.
    e_max: f64,
    /// Dormant displacement bound `max(disp_ref − S kref Δt)` …
    a_bound: f64,
    /// … plus `max S` times `k Δt`.
    s_bound: f64,
}

/// Per-window compact arrays of the active particles (local index `l`, ascending global id).
struct Window {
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
    gidx: Vec<u32>,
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

impl CpuSystem {
    /// A CPU system for `model` starting from `state`, with Verlet skin `skin` (units of
    /// `d`). Forces are evaluated once at the start (with the given velocities).
    pub fn new(model: &Model, state: &State, skin: f64) -> Result<Self> {
        let n = state.len();
        let nr = state.n_rods();
        let ns = state.n_spheres;
        if ns + nr != n || state.vel.len() != n || state.omega.len() != nr {
            return Err(HaffError::StateShape {
                what: "inconsistent DEM state",
            });
        }
        let mut s = Self::bare(model, ns, skin);
        s.pos = state.pos.clone();
        s.vel = state.vel.clone();
        s.axis = state.axis.clone();
        s.omega = state.omega.clone();
        s.force = vec![[0.0; 3]; n];
        s.torque = vec![[0.0; 3]; nr];
        s.local = vec![FREE; n];
        s.slot = vec![FREE; n];
        let lists = s.build_lists();
        let ids = lists.listed.clone();
        let mut win = s.gather(&lists, &ids);
        let fs = s.forces(&mut win);
        s.last_contacts = fs.contacts;
        s.last_max_overlap = fs.max_overlap;
        s.peak_overlap = fs.max_overlap;
        for (l, &i) in ids.iter().enumerate() {
            let i = i as usize;
            s.force[i] = win.f[l];
            if i >= ns {
                s.torque[i - ns] = win.t[l];
            }
        }
        for &i in &ids {
            s.local[i as usize] = FREE;
        }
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
            slot: vec![],
            stats: CpuStats::default(),
            par_min: (PAR_MIN_ACTIVE, PAR_MIN_BUILD),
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
            return Err(HaffError::StateShape {
                what: "corrupt checkpoint",
            });
        }
        s.collisions = c.collisions;
        s.last_contacts = c.last_contacts;
        s.last_max_overlap = f64::from_bits(c.last_max_overlap);
        s.peak_overlap = s.last_max_overlap;
        s.local = vec![FREE; s.pos.len()];
        s.slot = vec![FREE; s.pos.len()];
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

    /// Use the parallel code paths whatever the sizes (for tests of determinism; the
    /// arithmetic is the same as on one thread).
    pub fn parallel_everywhere(&mut self) {
        self.par_min = (1, 1);
    }

    /// The model being integrated.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Work counters.
    pub fn stats(&self) -> CpuStats {
        self.stats
    }

    /// Number of particles.
    pub fn state_len(&self) -> usize {
        self.pos.len()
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

    /// Multiply every velocity and angular velocity by `c` (theory notes [§7](crate::theory::notes::simulation) rescaling).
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
        while left > 0 {
            let k = self.epoch(left);
            left -= k;
        }
    }

    /// Largest speed of a point of particle `i`'s core segment, `|v| + L|ω|`.
    #[inline]
    fn point_speed(&self, i: usize) -> f64 {
        let v = self.vel[i];
        let mut s = dot(v, v).sqrt();
        if i >= self.ns {
            let w = self.omega[i - self.ns];
            s += self.model.rod_half_length * dot(w, w).sqrt();
        }
        s
    }

    /// Twice the kinetic energy of particle `i`, `m v² + I ω²`.
    #[inline]
    fn kinetic2(&self, i: usize) -> f64 {
        let v = self.vel[i];
        let mut e = dot(v, v);
        if i >= self.ns {
            let w = self.omega[i - self.ns];
            e += self.model.rod_inertia * dot(w, w);
        }
        e
    }

    /// One epoch of at most `budget` steps: Verlet lists, then windows of `W` steps in which
    /// only the particles that can touch something are integrated (see [`Self::activate`]).
    /// Dormant particles are in free flight; their positions are advanced lazily from the
    /// step `kref` at which they were last synchronised.
    fn epoch(&mut self, budget: u64) -> u64 {
        let dt = self.model.dt;
        let lh = self.model.rod_half_length;
        let quarter = 0.25 * self.skin;
        let t0 = std::time::Instant::now();
        let mut lists = self.build_lists();
        self.stats.build_seconds += t0.elapsed().as_secs_f64();
        let n = self.pos.len();
        let mut sc = Schedule {
            kref: vec![0; n],
            speed: (0..n).map(|i| self.point_speed(i)).collect(),
            stamp: vec![0; lists.nbr.len()],
            buckets: Vec::new(),
            prev_active: Vec::new(),
            mark: vec![false; n],
            disp_ref: vec![0.0; n],
            e_max: (0..n).map(|i| self.kinetic2(i)).fold(0.0, f64::max),
            a_bound: 0.0,
            s_bound: 0.0,
        };
        sc.s_bound = sc.speed.iter().cloned().fold(0.0, f64::max);
        let lever = if self.axis.is_empty() {
            1.0
        } else {
            1.0 + lh / self.model.rod_inertia.sqrt()
        };
        let stored0 = self.law.k * self.last_max_overlap * self.last_max_overlap;
        // window length: nobody may move more than s/4 within one window
        let cap0 = 2.0 * (WAKE_CLUSTER * (sc.e_max + stored0)).sqrt() * lever;
        let w = if cap0 > 0.0 {
            WINDOW.min(((quarter / (cap0 * dt)).floor() as u64).max(1))
        } else {
            WINDOW
        };
        // The lists stay valid while every pair not listed (gap ≥ s) keeps a positive gap:
        // d_i + d_j < s for the displacement bounds d; checked at window ends, so keep one
        // window's motion (≤ S_cap W Δt ≤ s/4) in reserve: end when max d ≥ s/2 − S_cap W Δt.
        let guard = cap0 * w as f64 * dt;
        let half = 0.5 * self.skin - guard;
        let max_free = if sc.s_bound > 0.0 {
            ((half / (sc.s_bound * dt)).floor() as u64).max(1)
        } else {
            u64::MAX
        };
        let budget = budget.min(max_free);
        sc.buckets = vec![Vec::new(); (budget / w + 2) as usize];
        // every listed pair: evaluate now, schedule its first check
        for &i in &lists.listed {
            let i = i as usize;
            for e in lists.off[i] as usize..lists.off[i + 1] as usize {
                let j = lists.nbr[e] as usize;
                if j > i && self.schedule_pair(&mut sc, e, i, j, 0, w, dt, 0.0) {
                    // may touch in the first window: due now
                    sc.stamp[e] = sc.stamp[e].wrapping_add(1);
                    let st = sc.stamp[e];
                    sc.buckets[0].push((e as u32, st));
                }
            }
        }
        let mut k = 0u64;
        let mut stored = stored0;
        while k < budget {
            let wl = w.min(budget - k);
            let t0 = std::time::Instant::now();
            let s_cap = (WAKE_CLUSTER * (sc.e_max + stored)).sqrt() * lever;
            let active = self.activate(&lists, &mut sc, k, w, wl, dt, s_cap);
            self.stats.activate_seconds += t0.elapsed().as_secs_f64();
            // bring the active particles to step k
            for &i in &active {
                let i = i as usize;
                let h = (k - sc.kref[i]) as f64 * dt;
                if h > 0.0 {
                    self.free_flight(i, h);
                    sc.disp_ref[i] += sc.speed[i] * h;
                }
                sc.kref[i] = k;
            }
            let mut win = self.gather(&lists, &active);
            let mut wmax = 0.0f64;
            for _ in 0..wl {
                let fs = self.one_step(&mut win, dt, lh);
                self.collisions += fs.new_contacts;
                self.last_contacts = fs.contacts;
                self.last_max_overlap = fs.max_overlap;
                wmax = wmax.max(fs.max_overlap);
                self.peak_overlap = self.peak_overlap.max(fs.max_overlap);
            }
            if active.is_empty() {
                self.last_contacts = 0;
                self.last_max_overlap = 0.0;
            }
            stored = self.law.k * wmax * wmax;
            self.stats.active_particle_steps += wl * active.len() as u64;
            k += wl;
            // write back; the active particles are synchronised at step k
            let mut dmax = 0.0f64;
            self.scatter_window(&mut lists, &win, &mut sc, k, dt, &mut dmax);
            sc.prev_active = active;
            let dormant = sc.a_bound + sc.s_bound * k as f64 * dt;
            if dmax.max(dormant) >= half {
                break;
            }
        }
        self.stats.epochs += 1;
        self.stats.steps += k;
        // everybody to step k
        let (kref, b, ns) = (&sc.kref, self.model.box_len, self.ns);
        let CpuSystem {
            pos,
            vel,
            axis,
            omega,
            ..
        } = self;
        for i in 0..pos.len() {
            let h = (k - kref[i]) as f64 * dt;
            if h > 0.0 {
                let v = vel[i];
                let x = &mut pos[i];
                x[0] += v[0] * h;
                x[1] += v[1] * h;
                x[2] += v[2] * h;
                wrap(x, b);
                if i >= ns {
                    axis[i - ns] = rotate(axis[i - ns], omega[i - ns], h);
                }
            }
        }
        k
    }

    /// Exact free flight of particle `i` over time `h`.
    #[inline]
    fn free_flight(&mut self, i: usize, h: f64) {
        let b = self.model.box_len;
        let v = self.vel[i];
        let x = &mut self.pos[i];
        x[0] += v[0] * h;
        x[1] += v[1] * h;
        x[2] += v[2] * h;
        wrap(x, b);
        if i >= self.ns {
            let k = i - self.ns;
            self.axis[k] = rotate(self.axis[k], self.omega[k], h);
        }
    }

    /// Body of particle `i` extrapolated in free flight to step `k` (without moving it).
    #[inline]
    fn body_at(&self, i: usize, sc: &Schedule, k: u64, dt: f64) -> Body {
        let mut bd = self.body_global(i);
        let h = (k - sc.kref[i]) as f64 * dt;
        if h > 0.0 {
            for c in 0..3 {
                bd.x[c] += bd.v[c] * h;
            }
            wrap(&mut bd.x, self.model.box_len);
            if bd.rod {
                bd.u = rotate(bd.u, bd.w, h);
            }
        }
        bd
    }

    /// Surface gap of the pair at step `k` (free-flight positions; units of `d`).
    #[inline]
    fn gap_at(&self, i: usize, j: usize, sc: &Schedule, k: u64, dt: f64, limit: f64) -> f64 {
        let (bi, bj) = (self.body_at(i, sc, k, dt), self.body_at(j, sc, k, dt));
        let b = self.model.box_len;
        let d = crate::dem::contact::min_image(bi.x, bj.x, b);
        let r = dot(d, d).sqrt();
        let kind = bi.rod as usize + bj.rod as usize;
        let lower = r - self.reach[kind];
        if kind == 0 || lower > limit {
            return lower;
        }
        crate::dem::contact::geometry(&bi, &bj, b).dist - bi.radius - bj.radius
    }

    /// Evaluate a pair of dormant particles at window start `k` and put it into the bucket
    /// of the window before the first one in which it could touch (gap `g`, closing speed
    /// at most `S_i + S_j`: no contact before step `k + g/((S_i+S_j) Δt)`). Returns whether
    /// it may touch within the coming window of `w` steps (plus `extra` closing speed).
    #[allow(clippy::too_many_arguments)]
    fn schedule_pair(
        &self,
        sc: &mut Schedule,
        e: usize,
        i: usize,
        j: usize,
        k: u64,
        w: u64,
        dt: f64,
        extra: f64,
    ) -> bool {
        let s = sc.speed[i] + sc.speed[j] + extra;
        let h = w as f64 * dt;
        let g = self.gap_at(i, j, sc, k, dt, s * h);
        if g <= s * h {
            return true;
        }
        if extra == 0.0 && s > 0.0 {
            let k_touch = k as f64 + g / (s * dt);
            let b = ((k_touch / w as f64).floor() as i64 - 1).max((k / w) as i64 + 1) as usize;
            sc.stamp[e] = sc.stamp[e].wrapping_add(1);
            if b < sc.buckets.len() {
                sc.buckets[b].push((e as u32, sc.stamp[e]));
            }
        }
        false
    }

    /// The particles active in the window starting at step `k` (duration `wl` steps): the
    /// pairs due in this window's bucket and all pairs of the particles active in the last
    /// window are evaluated with the free-flight bound `g ≤ (S_i + S_j) W Δt`
    /// (`S = |v| + L|ω|`, the largest point speed; exact while both fly freely); then,
    /// transitively, every neighbour `j` of an active particle with `g ≤ (S_cap + S_j) W Δt`,
    /// where `S_cap = √(3 e_max)(1/√m + L/√I)` bounds the point speed an active particle can
    /// reach in collisions during the window (`e_max` the largest `m v² + I ω²` plus the
    /// elastic energy `k δ²` stored in contacts: within a window shorter than a contact a
    /// particle can at most collect the energy of a three-particle cluster). Pairs that are
    /// not activated are rescheduled. Returns the active ids in ascending order.
    #[allow(clippy::too_many_arguments)]
    fn activate(
        &mut self,
        lists: &Lists,
        sc: &mut Schedule,
        k: u64,
        w: u64,
        wl: u64,
        dt: f64,
        s_cap: f64,
    ) -> Vec<u32> {
        let _ = wl;
        let wi = (k / w) as usize;
        let mut act: Vec<u32> = Vec::new();
        let due = if wi < sc.buckets.len() {
            std::mem::take(&mut sc.buckets[wi])
        } else {
            Vec::new()
        };
        let prev = std::mem::take(&mut sc.prev_active);
        // a. pairs due now (skip those involving a particle active last window: b. covers them)
        let mut prev_set: Vec<bool> = Vec::new();
        if !prev.is_empty() {
            prev_set = vec![false; self.pos.len()];
            for &i in &prev {
                prev_set[i as usize] = true;
            }
        }
        let in_prev = |i: usize| !prev_set.is_empty() && prev_set[i];
        for (e, st) in due {
            let e = e as usize;
            if sc.stamp[e] != st {
                continue;
            }
            let (i, j) = (lists.owner[e] as usize, lists.nbr[e] as usize);
            if in_prev(i) || in_prev(j) {
                continue;
            }
            if self.schedule_pair(sc, e, i, j, k, w, dt, 0.0) {
                for q in [i, j] {
                    if !sc.mark[q] {
                        sc.mark[q] = true;
                        act.push(q as u32);
                    }
                }
            }
        }
        // b. all pairs of last window's active particles, with their new speeds
        for &i in &prev {
            let i = i as usize;
            for e in lists.off[i] as usize..lists.off[i + 1] as usize {
                let j = lists.nbr[e] as usize;
                let (lo, hi, ep) = if i < j {
                    (i, j, e)
                } else {
                    (j, i, lists.twin[e] as usize)
                };
                if in_prev(j) && j < i {
                    continue; // evaluated from j's side
                }
                if self.schedule_pair(sc, ep, lo, hi, k, w, dt, 0.0) {
                    for q in [lo, hi] {
                        if !sc.mark[q] {
                            sc.mark[q] = true;
                            act.push(q as u32);
                        }
                    }
                }
            }
        }
        // closure with the capped speed
        let mut head = 0;
        while head < act.len() {
            let i = act[head] as usize;
            head += 1;
            for e in lists.off[i] as usize..lists.off[i + 1] as usize {
                let j = lists.nbr[e] as usize;
                if sc.mark[j] {
                    continue;
                }
                let (lo, hi) = if i < j { (i, j) } else { (j, i) };
                let s = s_cap + sc.speed[j];
                let h = w as f64 * dt;
                if self.gap_at(lo, hi, sc, k, dt, s * h) <= s * h {
                    sc.mark[j] = true;
                    act.push(j as u32);
                }
            }
        }
        for &i in &act {
            sc.mark[i as usize] = false;
        }
        act.sort_unstable();
        act
    }

    /// Compact arrays of the active set, with the pairs among active particles.
    fn gather(&mut self, lists: &Lists, ids: &[u32]) -> Window {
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

    /// Write a window's particles back with their contact flags; update the particles'
    /// speeds, the energy bound and the displacement bounds (`dmax`: largest displacement
    /// bound among the window's particles).
    fn scatter_window(
        &mut self,
        lists: &mut Lists,
        win: &Window,
        sc: &mut Schedule,
        k: u64,
        dt: f64,
        dmax: &mut f64,
    ) {
        let ns = self.ns;
        for (l, &i) in win.ids.iter().enumerate() {
            let i = i as usize;
            self.pos[i] = win.x[l];
            self.vel[i] = win.v[l];
            self.force[i] = win.f[l];
            if i >= ns {
                self.axis[i - ns] = win.u[l];
                self.omega[i - ns] = win.w[l];
                self.torque[i - ns] = win.t[l];
            }
            self.local[i] = FREE;
            let s = self.point_speed(i);
            sc.speed[i] = s;
            sc.e_max = sc.e_max.max(self.kinetic2(i));
            // displacement bound: that at the window start plus the window's own
            let d = sc.disp_ref[i] + win.disp[l];
            sc.disp_ref[i] = d;
            sc.kref[i] = k;
            sc.a_bound = sc.a_bound.max(d - s * k as f64 * dt);
            sc.s_bound = sc.s_bound.max(s);
            *dmax = dmax.max(d);
        }
        for (e, &g) in win.gidx.iter().enumerate() {
            lists.flags[g as usize] = win.touching[e];
        }
    }

    /// Verlet lists of all pairs whose surfaces are closer than the skin, at the current
    /// positions (sorted by partner index), with their contact flags.
    fn build_lists(&mut self) -> Lists {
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
    fn listed_near(&self, i: usize, j: usize) -> bool {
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

    fn body_global(&self, i: usize) -> Body {
        let p = self.model.particles();
        if i >= self.ns {
            let k = i - self.ns;
            Body::new(
                &p,
                true,
                self.pos[i],
                self.vel[i],
                self.axis[k],
                self.omega[k],
            )
        } else {
            Body::new(&p, false, self.pos[i], self.vel[i], [0.0; 3], [0.0; 3])
        }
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
    fn forces(&self, ep: &mut Window) -> ForceStats {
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
    fn one_step(&self, ep: &mut Window, dt: f64, lh: f64) -> ForceStats {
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
