//! Atomic file output: results are written to a temporary file beside the target and
//! renamed into place, so an interrupted run never leaves a partial file behind.

use crate::error::{HaffError, Result};
use std::io::Write;
use std::path::Path;

/// Write `contents` to `path` atomically (temporary file `.NAME.tmpPID` in the same
/// directory, then `rename`). Creates the parent directory if needed. On failure the
/// temporary file is removed and the error names `path` (the user's path, not the
/// temporary one).
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    let io_err = |what: &str, source: std::io::Error| HaffError::Io {
        context: format!("{what} {}", path.display()),
        source,
    };
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| io_err("creating the directory of", e))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let written = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    written.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io_err("writing", e)
    })
}

/// True for the name of a temporary file of [`write_atomic`]: `.NAME.tmpDIGITS`.
pub fn is_temporary_name(name: &str) -> bool {
    name.starts_with('.')
        && name
            .rsplit_once(".tmp")
            .is_some_and(|(_, pid)| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
}

#[cfg(test)]
mod tests {
    #[test]
    fn writes_and_replaces() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sub/x.csv");
        super::write_atomic(&p, b"a").unwrap();
        super::write_atomic(&p, b"bc").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"bc");
        // no temporary file is left behind
        assert_eq!(std::fs::read_dir(p.parent().unwrap()).unwrap().count(), 1);
    }

    #[test]
    fn a_failed_write_names_the_target_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        // the target is a directory: the rename fails after the temporary was written
        let p = dir.path().join("x.csv");
        std::fs::create_dir_all(p.join("inner")).unwrap();
        let e = super::write_atomic(&p, b"a").unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("writing {}", p.display())) && !e.contains(".x.csv.tmp"),
            "{e}"
        );
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
        assert!(super::is_temporary_name(".timeseries.csv.tmp23114"));
        assert!(!super::is_temporary_name("timeseries.csv"));
        assert!(!super::is_temporary_name(".x.tmp"));
    }
}
