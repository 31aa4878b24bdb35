//! `haff gamma` as a paper reader uses it (issue 12): a sweep's CSV holds, row by row, the
//! numbers of the single-point calls; ζ, t₀ and the time to a temperature at a packing
//! fraction follow Haff's law; --ratios is the same as the temperatures it stands for;
//! --d-rs changes Γ̃_o by Eq. (15).

use std::process::Command;

fn haff(args: &[&str]) -> std::process::Output {
    let o = Command::new(env!("CARGO_BIN_EXE_haff"))
        .args(args)
        .output()
        .expect("run haff");
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn json(args: &[&str]) -> serde_json::Value {
    let mut a = args.to_vec();
    a.push("--json");
    serde_json::from_slice(&haff(&a).stdout).unwrap()
}

#[test]
fn sweep_csv_matches_single_point_calls() {
    let common = [
        "--alpha",
        "0.9",
        "--eta",
        "0.01",
        "--until-temperature",
        "0.1",
    ];
    let mut args = vec!["gamma", "--xi", "1.5:3:0.75", "--beta", "0,0.5,1"];
    args.extend(common);
    let text = String::from_utf8(haff(&args).stdout).unwrap();
    // pandas-clean: comment lines first, then numbers or empty cells only
    let t = haff::table::Table::parse(&text).unwrap();
    assert!(t.comments[0].starts_with(&format!("haff {} (commit ", env!("CARGO_PKG_VERSION"))));
    assert!(
        t.comments
            .iter()
            .any(|c| c.starts_with("units:") && c.contains("3 k_B T"))
    );
    assert_eq!(t.rows.len(), 3 * 3);
    for r in &t.rows {
        assert!(
            r.iter().all(|c| c.is_empty() || c.parse::<f64>().is_ok()),
            "{r:?}"
        );
    }
    let col = |name: &str| t.numbers(name).unwrap();
    let (xi, beta) = (col("xi"), col("beta"));
    let mut k = 0;
    for x in ["1.5", "2.25", "3"] {
        for b in ["0", "0.5", "1"] {
            assert_eq!((xi[k], beta[k]), (x.parse().ok(), b.parse().ok()));
            let mut a = vec!["gamma", "--xi", x, "--beta", b];
            a.extend(common);
            let j = json(&a);
            // each cell is the single-point value rounded to its error's second
            // significant digit, so it lies within that error of the full value
            for (c, e) in [
                ("gamma_tilde", "gamma_tilde_err"),
                ("gamma_tilde_o", "gamma_tilde_o_err"),
                ("d_rr", "d_rr_err"),
                ("zeta", "zeta_err"),
                ("zeta0", "zeta0_err"),
                ("t0", "t0_err"),
                ("t_until", "t_until_err"),
            ] {
                let v = col(c)[k].unwrap();
                let (jv, je) = (j[c].as_f64().unwrap(), j[e].as_f64().unwrap());
                let bound = je.max(jv.abs() * 4.0 * f64::EPSILON);
                assert!(
                    (v - jv).abs() <= bound,
                    "{c} at xi {x}, beta {b}: {v} vs {jv} ± {je}"
                );
            }
            k += 1;
        }
    }
}

#[test]
fn haff_times_and_ratios() {
    let j = json(&[
        "gamma",
        "--xi",
        "3",
        "--beta",
        "0.5",
        "--alpha",
        "0.8",
        "--density",
        "0.02",
        "--until-temperature",
        "0.25",
    ]);
    let g = j["gamma_tilde"].as_f64().unwrap();
    let eta = 0.02 * std::f64::consts::PI / 6.0;
    let chi = (1.0 - eta / 2.0) / (1.0 - eta).powi(3);
    let zeta0 = (1.0 - 0.64) * 0.02 * chi * g;
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(rel(j["eta"].as_f64().unwrap(), eta) < 1e-15);
    assert!(rel(j["zeta0"].as_f64().unwrap(), zeta0) < 1e-14);
    let t0 = j["t0"].as_f64().unwrap();
    assert!(rel(t0, 2.0 / zeta0) < 1e-14);
    // Haff: T/T(0) = (1 + t/t0)^-2 = 1/4 at t = t0
    assert!(rel(j["t_until"].as_f64().unwrap(), t0) < 1e-14);
    // --ratios T_R/T_S, θ/T_R stands for T_S = 1, T_R, θ = T_R θ/T_R; Γ̃ depends on
    // the ratios only, so any common scale gives the same Γ̃
    let a = json(&["gamma", "--xi", "2", "--beta", "0.5", "--ratios", "0.8,0.5"]);
    let b = json(&[
        "gamma", "--xi", "2", "--beta", "0.5", "--t-s", "2", "--t-r", "1.6", "--theta", "0.8",
    ]);
    let (ga, gb) = (
        a["gamma_tilde"].as_f64().unwrap(),
        b["gamma_tilde"].as_f64().unwrap(),
    );
    assert!(rel(ga, gb) <= 2e-10, "{ga} vs {gb}");
    // --d-rs value: Eq. (15) moves by dΓ̃_o/dD_RS · ΔD_RS = 2β(1−β)/(√π (2β+3)^{3/2}) ΔD_RS
    let c = json(&["gamma", "--xi", "2", "--beta", "0.5", "--d-rs", "10"]);
    let slope = 2.0 * 0.25 / (std::f64::consts::PI.sqrt() * 4f64.powf(1.5));
    let expect =
        c["gamma_tilde_o"].as_f64().unwrap() + slope * (10.0 - c["d_rs"].as_f64().unwrap());
    assert!(rel(c["gamma_tilde_o_chosen"].as_f64().unwrap(), expect) < 1e-12);
}

#[test]
fn d_rs_from_the_committed_table() {
    let table = concat!(env!("CARGO_MANIFEST_DIR"), "/tables/d_rs_fit.csv");
    let t = haff::table::Table::read(std::path::Path::new(table)).unwrap();
    let fits = haff::calibrate::figures::fit_points(&t).unwrap();
    let at = |xi: f64| fits.iter().find(|f| f.xi == xi && f.alpha == 0.9).unwrap();
    // `haff gamma` at ξ, β = 0.5, α = 0.9 with D_RS from the table
    let args = |xi: &'static str| {
        [
            "gamma",
            "--xi",
            xi,
            "--beta",
            "0.5",
            "--alpha",
            "0.9",
            "--d-rs",
            "table",
            "--d-rs-table",
            table,
        ]
    };
    // at a fitted ξ the table's value itself
    let j = json(&args("1.5"));
    assert!(
        (j["d_rs_chosen"].as_f64().unwrap() - at(1.5).d_rs.unwrap()).abs()
            <= 0.5e-3 * at(1.5).d_rs.unwrap() + 1e-9
    );
    // between fits (the committed table fits ξ ∈ {1.25, 1.5, 3}; 2.25 is midway between
    // 1.5 and 3): between the neighbours' ratios to the mean field
    let j = json(&args("2.25"));
    let r = j["d_rs_chosen"].as_f64().unwrap() / j["d_rs"].as_f64().unwrap();
    let (a, b) = (at(1.5), at(3.0));
    let (ra, rb) = (
        a.d_rs.unwrap() / a.d_rs_exact,
        b.d_rs.unwrap() / b.d_rs_exact,
    );
    assert!((r - 0.5 * (ra + rb)).abs() < 1e-12, "{r} vs {ra}, {rb}");
    // outside the table: exit 2 naming --xi
    let o = Command::new(env!("CARGO_BIN_EXE_haff"))
        .args(args("8"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--xi"));
}
