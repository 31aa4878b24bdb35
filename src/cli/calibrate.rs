//! `haff calibrate`: run a grid of DEM scenes (reusing finished runs, resuming unfinished
//! ones, one shard at a time if asked), then fit `D_RS(ξ)`, find the plateaus and write
//! `d_rs_fit.csv`, `plateaus.csv` and the figures (paper Sec. IV; theory notes [§5](crate::theory::notes::cooling), [§7](crate::theory::notes::simulation)).

use super::parse;
use crate::HaffError;
use crate::calibrate::analysis::AnalysisOptions;
use crate::calibrate::calibration::{self, Predictions};
use crate::calibrate::figures;
use crate::calibrate::grid::{self, Grid, Shard};
use crate::calibrate::runner::{MeanFieldRunner, ProcessRunner, SceneRunner};
use crate::calibrate::{sweep, tables};
use crate::dem::state::Damping;
use std::io::IsTerminal;
use std::path::PathBuf;

/// Which simulator produces the cooling histories.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RunnerChoice {
    /// The DEM: `haff dem …` of this executable.
    Dem,
    /// A synthetic mean-field gas (Haff's law with D_RS = 0.9 × mean field, ratio
    /// transients, 0.5 % noise): a dry run of the pipeline, not physics.
    MeanField,
}

/// Arguments of `haff calibrate`.
#[derive(Debug, clap::Args)]
pub struct CalibrateArgs {
    /// Use the quick grid (ξ ∈ {1.5, 3}, β ∈ {0.5, 1}, α = 0.9, 2 seeds, N = 512, to T/T(0) = 0.05).
    #[arg(long)]
    pub quick: bool,
    /// Directory for the tables (and `figures/`).
    #[arg(long, default_value = "tables")]
    pub out: PathBuf,
    /// Directory for the raw runs (one subdirectory per scene).
    #[arg(long, default_value = "runs")]
    pub runs: PathBuf,
    /// Run only part i of n of the grid (e.g. 3/8); join the parts with --merge.
    #[arg(long, value_parser = Shard::parse, conflicts_with = "merge")]
    pub shard: Option<Shard>,
    /// Run nothing: join the finished runs of the whole grid into tables and figures.
    #[arg(long)]
    pub merge: bool,
    /// Seeds per scene (>= 1; default 8, quick 2).
    #[arg(long, value_parser = parse::count)]
    pub seeds: Option<u64>,
    /// Particles per scene (>= 2; default 4096, quick 512).
    #[arg(long, value_parser = parse::count)]
    pub n: Option<u64>,
    /// Aspect ratios ξ, comma-separated (each >= 1; overrides the grid's).
    #[arg(long, value_delimiter = ',', value_parser = parse::aspect_ratio)]
    pub xi: Option<Vec<f64>>,
    /// Rod fractions β, comma-separated (each in [0, 1]).
    #[arg(long, value_delimiter = ',', value_parser = parse::unit_interval)]
    pub beta: Option<Vec<f64>>,
    /// Restitution coefficients α, comma-separated (each in (0, 1]).
    #[arg(long, value_delimiter = ',', value_parser = parse::unit_interval)]
    pub alpha: Option<Vec<f64>>,
    /// Packing fraction η (in (0, 0.3); default 0.007).
    #[arg(long, value_parser = parse::positive)]
    pub eta: Option<f64>,
    /// End of each run, T/T(0) (in (0, 1); default 0.01, quick 0.05).
    #[arg(long, value_parser = parse::positive)]
    pub until_temperature: Option<f64>,
    /// Contact damping model of the DEM.
    #[arg(long, value_enum, default_value_t = Damping::ContactMass)]
    pub damping: Damping,
    /// Simulator.
    #[arg(long, value_enum, default_value_t = RunnerChoice::Dem)]
    pub runner: RunnerChoice,
    /// Leave the pair correlation χ(η) out of τ (the paper's ideal-gas comparison).
    #[arg(long)]
    pub no_chi: bool,
    /// Predicted cooling-state ratios (CSV with xi, beta, alpha, t_r_over_t_s,
    /// theta_over_t_r, t_r_over_t — `tables/hcs_ratios.csv`), shown beside the plateaus.
    #[arg(long)]
    pub predicted: Option<PathBuf>,
    /// Executable providing `haff dem` for --runner dem (default: this one).
    #[arg(long)]
    pub dem_exe: Option<PathBuf>,
    /// Extra argument for every `haff dem` call (repeatable, e.g. --dem-arg=--backend --dem-arg=cpu).
    #[arg(long, allow_hyphen_values = true)]
    pub dem_arg: Vec<String>,
    /// Write the tables only, no figures.
    #[arg(long)]
    pub no_figures: bool,
}

/// The grid the arguments select, checked (one-line errors naming the flag).
pub fn grid(a: &CalibrateArgs) -> Result<Grid, HaffError> {
    let mut g = if a.quick {
        Grid::quick()
    } else {
        Grid::paper()
    };
    if let Some(v) = &a.xi {
        g.xi = v.clone();
    }
    if let Some(v) = &a.beta {
        g.beta = v.clone();
    }
    if let Some(v) = &a.alpha {
        if let Some(&bad) = v.iter().find(|&&x| x <= 0.0) {
            return Err(HaffError::range(
                "--alpha",
                bad,
                "each restitution coefficient must be in (0, 1]",
            ));
        }
        g.alpha = v.clone();
    }
    if let Some(s) = a.seeds {
        g.seeds = s;
    }
    if let Some(n) = a.n {
        g.n = n;
    }
    if let Some(e) = a.eta {
        if e >= 0.3 {
            return Err(HaffError::range(
                "--eta",
                e,
                "the packing fraction must be in (0, 0.3)",
            ));
        }
        g.eta = e;
    }
    if let Some(t) = a.until_temperature {
        if t >= 1.0 {
            return Err(HaffError::range(
                "--until-temperature",
                t,
                "the end temperature T/T(0) must be in (0, 1)",
            ));
        }
        g.until_temperature = t;
    }
    g.damping = a.damping;
    grid::check_grid(&g)?;
    Ok(g.normalized())
}

/// The batch-log line for a finished scene: UTC time, `done/total`, the scene, how long
/// it took (or `reused`), the elapsed time and the ETA (the mean time of the scenes run
/// so far times the scenes left, as if every one left must run).
pub fn scene_log_line(
    done: usize,
    total: usize,
    scene: &str,
    reused: bool,
    scene_s: f64,
    elapsed_s: f64,
    ran: usize,
) -> String {
    let what = if reused {
        "reused (finished earlier)".to_string()
    } else {
        format!("ran in {scene_s:.1} s")
    };
    let eta = if done == total {
        "done".to_string()
    } else if ran == 0 {
        "ETA unknown".to_string()
    } else {
        let left = elapsed_s / ran as f64 * (total - done) as f64;
        format!(
            "ETA {}",
            humantime::format_duration(std::time::Duration::from_secs(left.round() as u64))
        )
    };
    format!(
        "haff calibrate: {} scene {done}/{total} {scene} {what}; elapsed {:.1} s; {eta}",
        humantime::format_rfc3339_seconds(std::time::SystemTime::now()),
        elapsed_s
    )
}

/// Run `haff calibrate`.
pub fn run(a: CalibrateArgs) -> anyhow::Result<()> {
    let g = grid(&a)?;
    let runner: Box<dyn SceneRunner> = match a.runner {
        RunnerChoice::Dem => {
            let mut r = ProcessRunner::current()?;
            if let Some(exe) = &a.dem_exe {
                r.exe = exe.clone();
            }
            r.extra_args = a.dem_arg.clone();
            Box::new(r)
        }
        RunnerChoice::MeanField => Box::new(MeanFieldRunner::default()),
    };
    let predictions = a.predicted.as_deref().map(Predictions::read).transpose()?;
    let all = g.scenes();
    if !a.merge {
        let scenes = a.shard.map_or_else(|| all.clone(), |s| s.select(&all));
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = indicatif::ProgressBar::new(scenes.len() as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} scenes  {elapsed_precise} (eta {eta})  {msg}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b
        });
        let start = std::time::Instant::now();
        let mut last = start;
        let mut ran = 0usize;
        let rep = sweep::run_scenes(
            &scenes,
            runner.as_ref(),
            &a.runs,
            &mut |done, total, s, reused| {
                let now = std::time::Instant::now();
                if !reused {
                    ran += 1;
                }
                match &bar {
                    Some(b) => {
                        b.set_message(s.dir_name());
                        b.inc(1);
                    }
                    // No terminal (a batch log): one line per finished scene.
                    None => eprintln!(
                        "{}",
                        scene_log_line(
                            done,
                            total,
                            &s.dir_name(),
                            reused,
                            (now - last).as_secs_f64(),
                            (now - start).as_secs_f64(),
                            ran,
                        )
                    ),
                }
                last = now;
            },
        );
        if let Some(b) = &bar {
            b.finish_and_clear();
        }
        let rep = rep?;
        println!(
            "{} scenes: {} run now, {} reused, in {:.1} s (runs in {})",
            scenes.len(),
            rep.ran,
            rep.reused,
            start.elapsed().as_secs_f64(),
            a.runs.display()
        );
        if let Some(s) = a.shard {
            println!(
                "shard {}/{} finished; when every shard has, join them with `haff calibrate --merge` (same grid flags)",
                s.index, s.count
            );
            return Ok(());
        }
    }
    let o = AnalysisOptions {
        chi: !a.no_chi,
        ..AnalysisOptions::default()
    };
    let loaded = sweep::load_runs(&all, &a.runs, &o)?;
    let cal = calibration::calibrate(&g, &loaded, &o, &runner.name(), predictions.as_ref())?;
    tables::write_tables(&cal, &a.out)?;
    for p in tables::table_paths(&a.out) {
        println!("wrote {}", p.display());
    }
    if !a.no_figures {
        for p in figures::write_all(
            &cal,
            &loaded,
            &a.out.join("figures"),
            predictions.as_ref(),
            &[],
        )? {
            println!("wrote {}", p.display());
        }
    }
    for f in cal.fits.iter().filter(|f| f.beta.is_none()) {
        match (f.value(), f.error()) {
            (Some(fit), Some(err)) => println!(
                "xi = {}, alpha = {}: D_RS fit = {} d^2 (mean field {:.6} d^2, D_RR {:.6} d^2)",
                f.xi,
                f.alpha,
                super::format::with_error(fit, err),
                f.d_rs_exact,
                f.d_rr
            ),
            _ => println!(
                "xi = {}, alpha = {}: D_RS not constrained by this grid (needs 0 < beta < 1)",
                f.xi, f.alpha
            ),
        }
    }
    Ok(())
}
