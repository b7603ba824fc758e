//! Files written whole or not at all: a temporary file in the target's folder, fsynced,
//! then renamed over the target (docs/design.md §7: a crash never leaves a half-written file).
//!
//! The temporary files in flight are registered, so that an interrupted process removes
//! them ([`remove_pending`], called by the command line's SIGINT/SIGTERM handler); a
//! temporary left by a process that was killed outright (SIGKILL, power) is removed by
//! the next write to the same target, once its process is gone.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// The temporary files being written now.
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Remove every temporary file being written now (for an interrupted process).
pub fn remove_pending() {
    let list = match PENDING.lock() {
        Ok(l) => l.clone(),
        Err(p) => p.into_inner().clone(),
    };
    for p in list {
        let _ = std::fs::remove_file(p);
    }
}

fn register(p: &Path) {
    if let Ok(mut l) = PENDING.lock() {
        l.push(p.to_path_buf());
    }
}

fn unregister(p: &Path) {
    if let Ok(mut l) = PENDING.lock() {
        l.retain(|x| x != p);
    }
}

/// True if process `pid` exists (Linux: /proc; elsewhere assumed alive).
fn alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        Path::new(&format!("/proc/{pid}")).exists()
    } else {
        true
    }
}

/// Remove `.{name}.tmp.{pid}.{seq}` files beside `path` whose process is gone.
fn remove_stale(path: &Path, name: &str) {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let prefix = format!(".{name}.tmp.");
    for e in entries.flatten() {
        let f = e.file_name();
        let f = f.to_string_lossy();
        let Some(rest) = f.strip_prefix(&prefix) else {
            continue;
        };
        let pid = rest.split('.').next().and_then(|p| p.parse::<u32>().ok());
        if let Some(pid) = pid {
            if pid != std::process::id() && !alive(pid) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// Check, before any work, that `path` can be written: its folder exists, it is not a
/// folder itself, and a file can be created beside it.
pub fn check_writable(path: &Path) -> std::io::Result<()> {
    use std::io::{Error, ErrorKind};
    if path.is_dir() {
        return Err(Error::new(
            ErrorKind::InvalidInput,
            "is a folder, not a file",
        ));
    }
    let name = path
        .file_name()
        .ok_or_else(|| Error::new(ErrorKind::InvalidInput, "not a file path"))?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(Error::new(
            ErrorKind::NotFound,
            format!("the folder {} does not exist", dir.display()),
        ));
    }
    let probe = dir.join(format!(
        ".{}.probe.{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)?;
    std::fs::remove_file(&probe)
}

/// Write bytes to `path` atomically (temporary file in the same folder, then rename).
///
/// The temporary file is `.{name}.tmp.{pid}.{seq}` next to `path`; it is fsynced before
/// the rename and removed on any failure, so on error no file is created or changed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// [`write_atomic`] for output written piece by piece: `fill` writes into a buffered
/// writer on the temporary file (so an output of any size never sits whole in memory);
/// an error from `fill` removes the temporary file like any other failure.
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    static SEQ: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{}: not a file path", path.display()),
        )
    })?;
    let name = name.to_string_lossy();
    remove_stale(path, &name);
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
            Ok(f) => {
                register(&tmp);
                break (tmp, f);
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && attempt < 100 => {
                attempt += 1;
            }
            Err(e) => return Err(e),
        }
    };
    let result = {
        let mut w = std::io::BufWriter::with_capacity(1 << 16, &mut file);
        fill(&mut w).and_then(|()| w.flush())
    }
    .and_then(|()| file.sync_all())
    .and_then(|()| {
        drop(file);
        std::fs::rename(&tmp, path)
    });
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        unregister(&tmp);
        return Err(e);
    }
    unregister(&tmp);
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

/// Write a set of files, each atomically and the set as a whole: every file is written
/// and fsynced to its temporary (`.{name}.set.{pid}.{k}`, registered for
/// [`remove_pending`]) before any is renamed over its target, so a failure (a full
/// disk, an error, a signal) while writing leaves every target as it was; only the
/// renames, in order, come after.
pub fn write_set_atomic(files: &[(PathBuf, Vec<u8>)]) -> std::io::Result<()> {
    let pid = std::process::id();
    let mut staged: Vec<(PathBuf, &Path)> = Vec::with_capacity(files.len());
    let cleanup = |staged: &[(PathBuf, &Path)]| {
        for (tmp, _) in staged {
            let _ = std::fs::remove_file(tmp);
            unregister(tmp);
        }
    };
    for (k, (path, bytes)) in files.iter().enumerate() {
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
        let Some(name) = name else {
            cleanup(&staged);
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!("{}: not a file path", path.display()),
            ));
        };
        let tmp = path.with_file_name(format!(".{name}.set.{pid}.{k}"));
        register(&tmp);
        staged.push((tmp.clone(), path));
        let written = std::fs::File::create(&tmp).and_then(|mut f| {
            f.write_all(bytes)?;
            f.sync_all()
        });
        if let Err(e) = written {
            cleanup(&staged);
            return Err(e);
        }
    }
    for (tmp, path) in &staged {
        if let Err(e) = std::fs::rename(tmp, path) {
            cleanup(&staged);
            return Err(e);
        }
        unregister(tmp);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Tests that register temporaries or call [`remove_pending`] (which removes every
    /// registered one, also another test's) run one at a time.
    static SERIAL: Mutex<()> = Mutex::new(());

    #[test]
    fn a_set_is_written_whole_or_not_at_all() {
        let _one = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.txt"), dir.path().join("b.txt"));
        std::fs::write(&a, b"old a").unwrap();
        // the second target cannot be written (its folder does not exist): a is untouched
        let bad = dir.path().join("no/such/b.txt");
        let set = [(a.clone(), b"new a".to_vec()), (bad, b"new b".to_vec())];
        assert!(write_set_atomic(&set).is_err());
        assert_eq!(std::fs::read(&a).unwrap(), b"old a");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(
            names,
            vec![std::ffi::OsString::from("a.txt")],
            "no temporary left"
        );
        let set = [
            (a.clone(), b"new a".to_vec()),
            (b.clone(), b"new b".to_vec()),
        ];
        write_set_atomic(&set).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"new a");
        assert_eq!(std::fs::read(&b).unwrap(), b"new b");
    }

    #[test]
    fn write_atomic_behaviour() {
        let _one = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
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
    fn stale_temporaries_of_dead_processes_go_and_live_ones_stay() {
        let _one = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        // pid 4194305 is above Linux's largest pid_max (2^22): never alive
        let dead = dir.path().join(".out.csv.tmp.4194305.0");
        let live = dir
            .path()
            .join(format!(".out.csv.tmp.{}.99", std::process::id()));
        std::fs::write(&dead, b"half").unwrap();
        std::fs::write(&live, b"mine").unwrap();
        write_atomic(&path, b"x").unwrap();
        assert!(!dead.exists() || !cfg!(target_os = "linux"));
        assert!(live.exists());
        // an interrupted write's temporaries are removed by remove_pending
        register(&live);
        remove_pending();
        assert!(!live.exists());
        unregister(&live);
    }

    #[test]
    fn writability_is_checked_before_the_work() {
        let dir = tempfile::tempdir().unwrap();
        assert!(check_writable(&dir.path().join("a.json")).is_ok());
        assert!(!dir.path().join("a.json").exists());
        assert!(check_writable(&dir.path().join("nope").join("a.json")).is_err());
        assert!(check_writable(dir.path()).is_err());
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert!(names.is_empty(), "the probe is removed");
    }

    #[test]
    fn relative_path_without_folder() {
        // `with_file_name` keeps a bare relative name in the current folder; only check
        // the temporary name's shape here (no writing into the crate folder).
        let p = Path::new("imu.csv").with_file_name(".imu.csv.tmp.1.0");
        assert_eq!(p, Path::new(".imu.csv.tmp.1.0"));
    }
}
