//! Regression: pair states from runs where a contact was once missed.
use haff::dem::contact::Body;
use haff::dem::event::predict::{PairOutcome, PredictStats, gap_at, rod_pair};

const INERTIA: f64 = 0.3833053822755881;

fn rod(x: [f64; 3], v: [f64; 3], u: [f64; 3], w: [f64; 3]) -> Body {
    Body {
        x,
        v,
        u,
        w,
        half_len: 0.849774502414057,
        radius: 0.28325816747135235,
        rod: true,
    }
}

#[test]
fn side_side_recontact_after_a_collision_is_found() {
    // xi = 4, beta = 0.5, seed 7 at t = 35.5766: two rods just after a side-side collision,
    // which touch again about 0.03 later (the predictor once answered 0.42)
    let a = rod(
        [0.0, 0.0, 0.0],
        [
            -0.1083439355573257,
            -0.2687081714518745,
            0.09186572099744576,
        ],
        [-0.5105051931687387, 0.5455013065611053, 0.6646899820877971],
        [1.0026243382449473, 0.8912511926123198, 0.03861385325326254],
    );
    let b = rod(
        [
            0.43256047590944746,
            0.4675685803919478,
            -0.08863194508489514,
        ],
        [
            -0.4292244083420559,
            -0.21425340398359827,
            -0.0281245707310367,
        ],
        [
            -0.0014292798946377234,
            -0.4709240488904549,
            -0.882172600648877,
        ],
        [0.3467352066293356, -1.244128347604878, 0.6635825876968957],
    );
    let inv_i = 1.0 / INERTIA;
    let mut st = PredictStats::default();
    let out = rod_pair(&a, &b, 1.0, inv_i, &mut st);
    let end = match out {
        PairOutcome::Contact(t) | PairOutcome::ClearUntil(t) => t,
        PairOutcome::Clear => 1.0,
    };
    let m = 100_000;
    for k in 0..=m {
        let t = end * k as f64 / m as f64;
        let g = gap_at(&a, &b, t, inv_i).0;
        assert!(
            g > -1e-9,
            "overlap {g:e} at t = {t} before the predicted {out:?}"
        );
    }
}
