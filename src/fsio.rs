//! Files written whole or not at all: a temporary file in the target's folder, fsynced,
//! then renamed over the target (docs/design.md §7: a crash never leaves a half-written file).

use std::io::Write as _;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

/// Write bytes to `path` atomically (temporary file in the same folder, then rename).
///
/// The temporary file is `.{name}.tmp.{pid}.{seq}` next to `path`; it is fsynced before
/// the rename and removed on any failure, so on error no file is created or changed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    static SEQ: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{}: not a file path", path.display()),
        )
    })?;
    let name = name.to_string_lossy();
    let pid = std::process::id();
    // Find a fresh temporary name (a stale one may be left by a killed process).
    let mut attempt = 0;
    let (tmp, mut file) = loop {
        let seq = SEQ.fetch_add(1, Ordering::Relaxed);
        let tmp = path.with_file_name(format!(".{name}.tmp.{pid}.{seq}"));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(f) => break (tmp, f),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && attempt < 100 => {
                attempt += 1;
            }
            Err(e) => return Err(e),
        }
    };
    let result = file
        .write_all(bytes)
        .and_then(|()| file.sync_all())
        .and_then(|()| {
            drop(file);
            std::fs::rename(&tmp, path)
        });
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    // Make the rename itself durable (best effort; not possible on every platform).
    #[cfg(unix)]
    if let Some(dir) = path.parent() {
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_atomic_behaviour() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.txt");
        write_atomic(&path, b"first").unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("out.txt")]);

        // Missing folder: an error, and nothing is created.
        let missing = dir.path().join("no_such_dir").join("out.txt");
        assert!(write_atomic(&missing, b"x").is_err());
        assert!(!missing.exists());
        assert!(!dir.path().join("no_such_dir").exists());

        // The target is a folder: the rename fails and the temporary file is removed.
        let sub = dir.path().join("sub");
        std::fs::create_dir(&sub).unwrap();
        std::fs::write(sub.join("keep"), b"k").unwrap();
        assert!(write_atomic(&sub, b"x").is_err());
        let mut names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        names.sort();
        assert_eq!(
            names,
            vec![std::ffi::OsString::from("out.txt"), "sub".into()]
        );

        // No file name at all.
        assert!(write_atomic(Path::new("/"), b"x").is_err());
    }

    #[test]
    fn relative_path_without_folder() {
        // `with_file_name` keeps a bare relative name in the current folder; only check
        // the temporary name's shape here (no writing into the crate folder).
        let p = Path::new("imu.csv").with_file_name(".imu.csv.tmp.1.0");
        assert_eq!(p, Path::new(".imu.csv.tmp.1.0"));
    }
}
