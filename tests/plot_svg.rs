//! The SVG figures: well-formed XML, one legend entry per expected series, axis labels
//! with units, and the hooks for predicted ratios and mean-field curves.

use haff::calibrate::Grid;
use haff::calibrate::calibration::Predictions;
use haff::calibrate::figures;
use haff::calibrate::runner::MeanFieldRunner;
use haff::calibrate::sweep::run_scenes;
use haff::plot::{self, Figure, Series, Style};
use haff::table::Table;
use std::path::Path;

fn texts(svg: &str) -> Vec<String> {
    let doc = roxmltree::Document::parse(svg).expect("SVG parses as XML");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text())
        .map(|s| s.trim().to_string())
        .collect()
}

fn file_texts(p: &Path) -> Vec<String> {
    texts(&std::fs::read_to_string(p).unwrap())
}

/// `haff plot speed-error` reads `speed_vs_error.csv` by column name (with `#` header
/// lines and columns in another order) and draws one series per (target, evaluator),
/// log–log, with the axes' units; rows without an achieved error are skipped.
#[test]
fn speed_error_from_the_lead_table() {
    let dir = tempfile::tempdir().unwrap();
    let csv = "# haff accuracy\n# units: seconds\ntarget,evaluator,requested_rel_error,reported_rel_error,achieved_rel_error,samples,seconds\n\
               d_rr,quadrature,1e-6,1e-7,2e-8,,0.0001\nd_rr,quadrature,1e-10,1e-11,3e-12,,0.0003\n\
               d_rr,sampling:lattice,1e-3,1e-3,8e-4,4096,0.002\nd_rr,sampling:lattice,1e-4,1e-4,9e-5,65536,0.03\n\
               gamma,quadrature,1e-8,1e-9,1e-10,,0.0002\ngamma,sampling:importance,1e-3,1e-3,,4096,0.004\n\
               gamma,sampling:importance,1e-4,1e-4,1.1e-4,65536,0.05\n";
    std::fs::write(dir.path().join("speed_vs_error.csv"), csv).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_haff"))
        .args(["plot", "speed-error", "--tables", ".", "--out", "s.svg"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("(4 series)"));
    let t = file_texts(&dir.path().join("s.svg"));
    for s in [
        "d_rr / quadrature",
        "d_rr / sampling:lattice",
        "gamma / quadrature",
        "gamma / sampling:importance",
    ] {
        assert_eq!(t.iter().filter(|x| *x == s).count(), 1, "legend entry {s}");
    }
    assert!(t.iter().any(|x| x == "time [s]"));
    assert!(t.iter().any(|x| x.starts_with("achieved relative error")));
    // missing table: an error naming the file, no panic
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_haff"))
        .args(["plot", "speed-error", "--tables", "nowhere"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("speed_vs_error.csv"));
}

/// Log axes drop non-positive points instead of failing; a figure with nothing drawable
/// is an error, not a panic.
#[test]
fn log_axes_and_empty_figures() {
    let fig = |pts: Vec<(f64, f64)>| Figure {
        title: "t".into(),
        x_label: "x [d]".into(),
        y_label: "y [T0]".into(),
        x_log: true,
        y_log: true,
        series: vec![Series {
            label: "s".into(),
            points: pts,
            style: Style::ErrorBars(vec![0.1, 0.1, 0.1]),
            color: 0,
        }],
    };
    let svg = plot::render(&fig(vec![(0.0, 1.0), (1.0, 2.0), (10.0, 3.0)]), (600, 400)).unwrap();
    assert!(texts(&svg).iter().any(|t| t == "s"));
    assert!(plot::render(&fig(vec![(0.0, 1.0), (-1.0, 2.0)]), (600, 400)).is_err());
}

/// The hook for issue 5: predicted ratios (an `hcs_ratios.csv`-style table) and
/// mean-field curves (`evolve` output, DEM column format) appear on the ratio figures
/// beside the runs and the equipartition value.
#[test]
fn ratio_figures_show_predictions_and_theory_curves() {
    let dir = tempfile::tempdir().unwrap();
    let runs = dir.path().join("runs");
    let grid = Grid {
        xi: vec![2.0],
        beta: vec![0.5],
        alpha: vec![0.9],
        seeds: 1,
        ..Grid::quick()
    };
    let runner = MeanFieldRunner::default();
    run_scenes(&grid.scenes(), &runner, &runs, &mut |_, _, _, _| {}).unwrap();
    let pred = Predictions::from_table(
        &Table::parse("# predicted\nxi,beta,alpha,t_r_over_t_s,theta_over_t_r [1],t_r_over_t,gamma_tilde [d^2]\n2,0.5,0.9,1.01,0.71,0.74,1.0\n3,0.5,0.9,1.0,0.68,0.75,1.0\n").unwrap(),
    )
    .unwrap();
    assert_eq!(
        pred.get(2.0, 0.5, 0.9, haff::calibrate::Ratio::ThetaOverTr),
        Some(0.71)
    );
    // an evolve-like curve: the same format as a DEM run
    let evolve = runner.timeseries(&grid.scenes()[0]).unwrap();
    let scanned = figures::scan_runs(&runs, None, None).unwrap();
    assert_eq!(scanned.len(), 1);
    let files = figures::ratio_figures(
        &dir.path().join("figs"),
        &scanned,
        Some(&pred),
        &[("theory xi=2".into(), evolve)],
        1,
    )
    .unwrap();
    assert_eq!(files.len(), 3);
    for f in &files {
        let t = file_texts(f);
        assert_eq!(
            t.iter().filter(|x| x.starts_with("ξ=2 β=0.5")).count(),
            1,
            "{}",
            f.display()
        );
        assert_eq!(
            t.iter()
                .filter(|x| x.starts_with("predicted ξ=2 β=0.5"))
                .count(),
            1,
            "{}",
            f.display()
        );
        assert_eq!(
            t.iter().filter(|x| *x == "theory xi=2").count(),
            1,
            "{}",
            f.display()
        );
        assert!(
            t.iter().any(|x| x.starts_with("equipartition")),
            "{}",
            f.display()
        );
    }
}
