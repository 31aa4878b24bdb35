//! The run driver: steps a [`Backend`] to the output times, rescales velocities, checks the
//! run's health, records observables, writes `timeseries.csv`, `run.json`, snapshots and
//! checkpoints under the output directory. It never prints: it reports [`Event`]s to the
//! caller.

use crate::dem::backend::Backend;
use crate::dem::cpu::CpuCheckpoint;
use crate::dem::observe::{COLUMNS, Homogeneity, Temperatures, haff_tau, homogeneity};
use crate::dem::scene::Scene;
use crate::dem::state::{Model, State};
use crate::error::{HaffError, Result};
use crate::io::write_atomic;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Steps between health checks and rescaling decisions.
pub const CHECK_STEPS: u64 = 5000;
/// A run stops when an overlap exceeds this many times the designed tolerance `ε`
/// (the stiffness makes `ε` the overlap of a contact met at five standard deviations of
/// the approach speed; three times that is 15 standard deviations, never reached by a
/// healthy gas).
pub const OVERLAP_STOP_FACTOR: f64 = 3.0;
/// Rescale when `T` (simulated) falls below `T_target/2`, to `T_target = 1` (contract).
pub const RESCALE_BELOW: f64 = 0.5;
/// Write a checkpoint at least this often (wall-clock seconds), besides every output.
pub const CHECKPOINT_WALL_S: f64 = 30.0;

/// Something the caller may want to show.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// Periodic progress: physical time, `T/T(0)`, estimated fraction done in `[0, 1]`.
    Progress {
        /// Physical time.
        time: f64,
        /// `T/T(0)`.
        temperature: f64,
        /// Estimated fraction of the run done.
        fraction: f64,
    },
    /// The gas left the homogeneous state (first time only).
    Inhomogeneous {
        /// Physical time.
        time: f64,
        /// The indicators that crossed their thresholds.
        indicators: Homogeneity,
    },
}

/// The driver's own state (all floats as bits, so that a resume is exact).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct DriverState {
    /// Steps taken.
    pub steps: u64,
    /// Physical time (bits).
    pub time: u64,
    /// Accumulated rescaling factor `C` (bits).
    pub scale: u64,
    /// Index of the next output time.
    pub next_output: u64,
    /// Rows of the time series (bits; `None` = empty cell).
    pub rows: Vec<Vec<Option<u64>>>,
    /// Physical temperature at the previous check (bits).
    pub t_prev: u64,
    /// Contacts and largest overlap at the previous check (bits), for the energy check.
    pub contacts_prev: u64,
    /// Largest overlap at the previous check (bits).
    pub overlap_prev: u64,
    /// Physical time when the gas was first found inhomogeneous (bits), if it was.
    pub inhomogeneous_at: Option<u64>,
    /// Indicators at that moment.
    pub inhomogeneous_indicators: Option<Homogeneity>,
    /// Number of rescalings.
    pub rescales: u64,
    /// Snapshot files written.
    pub snapshots: u64,
    /// Length of the multi-frame snapshot file after those snapshots (bytes; 0 with one
    /// file per snapshot): a resume cuts the file back to it.
    #[serde(default)]
    pub snapshot_bytes: u64,
    /// Why the run ended, once it has (a resume of a finished run does nothing).
    #[serde(default)]
    pub finished: Option<String>,
}

/// What a checkpoint file holds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    /// haff version that wrote it.
    pub version: String,
    /// The scene (a resume must use the same scene).
    pub scene: Scene,
    /// The driver state.
    pub driver: DriverState,
    /// The exact CPU state (None for backends that cannot restore bitwise).
    pub cpu: Option<CpuCheckpoint>,
    /// The particle state (always present; what a non-CPU backend resumes from).
    pub state: Option<State>,
}

/// How the run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Why it stopped.
    pub end_reason: String,
    /// The final driver state.
    pub driver: DriverState,
    /// Wall time of this invocation (s).
    pub wall_s: f64,
}

/// Everything the driver needs besides the backend.
pub struct RunSetup<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// Its model.
    pub model: &'a Model,
    /// Output directory (None: write nothing; used by tests).
    pub out: Option<&'a Path>,
    /// Extra facts for run.json (backend choice notes, Γ̃ note…).
    pub notes: Vec<String>,
}

fn b2f(b: u64) -> f64 {
    f64::from_bits(b)
}

impl DriverState {
    /// The state of a new run.
    pub fn fresh() -> Self {
        DriverState {
            scale: 1.0f64.to_bits(),
            t_prev: 1.0f64.to_bits(),
            ..Default::default()
        }
    }
    /// Physical time.
    pub fn time(&self) -> f64 {
        b2f(self.time)
    }
    /// Accumulated rescaling factor.
    pub fn scale(&self) -> f64 {
        b2f(self.scale)
    }
    /// Rows as floats.
    pub fn rows_f64(&self) -> Vec<Vec<Option<f64>>> {
        self.rows
            .iter()
            .map(|r| r.iter().map(|c| c.map(b2f)).collect())
            .collect()
    }
}

/// Output time number `k` (physical): `0` then `t₁·10^{(k−1)/P}` (log) or `k Δ` (linear).
pub fn output_time(scene: &Scene, k: u64) -> f64 {
    if k == 0 {
        return 0.0;
    }
    match scene.output_interval {
        Some(dt) => k as f64 * dt,
        None => scene.first_output * 10f64.powf((k - 1) as f64 / scene.outputs_per_decade as f64),
    }
}

/// Run (or continue) the scene on `backend` until its end condition, reporting events.
/// The callback returns `false` to interrupt the run (as a kill would: the files and the
/// last checkpoint stay).
pub fn run(
    backend: &mut dyn Backend,
    setup: &RunSetup,
    mut st: DriverState,
    events: &mut dyn FnMut(Event) -> bool,
) -> Result<Summary> {
    let scene = setup.scene;
    let model = setup.model;
    let started = std::time::Instant::now();
    let mut last_ckpt = std::time::Instant::now();
    if let Some(r) = &st.finished {
        return Ok(Summary {
            end_reason: format!("already finished ({r})"),
            driver: st.clone(),
            wall_s: 0.0,
        });
    }
    let (ns, nr) = (scene.n_spheres(), scene.n_rods());
    let dt = model.dt;
    let density = scene.number_density();
    let d_min = if nr > 0 {
        2.0 * model.rod_radius.min(model.sphere_radius)
    } else {
        2.0 * model.sphere_radius
    };
    let overlap_bound = OVERLAP_STOP_FACTOR * scene.overlap_tol * d_min;
    let write =
        |st: &DriverState, status: &str, backend: &mut dyn Backend, wall: f64| -> Result<()> {
            if let Some(out) = setup.out {
                write_timeseries(&out.join("timeseries.csv"), scene, st)?;
                write_run_json(&out.join("run.json"), setup, st, backend, status, wall)?;
            }
            Ok(())
        };
    let stop = |st: &DriverState, backend: &mut dyn Backend, msg: String| -> HaffError {
        let _ = write(
            st,
            &format!("stopped: {msg}"),
            backend,
            started.elapsed().as_secs_f64(),
        );
        HaffError::RunStopped {
            time: b2f(st.time),
            reason: msg,
        }
    };

    // Output 0 (t = 0) on a fresh run.
    if st.steps == 0 && st.next_output == 0 {
        let s = backend.sums()?;
        st.t_prev = Temperatures::from_sums(&s, ns, nr, 1.0).t.to_bits();
        record(backend, setup, &mut st, ns, nr, events)?;
        st.next_output = 1;
        write(&st, "running", backend, started.elapsed().as_secs_f64())?;
        save_checkpoint(backend, setup, &st)?;
    }
    let end_reason;
    loop {
        let time = st.time();
        let c = st.scale();
        // Simulated velocities are C times the physical ones, so one step of Δt covers the
        // physical time C Δt (T = T_sim/C²). The contract's "Δt / C" is a misprint.
        let h = dt * c;
        let to_steps = |t_target: f64| -> u64 { (((t_target - time) / h).ceil().max(1.0)) as u64 };
        let mut n = CHECK_STEPS - st.steps % CHECK_STEPS;
        n = n.min(to_steps(output_time(scene, st.next_output)));
        if let Some(te) = scene.until_time {
            n = n.min(to_steps(te));
        }
        backend.step(n)?;
        st.steps += n;
        st.time = (time + n as f64 * h).to_bits();
        let time = st.time();

        // --- health -------------------------------------------------------------------
        let s = backend.sums()?;
        let temps = Temperatures::from_sums(&s, ns, nr, c);
        let peak = backend.take_peak_overlap().unwrap_or(s.max_overlap);
        let finite = [
            s.sphere_mv2,
            s.rod_mv2,
            s.rod_iw2,
            s.momentum[0],
            s.momentum[1],
            s.momentum[2],
            peak,
        ]
        .iter()
        .all(|x| x.is_finite());
        if !finite {
            return Err(stop(
                &st,
                backend,
                "a kinetic energy, the momentum or an overlap is not finite".into(),
            ));
        }
        if peak > overlap_bound {
            return Err(stop(
                &st,
                backend,
                format!(
                    "an overlap of {:.3e} d exceeds {OVERLAP_STOP_FACTOR} x the tolerance ({overlap_bound:.3e} d); use a smaller --overlap-tol or check the scene",
                    peak
                ),
            ));
        }
        if scene.alpha < 1.0 {
            // Kinetic energy may grow only by the elastic energy stored in the contacts of
            // the previous check, ≤ contacts · k δ_max²/2, plus round-off.
            let t_prev = b2f(st.t_prev);
            let stored = st.contacts_prev as f64 * model.stiffness * b2f(st.overlap_prev).powi(2)
                / (ns + nr) as f64;
            if temps.t > t_prev + stored / (c * c) + 1e-9 * t_prev {
                return Err(stop(
                    &st,
                    backend,
                    format!(
                        "the energy grew at alpha < 1 (T from {t_prev:.9e} to {:.9e})",
                        temps.t
                    ),
                ));
            }
        }
        st.t_prev = temps.t.to_bits();
        st.contacts_prev = s.contacts;
        st.overlap_prev = s.max_overlap.to_bits();

        // --- output -------------------------------------------------------------------
        let mut wrote = false;
        if time >= output_time(scene, st.next_output) * (1.0 - 1e-12) {
            record(backend, setup, &mut st, ns, nr, events)?;
            while output_time(scene, st.next_output) <= time {
                st.next_output += 1;
            }
            wrote = true;
        }
        let tau = scene
            .gamma_tilde_o
            .map(|g| haff_tau(scene.alpha, density, g, time));
        let done = if scene
            .until_time
            .is_some_and(|te| time >= te * (1.0 - 1e-12))
        {
            Some("reached until_time")
        } else if scene
            .until_tau
            .is_some_and(|te| tau.is_some_and(|t| t >= te))
        {
            Some("reached until_tau")
        } else if scene.until_temperature.is_some_and(|te| temps.t <= te) {
            Some("reached until_temperature")
        } else {
            None
        };
        if let Some(r) = done {
            if !wrote {
                record(backend, setup, &mut st, ns, nr, events)?;
            }
            end_reason = r.to_string();
            break;
        }
        // --- rescaling ----------------------------------------------------------------
        let t_sim = temps.t * c * c;
        if scene.rescale && t_sim < RESCALE_BELOW {
            let f = (1.0 / t_sim).sqrt();
            backend.rescale(f)?;
            st.scale = (c * f).to_bits();
            st.rescales += 1;
        }
        if wrote {
            write(&st, "running", backend, started.elapsed().as_secs_f64())?;
        }
        if wrote || last_ckpt.elapsed().as_secs_f64() > CHECKPOINT_WALL_S {
            save_checkpoint(backend, setup, &st)?;
            last_ckpt = std::time::Instant::now();
        }
        let fraction = progress_fraction(scene, time, temps.t, tau);
        if !events(Event::Progress {
            time,
            temperature: temps.t,
            fraction,
        }) {
            return Err(HaffError::Interrupted { time });
        }
    }
    let wall = started.elapsed().as_secs_f64();
    st.finished = Some(end_reason.clone());
    write(&st, &format!("finished: {end_reason}"), backend, wall)?;
    save_checkpoint(backend, setup, &st)?;
    Ok(Summary {
        end_reason,
        driver: st,
        wall_s: wall,
    })
}

fn progress_fraction(scene: &Scene, time: f64, t: f64, tau: Option<f64>) -> f64 {
    let mut f: f64 = 0.0;
    if let Some(te) = scene.until_time {
        f = f.max(time / te);
    }
    if let (Some(te), Some(tau)) = (scene.until_tau, tau) {
        f = f.max(tau / te);
    }
    if let Some(te) = scene.until_temperature {
        f = f.max(t.ln() / te.ln());
    }
    f.clamp(0.0, 1.0)
}

/// Append the observables of the current state as a row.
fn record(
    backend: &mut dyn Backend,
    setup: &RunSetup,
    st: &mut DriverState,
    ns: usize,
    nr: usize,
    events: &mut dyn FnMut(Event) -> bool,
) -> Result<()> {
    let scene = setup.scene;
    let model = setup.model;
    let c = st.scale();
    let s = backend.sums()?;
    let t = Temperatures::from_sums(&s, ns, nr, c);
    let state = backend.state()?;
    let hom = homogeneity(&state, model.box_len);
    let time = st.time();
    if hom.inhomogeneous() && st.inhomogeneous_at.is_none() {
        st.inhomogeneous_at = Some(time.to_bits());
        st.inhomogeneous_indicators = Some(hom);
        let _ = events(Event::Inhomogeneous {
            time,
            indicators: hom,
        });
    }
    let d_min = if nr > 0 {
        2.0 * model.rod_radius.min(model.sphere_radius)
    } else {
        2.0 * model.sphere_radius
    };
    let p = s.momentum;
    let row: Vec<Option<f64>> = vec![
        Some(time),
        scene
            .gamma_tilde_o
            .map(|g| haff_tau(scene.alpha, scene.number_density(), g, time)),
        Some(t.t),
        t.t_s,
        t.t_r,
        t.theta,
        Some(s.max_overlap / d_min),
        Some((p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() / c),
        backend.collisions().map(|x| x as f64),
        Some(hom.density_dispersion),
        Some(hom.flow_energy_ratio),
        Some(c),
        Some(st.steps as f64),
    ];
    st.rows
        .push(row.iter().map(|x| x.map(f64::to_bits)).collect());
    if scene.snapshot_every > 0
        && st.rows.len() as u64 % scene.snapshot_every as u64 == 1 % scene.snapshot_every as u64
    {
        if let Some(out) = setup.out {
            crate::dem::snapshot::write_snapshot(
                out,
                scene,
                &state,
                model,
                time,
                c,
                st.steps,
                st.snapshots,
                &mut st.snapshot_bytes,
            )?;
        }
        st.snapshots += 1;
    }
    Ok(())
}

/// `timeseries.csv`: `#` provenance lines (program, commit, seed, scene, units), header
/// [`COLUMNS`], one row per output, empty cells for values that do not exist (never 0);
/// counts (`collisions`, `steps`) as integers.
pub fn write_timeseries(path: &Path, scene: &Scene, st: &DriverState) -> Result<()> {
    let mut t = crate::table::Table::new(COLUMNS);
    for line in crate::provenance::scene_lines("haff dem cooling history", scene.seed, scene) {
        t.comment(line);
    }
    t.comment(format!(
        "units: {}; time in d sqrt(m/T0); temperatures in T0 = T(0)",
        crate::units::UNITS_STATEMENT
    ));
    for row in st.rows_f64() {
        t.push(
            row.iter()
                .zip(COLUMNS)
                .map(|(x, c)| match c {
                    "collisions [1]" | "steps [1]" => crate::table::integer(*x),
                    _ => x.map(|v| format!("{v:e}")).unwrap_or_default(),
                })
                .collect(),
        )?;
    }
    t.write(path)
}

fn write_run_json(
    path: &Path,
    setup: &RunSetup,
    st: &DriverState,
    backend: &mut dyn Backend,
    status: &str,
    wall: f64,
) -> Result<()> {
    let scene = setup.scene;
    let model = setup.model;
    let hom = st.inhomogeneous_at.map(|t| {
        serde_json::json!({
            "left_homogeneous_state_at_time": b2f(t),
            "indicators": st.inhomogeneous_indicators,
        })
    });
    let v = serde_json::json!({
        "program": "haff dem",
        "version": crate::provenance::VERSION, "commit": crate::provenance::COMMIT,
        "status": status,
        "units": crate::units::UNITS_STATEMENT,
        "time_unit": "d sqrt(m/T(0))",
        "scene": scene,
        "seed": scene.seed,
        "backend": backend.name(),
        "adapter": backend.adapter(),
        "wall_time_s_this_invocation": wall,
        "stiffness_k [T0/d^2]": model.stiffness,
        "dt [d sqrt(m/T0)]": model.dt,
        "model": model,
        "n_spheres": scene.n_spheres(),
        "n_rods": scene.n_rods(),
        "box_side [d]": model.box_len,
        "steps": st.steps,
        "time [d sqrt(m/T0)]": st.time(),
        "scale_factor": st.scale(),
        "rescales": st.rescales,
        "rescaling": if scene.rescale { "on: velocities x sqrt(1/T_sim) whenever T_sim < 1/2; physical time += C dt, T = T_sim/C^2" } else { "off" },
        "tau": match scene.gamma_tilde_o {
            Some(g) => serde_json::json!({"gamma_tilde_o [d^2]": g, "formula": "tau = (1-alpha^2)/2 n Gamma~_o sqrt(T0/m) t"}),
            None => serde_json::json!({"gamma_tilde_o": null, "why_empty": "no Gamma~_o was given with the scene; the tau column is left empty"}),
        },
        "health": {
            "overlap_stop [d]": OVERLAP_STOP_FACTOR * scene.overlap_tol * if scene.n_rods() > 0 { 2.0 * model.rod_radius.min(0.5) } else { 1.0 },
            "energy_growth_check": "stop if T grows by more than the elastic energy stored at the previous check (alpha < 1)",
        },
        "homogeneity": {
            "indicators": "density_dispersion = Var(n_c)/<n_c> on ~10 particles per cell (threshold 1 + 5 sqrt(2/M^3)); flow_energy_ratio = sum_c |P_c|^2/n_c / (M_occ T_tr) (threshold 1 + 5 sqrt(2/(3 M_occ)))",
            "left": hom,
        },
        "notes": setup.notes,
        "backend_work": backend.work_report(),
    });
    let text = serde_json::to_string_pretty(&v).map_err(|e| HaffError::Io {
        context: "formatting run.json".into(),
        source: std::io::Error::other(e),
    })?;
    write_atomic(path, text.as_bytes())
}

/// Path of the checkpoint in an output directory.
pub fn checkpoint_path(out: &Path) -> PathBuf {
    out.join("checkpoint.json")
}

fn save_checkpoint(backend: &mut dyn Backend, setup: &RunSetup, st: &DriverState) -> Result<()> {
    let Some(out) = setup.out else { return Ok(()) };
    let cpu = backend.exact_checkpoint();
    let state = if cpu.is_none() {
        Some(backend.state()?)
    } else {
        None
    };
    let c = Checkpoint {
        version: env!("CARGO_PKG_VERSION").into(),
        scene: setup.scene.clone(),
        driver: st.clone(),
        cpu,
        state,
    };
    let text = serde_json::to_vec(&c).map_err(|e| HaffError::Io {
        context: "formatting the checkpoint".into(),
        source: std::io::Error::other(e),
    })?;
    write_atomic(&checkpoint_path(out), &text)
}

/// Read a checkpoint written by [`run`].
pub fn load_checkpoint(out: &Path) -> Result<Checkpoint> {
    let p = checkpoint_path(out);
    let bytes = std::fs::read(&p).map_err(|source| HaffError::Io {
        context: format!(
            "reading {} (is there a run to resume in --out?)",
            p.display()
        ),
        source,
    })?;
    serde_json::from_slice(&bytes).map_err(|e| HaffError::Io {
        context: format!("parsing {}", p.display()),
        source: std::io::Error::other(e),
    })
}
