//! Command-line interface. Each subcommand lives in its own file with its `Args` struct
//! and a `run` function; physics modules never print, this layer does.

pub use crate::format;

pub mod accuracy;
pub mod calibrate;
pub mod dem;
pub mod evolve;
pub mod gamma;
pub mod hcs;
pub mod plot;
pub mod tables;

use clap::{Parser, Subcommand};

/// Kinetic theory and DEM of the homogeneous cooling of sphere–rod mixtures.
#[derive(Debug, Parser)]
#[command(name = "haff", version, about, long_about = None)]
pub struct Cli {
    /// The job to run.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Cooling coefficient Γ̃ of Eq. (12) for a mixture, with its error.
    Gamma(gamma::GammaArgs),
    /// Write the D_RR, D_RS table of Eq. (15) (tables/d_rr_d_rs.csv).
    Tables(tables::TablesArgs),
    /// Measure speed against error of the evaluators (tables/speed_vs_error.csv).
    Accuracy(accuracy::AccuracyArgs),
    /// Predicted homogeneous cooling state: T_R/T_S, θ/T_R, ζ, relaxation rates (or --table).
    Hcs(hcs::HcsArgs),
    /// Mean-field evolution of T_S, T_R, θ in time, written as a CSV.
    Evolve(evolve::EvolveArgs),
    /// Simulate a freely cooling sphere–rod gas (DEM) and write its cooling history.
    Dem(dem::DemArgs),
    /// Run the DEM calibration sweep: plateaus, the D_RS fit, tables and figures.
    Calibrate(calibrate::CalibrateArgs),
    /// Draw one figure (SVG) from the tables and runs.
    Plot(plot::PlotArgs),
}

/// Parse the process arguments. Every subcommand accepts negative numbers as values (so
/// `--alpha -0.1` reaches the range check and gets its one-line message).
pub fn parse_args() -> Result<Cli, clap::Error> {
    use clap::{CommandFactory, FromArgMatches};
    let cmd = Cli::command().mut_subcommands(|s| s.allow_negative_numbers(true));
    Cli::from_arg_matches(&cmd.try_get_matches()?)
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Gamma(a) => gamma::run(a),
        Command::Tables(a) => tables::run(a),
        Command::Accuracy(a) => accuracy::run(a),
        Command::Hcs(a) => hcs::run(a),
        Command::Evolve(a) => evolve::run(a),
        Command::Dem(a) => dem::run_dem(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::Plot(a) => plot::run(a),
    }
}

/// Exit status for an error: 2 for bad input (a value out of its range), 1 otherwise.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    use crate::calibrate::CalibrateError;
    let haff =
        e.downcast_ref::<crate::HaffError>()
            .or_else(|| match e.downcast_ref::<CalibrateError>() {
                Some(CalibrateError::Haff(h)) => Some(h),
                _ => None,
            });
    match haff {
        Some(crate::HaffError::OutOfRange { .. }) => 2,
        _ => 1,
    }
}

/// Print a clap error. Help and version go to stdout with status 0; a usage error is
/// reduced to its first line (it names the flag and, through our value parsers, the
/// allowed range) and exits with status 2.
pub fn report_parse_error(e: clap::Error) -> std::process::ExitCode {
    use clap::error::ErrorKind;
    match e.kind() {
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => {
            let _ = e.print();
            std::process::ExitCode::SUCCESS
        }
        _ => {
            let text = e.render().to_string();
            let first = text
                .lines()
                .find(|l| !l.trim().is_empty())
                .unwrap_or("error: invalid command line");
            eprintln!("{}", first.trim_end());
            std::process::ExitCode::from(2)
        }
    }
}

/// Value parsers shared by the subcommands: each returns a one-line message naming the
/// allowed range (clap prefixes it with the flag).
pub mod parse {
    /// A finite number `>= 1` (aspect ratio ξ).
    pub fn aspect_ratio(s: &str) -> Result<f64, String> {
        finite(s).and_then(|x| {
            if x >= 1.0 {
                Ok(x)
            } else {
                Err(format!("{x} is out of range: must be >= 1"))
            }
        })
    }

    /// A number in the closed interval [0, 1] (composition β, restitution α).
    pub fn unit_interval(s: &str) -> Result<f64, String> {
        finite(s).and_then(|x| {
            if (0.0..=1.0).contains(&x) {
                Ok(x)
            } else {
                Err(format!("{x} is out of range: must be in [0, 1]"))
            }
        })
    }

    /// A finite number `> 0` (temperatures, tolerances).
    pub fn positive(s: &str) -> Result<f64, String> {
        finite(s).and_then(|x| {
            if x > 0.0 {
                Ok(x)
            } else {
                Err(format!("{x} is out of range: must be > 0"))
            }
        })
    }

    /// An integer `>= 1` (sample counts, grid points).
    pub fn count(s: &str) -> Result<u64, String> {
        match s.trim().parse::<u64>() {
            Ok(n) if n >= 1 => Ok(n),
            _ => Err(format!("'{s}' is out of range: must be an integer >= 1")),
        }
    }

    fn finite(s: &str) -> Result<f64, String> {
        match s.trim().parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(format!("'{s}' is not a finite number")),
        }
    }
}
