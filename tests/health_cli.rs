//! The failure modes a user meets, against the release binary: bad input gets one line
//! naming the flag (and the user's own path once) with exit 2, a run directory has one
//! writer, signals keep what was computed, extreme temperatures do not overflow.

use std::process::Command;

mod support;
use support::haff;

/// [`support::bad_input`], and the cause of a failed file operation is named at most once.
fn bad_input(args: &[&str], needle: &str) {
    let err = support::bad_input(args, needle);
    assert!(err.matches("os error").count() <= 1, "{err}");
}

#[test]
fn bad_paths_and_values_exit_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let file = d.join("a_file");
    std::fs::write(&file, "x").unwrap();
    let f = file.to_str().unwrap();
    bad_input(
        &[
            "dem",
            "--scene",
            "/dev/zero",
            "--out",
            d.join("o1").to_str().unwrap(),
        ],
        "--scene: /dev/zero: not a regular file",
    );
    let missing = d.join("missing.toml");
    let m = missing.to_str().unwrap();
    bad_input(
        &["dem", "--scene", m, "--out", d.join("o2").to_str().unwrap()],
        "No such file",
    );
    assert_eq!(
        String::from_utf8_lossy(&haff(&["dem", "--scene", m]).stderr)
            .matches(m)
            .count(),
        1
    );
    bad_input(
        &["dem", "--until-time", "1", "--n", "64", "--out", f],
        "exists and is not a directory",
    );
    bad_input(
        &[
            "dem",
            "--until-time",
            "1",
            "--n",
            "64",
            "--out",
            "/proc/haff-x",
        ],
        "--out: /proc/haff-x: cannot create",
    );
    assert!(
        !d.join("o1").exists() && !d.join("o2").exists(),
        "a refused run leaves no directory"
    );
    bad_input(
        &["gamma", "--xi", "-inf", "--beta", "0.5"],
        "'-inf' is not a finite number",
    );
    bad_input(&["calibrate", "--shard", "-1/2"], "--shard");
    bad_input(
        &["gamma", "--xi", "3", "--beta", "0.5", "--samples", "1e9"],
        "is not an integer",
    );
    bad_input(
        &support::args(
            &support::RATES_AT,
            &["1,1,1", "--method", "sampling", "--samples", "1"],
        ),
        "an error bar needs two samples",
    );
    bad_input(
        &["dem", "--until-time", "1", "--until-temperature", "0.5"],
        "cannot be used with",
    );
    bad_input(
        &[
            "dem",
            "--n",
            "100000000",
            "--until-time",
            "1",
            "--out",
            d.join("o3").to_str().unwrap(),
        ],
        "--n: 100000000 needs about",
    );
    bad_input(
        &[
            "calibrate",
            "--alpha",
            "1",
            "--runs",
            d.join("r").to_str().unwrap(),
        ],
        "(0, 1)",
    );
    bad_input(
        &[
            "calibrate",
            "--seeds",
            "1000000000000",
            "--runs",
            d.join("r").to_str().unwrap(),
        ],
        "--seeds: 1000000000000 needs about",
    );
    bad_input(
        &[
            "calibrate",
            "--quick",
            "--n",
            "2",
            "--runs",
            d.join("r").to_str().unwrap(),
            "--out",
            d.join("t").to_str().unwrap(),
        ],
        "--n",
    );
    assert!(
        !d.join("r").exists(),
        "a refused grid leaves no scene directory"
    );
    bad_input(
        &[
            "evolve",
            "--xi",
            "1",
            "--beta",
            "0.5",
            "--alpha",
            "0.9",
            "--out",
            d.join("ev.csv").to_str().unwrap(),
        ],
        "--xi",
    );
    // scene files: the key of a type error, and first_output named as a key, not a flag
    let sc = d.join("s.toml");
    std::fs::write(&sc, "n = 64\nalpha = \"high\"\nuntil_time = 1.0\n").unwrap();
    bad_input(
        &[
            "dem",
            "--scene",
            sc.to_str().unwrap(),
            "--out",
            d.join("o4").to_str().unwrap(),
        ],
        "alpha",
    );
    std::fs::write(&sc, "n = 64\nfirst_output = 0\nuntil_time = 1.0\n").unwrap();
    let o = haff(&[
        "dem",
        "--scene",
        sc.to_str().unwrap(),
        "--out",
        d.join("o5").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("first_output") && !err.contains("--first-output"),
        "{err}"
    );
}

#[test]
fn one_writer_per_run_and_force_and_stale_temporaries() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = out.to_str().unwrap();
    let args = [
        "dem",
        "--n",
        "64",
        "--eta",
        "0.05",
        "--until-time",
        "0.5",
        "--backend",
        "cpu",
        "--quiet",
        "--out",
        o,
    ];
    assert!(haff(&args).status.success());
    let first = std::fs::read(out.join("timeseries.csv")).unwrap();
    bad_input(
        &args,
        "holds a run already; continue it with --resume or replace it with --force",
    );
    std::fs::write(out.join(".timeseries.csv.tmp999999"), "stale").unwrap();
    let mut forced = args.to_vec();
    forced.push("--force");
    assert!(haff(&forced).status.success());
    assert_eq!(
        std::fs::read(out.join("timeseries.csv")).unwrap(),
        first,
        "same seed, same run"
    );
    assert!(
        !out.join(".timeseries.csv.tmp999999").exists(),
        "stale temporary removed"
    );
    // a resumed finished run restores a damaged time series from its checkpoint
    std::fs::write(out.join("timeseries.csv"), &first[..first.len() / 2]).unwrap();
    let mut resumed = args.to_vec();
    resumed.push("--resume");
    assert!(haff(&resumed).status.success());
    assert_eq!(std::fs::read(out.join("timeseries.csv")).unwrap(), first);
    // a held lock refuses a second writer
    let lock = std::fs::OpenOptions::new()
        .write(true)
        .open(out.join(".haff.lock"))
        .unwrap();
    lock.lock().unwrap();
    let o2 = haff(&resumed);
    assert_eq!(o2.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o2.stderr).contains("another haff process"));
}

#[test]
fn sigterm_writes_a_checkpoint_and_the_resume_equals_a_straight_run() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let args = |o: &std::path::Path| -> Vec<String> {
        [
            "dem",
            "--n",
            "512",
            "--beta",
            "0.5",
            "--eta",
            "0.02",
            "--until-time",
            "40",
            "--backend",
            "cpu",
            "--quiet",
            "--out",
            o.to_str().unwrap(),
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    assert!(
        Command::new(env!("CARGO_BIN_EXE_haff"))
            .args(args(&a))
            .status()
            .unwrap()
            .success()
    );
    let mut child = Command::new(env!("CARGO_BIN_EXE_haff"))
        .args(args(&b))
        .spawn()
        .unwrap();
    // wait for the first checkpoint, then SIGTERM
    while !b.join("checkpoint.json").exists() {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    let st = child.wait().unwrap();
    let json = std::fs::read_to_string(b.join("run.json")).unwrap();
    if st.success() {
        // finished before the signal arrived: nothing to test this time
        assert!(json.contains("finished"));
    } else {
        assert_eq!(st.code(), Some(1));
        assert!(json.contains("\"interrupted\""), "{json}");
        let mut r = args(&b);
        r.push("--resume".into());
        assert!(
            Command::new(env!("CARGO_BIN_EXE_haff"))
                .args(&r)
                .status()
                .unwrap()
                .success()
        );
    }
    assert_eq!(
        std::fs::read(a.join("timeseries.csv")).unwrap(),
        std::fs::read(b.join("timeseries.csv")).unwrap(),
        "resumed time series (tau included) bitwise equal to the straight run"
    );
}

#[test]
fn extreme_temperatures_enter_only_through_ratios() {
    let g = |extra: &[&str]| -> f64 {
        let mut a = vec!["gamma", "--xi", "3", "--beta", "0.5", "--json"];
        a.extend_from_slice(extra);
        let o = haff(&a);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["gamma_tilde"].as_f64().unwrap()
    };
    let (a, b) = (g(&["--theta", "1e250"]), g(&["--theta", "1e200"]));
    assert!(a > 1.0 && (a - b).abs() <= 1e-10 * b, "{a} vs {b}");
    let c = g(&["--t-s", "1e-250", "--t-r", "1e-250", "--theta", "1"]);
    assert!((c - b).abs() <= 1e-10 * b, "{c} vs {b}");
    // a fixed sample count is judged against the tolerance, not assumed to meet it
    let o = haff(&[
        "gamma",
        "--xi",
        "3",
        "--beta",
        "0.5",
        "--samples",
        "100",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["tolerance_met"], false);
}

/// `haff tables --points` is checked against the memory before anything is allocated.
#[test]
fn tables_points_beyond_memory_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t.csv");
    bad_input(
        &[
            "tables",
            "--points",
            "1000000000000",
            "--out",
            out.to_str().unwrap(),
        ],
        "--points",
    );
    assert!(!out.exists());
}
