//! `haff dem --engine event` on the command line: soft-only flags are refused by name with
//! exit 2; a short run writes the soft engine's columns, run.json says which engine ran,
//! and `--resume` of a finished run leaves the files as they are.

mod support;

fn haff(args: &[&str]) -> (i32, String) {
    let o = support::haff(args);
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn soft_only_flags_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let out = out.to_str().unwrap();
    for (args, flag) in [
        (vec!["--overlap-tol", "0.01"], "--overlap-tol"),
        (vec!["--steps-per-contact", "60"], "--steps-per-contact"),
        (vec!["--skin", "0.5"], "--skin"),
        (vec!["--damping", "reduced-mass"], "--damping"),
        (vec!["--backend", "gpu"], "--backend gpu"),
    ] {
        let mut a = vec![
            "dem",
            "--engine",
            "event",
            "--until-time",
            "1",
            "--out",
            out,
            "--quiet",
        ];
        a.extend(args.iter());
        let (code, err) = haff(&a);
        assert_eq!(code, 2, "{args:?}: exit {code}, {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(flag), "{args:?}: {err}");
    }
}

#[test]
fn an_event_run_writes_the_same_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let o = out.to_str().unwrap();
    let args = [
        "dem",
        "--engine",
        "event",
        "--n",
        "600",
        "--beta",
        "0.5",
        "--xi",
        "2",
        "--eta",
        "0.02",
        "--until-temperature",
        "0.5",
        "--snapshot-every",
        "2",
        "--out",
        o,
        "--quiet",
    ];
    let (code, err) = haff(&args);
    assert_eq!(code, 0, "{err}");
    let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    // Provenance lines start with `#`; the header is the first other line.
    let mut data = ts.lines().filter(|l| !l.starts_with('#'));
    let header = data.next().unwrap();
    assert_eq!(header.split(',').count(), haff::dem::observe::COLUMNS.len());
    let rows = data.count();
    assert!(rows >= 3, "{ts}");
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["engine"], "event");
    assert!(run["status"].as_str().unwrap().starts_with("finished"));
    assert!(run["engine_work"]["collisions"].as_u64().unwrap() > 0);
    let snaps = std::fs::read_dir(out.join("snapshots")).unwrap().count();
    assert_eq!(snaps, rows.div_ceil(2), "every 2nd output time");
    let (code, err) = haff(&[&args[..], &["--resume"]].concat());
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        std::fs::read_to_string(out.join("timeseries.csv")).unwrap(),
        ts
    );
}
