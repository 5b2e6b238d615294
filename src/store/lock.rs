//! Advisory locks on a results directory, so that two processes never write the same files.
//!
//! A whole run and a merge hold `DIR/.wlppm.lock` exclusively. A shard holds it shared, and its
//! own `DIR/.wlppm-shard-IIII-of-NNNN.lock` exclusively: the shards of one run may share the
//! directory, but the same shard twice (a Slurm requeue racing its original, a job array
//! submitted twice), a whole run over running shards, and a merge of shards still running are
//! refused with exit code 2 before anything is written.
//!
//! The locks are `flock`-style locks held through open files: the operating system releases
//! them when the process ends, however it ends (kill -9 included), so a crash never leaves a
//! stale lock to clean up. The lock files themselves are empty and stay in the directory
//! (deleting a lock file while another process holds it would let a third lock a new file of
//! the same name). A file system without lock support (some network mounts) gives a warning and
//! the run goes on unprotected.

use std::fs::{File, OpenOptions, TryLockError};
use std::path::{Path, PathBuf};

use super::manifest::Shard;
use crate::error::{Error, Result};

/// The directory-wide lock file.
pub const DIR_LOCK: &str = ".wlppm.lock";

/// What a process is about to do in a results directory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LockRole {
    /// A run of the whole study (exclusive).
    Whole,
    /// One shard of a run (shared with the other shards, exclusive for this shard).
    Shard(Shard),
    /// Merging shard outputs (exclusive).
    Merge,
}

/// Held locks on a results directory; dropping it releases them.
#[derive(Debug)]
pub struct DirLock {
    dir: PathBuf,
    _held: Vec<File>,
    /// Set when the file system could not lock: the run is not protected.
    pub warning: Option<String>,
}

impl DirLock {
    /// The locked directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }
}

/// The lock file of one shard.
pub fn shard_lock_name(s: Shard) -> String {
    format!(".wlppm-shard-{:04}-of-{:04}.lock", s.index, s.count)
}

/// Whether `name` is one of the lock files of [`lock_dir`].
pub fn is_lock_file(name: &str) -> bool {
    name == DIR_LOCK || (name.starts_with(".wlppm-shard-") && name.ends_with(".lock"))
}

/// Takes the locks `role` needs in the existing directory `dir`, without waiting: a lock held
/// by another process is an input error naming the directory and what holds it.
pub fn lock_dir(dir: &Path, role: LockRole) -> Result<DirLock> {
    let mut lock = DirLock { dir: dir.to_path_buf(), _held: Vec::new(), warning: None };
    let what = match role {
        LockRole::Whole => "run the whole study",
        LockRole::Merge => "merge",
        LockRole::Shard(_) => "run this shard",
    };
    // The directory lock first (shared for a shard), then the shard's own.
    let dir_path = dir.join(DIR_LOCK);
    let shared = matches!(role, LockRole::Shard(_));
    if !take(&dir_path, shared, &mut lock)? {
        let holder = if shared {
            "a whole run or a merge is writing it"
        } else {
            "another wlppm run, shard or merge is writing it"
        };
        return Err(busy(dir, &dir_path, what, holder));
    }
    if let LockRole::Shard(s) = role {
        let p = dir.join(shard_lock_name(s));
        if !take(&p, false, &mut lock)? {
            let holder = format!("shard {}/{} is already running in it", s.index, s.count);
            return Err(busy(dir, &p, what, &holder));
        }
    }
    Ok(lock)
}

/// Tries to lock `path` (created if missing); false if another process holds it.
fn take(path: &Path, shared: bool, lock: &mut DirLock) -> Result<bool> {
    let file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(|e| Error::io(path, e))?;
    let got = if shared { file.try_lock_shared() } else { file.try_lock() };
    match got {
        Ok(()) => {
            lock._held.push(file);
            Ok(true)
        }
        Err(TryLockError::WouldBlock) => Ok(false),
        Err(TryLockError::Error(e)) => {
            lock.warning.get_or_insert_with(|| {
                format!(
                    "could not lock {} ({e}); nothing stops a second process from writing the same files",
                    path.display()
                )
            });
            Ok(true)
        }
    }
}

fn busy(dir: &Path, lock: &Path, what: &str, holder: &str) -> Error {
    Error::input(
        dir.display().to_string(),
        "--out",
        format!("cannot {what} here: {holder} (it holds {})", lock.display()),
        Some("wait for it to finish (or stop it), or use another directory"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shard(index: u32, count: u32) -> LockRole {
        LockRole::Shard(Shard { index, count })
    }

    #[test]
    fn shards_share_a_directory_but_nothing_else_does() {
        // flock locks belong to open files, so one process can play several.
        let tmp = tempfile::tempdir().unwrap();
        let d = tmp.path();
        let s0 = lock_dir(d, shard(0, 2)).unwrap();
        assert!(s0.warning.is_none());
        let s1 = lock_dir(d, shard(1, 2)).expect("another shard may run beside it");
        let again = lock_dir(d, shard(0, 2)).unwrap_err().to_string();
        assert!(
            again.contains("shard 0/2 is already running") && again.contains(".wlppm-shard-0000-of-0002.lock"),
            "{again}"
        );
        for role in [LockRole::Whole, LockRole::Merge] {
            let e = lock_dir(d, role).unwrap_err();
            assert!(matches!(e, Error::Input { .. }) && e.to_string().contains(DIR_LOCK), "{e}");
        }
        drop(s0);
        let s0 = lock_dir(d, shard(0, 2)).expect("released on drop");
        drop((s0, s1));
        let whole = lock_dir(d, LockRole::Whole).expect("all shards gone");
        let e = lock_dir(d, shard(1, 2)).unwrap_err().to_string();
        assert!(e.contains("a whole run or a merge is writing it"), "{e}");
        assert!(lock_dir(d, LockRole::Merge).is_err());
        drop(whole);
        assert!(lock_dir(d, LockRole::Merge).is_ok());
        let mut names: Vec<String> =
            std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        assert_eq!(names, [".wlppm-shard-0000-of-0002.lock", ".wlppm-shard-0001-of-0002.lock", DIR_LOCK]);
        assert!(names.iter().all(|n| is_lock_file(n)));
        assert!(!is_lock_file("manifest.json") && !is_lock_file(".wlppm-shard-x"));
    }
}
