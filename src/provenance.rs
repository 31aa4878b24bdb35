//! Provenance: the program version and the git commit it was built from (recorded by
//! `src/build.rs`; `HAFF_COMMIT` at build time overrides it, `unknown` without git).
//! Every output file names them, with the seed and the scene where there is one.

/// Program version (`Cargo.toml`).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// Git commit (12 hex digits) of the build, or `unknown`.
pub const COMMIT: &str = env!("HAFF_COMMIT");

/// `haff 0.1.0 (commit 0123456789ab)`: the program line of every output file.
pub fn program() -> String {
    format!("haff {VERSION} (commit {COMMIT})")
}

/// The provenance lines of an output file about one scene: program and commit with what
/// the file holds, the seed, and the whole scene as one line of JSON (so that the run can
/// be repeated). For `#` comment headers (CSV) and the comment line of snapshots.
pub fn scene_lines(what: &str, seed: u64, scene: &impl serde::Serialize) -> [String; 3] {
    [
        format!("{} — {what}", program()),
        format!("seed: {seed}"),
        format!(
            "scene: {}",
            serde_json::to_string(scene).unwrap_or_else(|e| format!("(unprintable: {e})"))
        ),
    ]
}
