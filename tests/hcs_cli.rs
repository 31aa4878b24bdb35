//! `haff hcs` and `haff evolve` on the command line: JSON equal to the library's numbers,
//! the DEM's column names, and one-line errors with exit status 2.

mod support;

use haff::geometry::Rod;
use haff::theory::hcs::{self, HcsOptions};
use haff::theory::partial;
use haff::theory::{Method, Temperatures};

use support::{RATES_AT, bad_input, haff};

const Q: Method = Method::Quadrature { rel_tol: 1e-12 };

#[test]
fn hcs_cli_json_and_bad_input() {
    let o = haff(&[
        "hcs", "--xi", "2", "--beta", "0.5", "--alpha", "0.9", "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in [
        "t_r_over_t_s",
        "theta_over_t_r",
        "t_r_over_t",
        "gamma_tilde",
        "gamma_tilde_over_gamma_o",
        "relaxation_rates",
        "zeta",
        "units",
        "version",
        "method",
    ] {
        assert!(v.get(key).is_some(), "missing {key}: {v}");
    }
    // the CLI prints what the library computes
    let st = hcs::cooling_state(2.0, 0.5, 0.9, HcsOptions::default()).unwrap();
    assert_eq!(v["theta_over_t_r"].as_f64().unwrap(), st.theta_over_t_r);
    assert_eq!(v["relaxation_rates"].as_array().unwrap().len(), 2);
    // no spheres: T_R/T_S is null, one relaxation rate
    let o = haff(&[
        "hcs", "--xi", "3", "--beta", "1", "--alpha", "0.9", "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        v["t_r_over_t_s"].is_null() && v["relaxation_rates"].as_array().unwrap().len() == 1,
        "{v}"
    );
    // bad input: one line naming the flag, exit status 2, no panic
    for (args, flag) in [
        (
            vec!["hcs", "--xi", "0.5", "--beta", "0.5", "--alpha", "0.9"],
            "--xi",
        ),
        (
            vec!["hcs", "--xi", "2", "--beta", "1.5", "--alpha", "0.9"],
            "--beta",
        ),
        (
            vec!["hcs", "--xi", "2", "--beta", "0.5", "--alpha=-0.1"],
            "--alpha",
        ),
        (
            vec!["hcs", "--xi", "1", "--beta", "0.5", "--alpha", "0.9"],
            "--xi",
        ),
        (
            vec![
                "hcs", "--xi", "2", "--beta", "0.5", "--alpha", "0.9", "--nodes", "2",
            ],
            "--nodes",
        ),
    ] {
        bad_input(&args, flag);
    }
}

#[test]
fn evolve_cli_writes_the_dem_columns() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("evolve.csv");
    let o = haff(&[
        "evolve",
        "--xi",
        "2",
        "--beta",
        "1",
        "--alpha",
        "0.9",
        "--until-temperature",
        "0.1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.lines()
            .take_while(|l| l.starts_with('#'))
            .any(|l| l.contains("units"))
    );
    let mut rows = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = rows.next().unwrap().split(',').collect();
    assert_eq!(
        header,
        [
            "time [d sqrt(m/T0)]",
            "tau [1]",
            "T [T0]",
            "T_S [T0]",
            "T_R [T0]",
            "theta [T0]"
        ]
    );
    let data: Vec<Vec<&str>> = rows.map(|l| l.split(',').collect()).collect();
    assert!(data.len() > 20);
    // T(0) = 1 at equal energy per degree of freedom; no spheres: T_S empty, never 0
    let first: Vec<f64> = [0, 1, 2, 4, 5]
        .iter()
        .map(|&i| data[0][i].parse().unwrap())
        .collect();
    assert_eq!(first[..3], [0.0, 0.0, 1.0]);
    assert!((first[4] / first[3] - 2.0 / 3.0).abs() < 1e-14);
    assert!(data.iter().all(|r| r[3].is_empty()));
    let last_t: f64 = data.last().unwrap()[2].parse().unwrap();
    assert!(last_t <= 0.1 && last_t > 0.05);
    // bad input
    for (args, flag) in [
        (
            vec![
                "evolve", "--xi", "2", "--beta", "0.5", "--alpha", "1", "--out",
            ],
            "--until-time",
        ),
        (
            vec![
                "evolve",
                "--xi",
                "2",
                "--beta",
                "0.5",
                "--alpha",
                "0.9",
                "--until-temperature",
                "2",
                "--out",
            ],
            "--until-temperature",
        ),
        (
            vec![
                "evolve", "--xi", "2", "--beta", "0.5", "--alpha", "0.9", "--theta0", "0", "--out",
            ],
            "--theta0",
        ),
    ] {
        bad_input(&support::args(&args, &[out.to_str().unwrap()]), flag);
    }
}

#[test]
fn rates_at_cli_prints_the_library_rates() {
    let o = haff(&support::args(
        &RATES_AT,
        &["1,0.5,2", "--method", "quadrature", "--json"],
    ));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rod = Rod::new(3.0).unwrap();
    let t = Temperatures {
        t_s: 1.0,
        t_r: 0.5,
        theta: 2.0,
    };
    let r = partial::partial_rates(&rod, 0.5, 0.9, &t, Q).unwrap();
    assert_eq!(v["dtheta_dt"]["rr"].as_f64().unwrap(), r.theta.rr.value);
    assert_eq!(v["dt_s_dt"]["total"].as_f64().unwrap(), r.t_s.total.value);
    // a malformed state is a one-line usage error naming the flag
    bad_input(&support::args(&RATES_AT, &["1,0.5"]), "--rates-at");
}
