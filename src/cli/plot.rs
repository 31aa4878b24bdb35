//! `haff plot <kind>`: one SVG figure from the committed tables and the run outputs
//! alone (paper Figs. 3–7, and the calculator's speed against error).

use crate::calibrate::calibration::Predictions;
use crate::calibrate::figures;
use crate::calibrate::timeseries::Timeseries;
use crate::dem::state::Damping;
use crate::table::Table;
use std::path::PathBuf;

/// Which figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Kind {
    /// Fig. 6: T/T(0) against τ for all scenes with Haff's law (1 + τ)^-2 (needs d_rs_fit.csv and runs).
    Collapse,
    /// Figs. 3–5: T_R/T_S, θ/T_R, T_R/T against time with equipartition (needs runs).
    Ratios,
    /// Fig. 7: D_RS and D_RR against ξ, theory and fit (needs d_rs_fit.csv).
    DCoefficients,
    /// Calculator time against achieved relative error (needs speed_vs_error.csv).
    SpeedError,
}

/// Arguments of `haff plot`.
#[derive(Debug, clap::Args)]
pub struct PlotArgs {
    /// The figure.
    #[arg(value_enum)]
    pub kind: Kind,
    /// Output: an .svg file (collapse, d-coefficients, speed-error) or a directory (ratios).
    /// Default: tables/figures/<standard name>.
    // the doc comment is clap's help text: "<standard name>" is a placeholder, not HTML
    #[allow(rustdoc::invalid_html_tags)]
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Directory of the tables (d_rs_fit.csv, speed_vs_error.csv).
    #[arg(long, default_value = "tables")]
    pub tables: PathBuf,
    /// Directory of the runs.
    #[arg(long, default_value = "runs")]
    pub runs: PathBuf,
    /// Only runs with this many particles (when the runs directory holds several grids).
    #[arg(long, value_parser = super::parse::count)]
    pub n: Option<u64>,
    /// Only runs with this damping model.
    #[arg(long, value_enum)]
    pub damping: Option<Damping>,
    /// Which seed's run represents each scene.
    #[arg(long, default_value_t = 1, value_parser = super::parse::count)]
    pub seed: u64,
    /// Predicted cooling-state ratios (CSV: xi, beta, alpha, t_r_over_t_s, theta_over_t_r,
    /// t_r_over_t — `tables/hcs_ratios.csv`), drawn on the ratio figures.
    #[arg(long)]
    pub predicted: Option<PathBuf>,
    /// Mean-field curves (`haff evolve` CSVs, DEM column format), drawn on the ratio
    /// figures; repeatable; labelled by file name.
    #[arg(long)]
    pub theory: Vec<PathBuf>,
}

/// Run `haff plot`.
pub fn run(a: PlotArgs) -> anyhow::Result<()> {
    let fig_dir = a.tables.join("figures");
    let damping = a.damping;
    match a.kind {
        Kind::Collapse => {
            let out = a.out.unwrap_or_else(|| fig_dir.join("fig6_collapse.svg"));
            let fits = figures::fit_points(&Table::read(&a.tables.join("d_rs_fit.csv"))?)?;
            let runs = figures::scan_runs(&a.runs, a.n, damping)?;
            let n = figures::collapse(&out, &runs, &fits, a.seed)?;
            println!("wrote {} ({n} series)", out.display());
        }
        Kind::Ratios => {
            let out = a.out.unwrap_or(fig_dir);
            let runs = figures::scan_runs(&a.runs, a.n, damping)?;
            let pred = a.predicted.as_deref().map(Predictions::read).transpose()?;
            let theory = a
                .theory
                .iter()
                .map(|p| {
                    Ok((
                        p.file_stem()
                            .map(|s| format!("theory {}", s.to_string_lossy()))
                            .unwrap_or_default(),
                        Timeseries::read(p)?,
                    ))
                })
                .collect::<anyhow::Result<Vec<_>>>()?;
            let files = figures::ratio_figures(&out, &runs, pred.as_ref(), &theory, a.seed)?;
            anyhow::ensure!(
                !files.is_empty(),
                "no finished runs with rods in {}",
                a.runs.display()
            );
            for f in files {
                println!("wrote {}", f.display());
            }
        }
        Kind::DCoefficients => {
            let out = a
                .out
                .unwrap_or_else(|| fig_dir.join("fig7_d_coefficients.svg"));
            let fits = figures::fit_points(&Table::read(&a.tables.join("d_rs_fit.csv"))?)?;
            let n = figures::d_coefficients(&out, &fits)?;
            println!("wrote {} ({n} series)", out.display());
        }
        Kind::SpeedError => {
            let out = a.out.unwrap_or_else(|| fig_dir.join("speed_vs_error.svg"));
            let n =
                figures::speed_error(&out, &Table::read(&a.tables.join("speed_vs_error.csv"))?)?;
            println!("wrote {} ({n} series)", out.display());
        }
    }
    Ok(())
}
