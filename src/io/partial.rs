//! A run writes its file as `OUT.partial` and renames it to `OUT` when it ends,
//! however it ends, so that a second writer or an open reader of `OUT` never sees a
//! file being truncated or half written.
//!
//! The writing run holds a shared lock (`flock`) on its `.partial` file for as long
//! as it runs. Readers that lock (HDF5's default) take shared locks too, so a running
//! file can be read; a second writer asks for an exclusive lock, which a live run
//! refuses. A `.partial` file that nobody holds was left by a run that was killed:
//! it keeps that run's records, and is replaced only when asked (`--force`).
use std::fs::{File, OpenOptions, TryLockError};
use std::path::{Path, PathBuf};

use super::runfile::OutputError;

/// The `.partial` file of one run, locked while the run writes it.
#[derive(Debug)]
pub struct PartialFile {
    target: PathBuf,
    partial: PathBuf,
    /// Held open for its lock; closed (and unlocked) on drop.
    lock: File,
}

/// Where the run writing `target` writes until it ends.
pub fn partial_path(target: &Path) -> PathBuf {
    let mut name = target.as_os_str().to_owned();
    name.push(".partial");
    PathBuf::from(name)
}

impl PartialFile {
    /// Claim `target`'s `.partial` file: refused while another run writes it, and,
    /// unless `replace_stale`, when a killed run left one behind.
    pub fn claim(target: &Path, replace_stale: bool) -> Result<Self, OutputError> {
        let partial = partial_path(target);
        let err = |message: String| OutputError {
            path: target.display().to_string(),
            message,
        };
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&partial)
            .map_err(|e| err(format!("cannot create {}: {e}", partial.display())))?;
        let was_empty = file.metadata().map(|m| m.len() == 0).unwrap_or(true);
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                return Err(err(format!(
                    "another run is writing it, or a reader holds it open ({} is \
                     locked); wait for that run to end, close the reader, or give \
                     another -o",
                    partial.display()
                )))
            }
            Err(TryLockError::Error(e)) => {
                return Err(err(format!("cannot lock {}: {e}", partial.display())))
            }
        }
        if !was_empty && !replace_stale {
            // Unlock before refusing: the file stays as the killed run left it.
            let _ = file.unlock();
            return Err(err(format!(
                "{} was left by a run that did not end (killed?); it holds that run's \
                 records: rename it to keep them, or give --force to replace it",
                partial.display()
            )));
        }
        file.set_len(0)
            .map_err(|e| err(format!("cannot truncate {}: {e}", partial.display())))?;
        // From exclusive (nobody else had it) to shared: readers may open it now.
        file.lock_shared()
            .map_err(|e| err(format!("cannot lock {}: {e}", partial.display())))?;
        Ok(Self {
            target: target.to_path_buf(),
            partial,
            lock: file,
        })
    }

    /// The file the run writes.
    pub fn path(&self) -> &Path {
        &self.partial
    }

    /// Rename the written file into place (replacing `target`; an open reader of the
    /// old `target` keeps reading the old file).
    pub fn publish(self) -> Result<(), OutputError> {
        std::fs::rename(&self.partial, &self.target).map_err(|e| OutputError {
            path: self.target.display().to_string(),
            message: format!("cannot rename {} into place: {e}", self.partial.display()),
        })?;
        drop(self.lock);
        Ok(())
    }
}

/// Write a file made in one go (`modes -o`, `compare -o`, `stability -o`) through
/// its `.partial` file: `target` appears only complete, and a write that fails or is
/// cut short leaves `target` as it was. `write` gets the path to write.
pub fn write_whole(
    target: &Path,
    replace_stale: bool,
    write: impl FnOnce(&str) -> hdf5::Result<()>,
) -> Result<(), OutputError> {
    let partial = PartialFile::claim(target, replace_stale)?;
    let written = write(&partial.path().to_string_lossy());
    match written {
        Ok(()) => partial.publish(),
        Err(e) => {
            let _ = std::fs::remove_file(partial.path());
            Err(OutputError {
                path: target.display().to_string(),
                message: super::writer::h5_message(&e),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir() -> PathBuf {
        let d = std::env::temp_dir().join(format!("wingdyn-partial-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("temp dir");
        d
    }

    /// While one claim holds the partial file, a second is refused and the first
    /// writer's bytes stay as they are; after it publishes, the target holds them.
    #[test]
    fn a_second_writer_is_refused_and_the_first_file_survives() {
        let target = dir().join("two-writers.h5");
        let _ = std::fs::remove_file(&target);
        let first = PartialFile::claim(&target, false).expect("first claim");
        std::fs::write(first.path(), b"first run").expect("write");
        let second = PartialFile::claim(&target, true).expect_err("second claim");
        assert!(
            second.message.contains("another run is writing"),
            "{second}"
        );
        assert_eq!(std::fs::read(first.path()).expect("read"), b"first run");
        first.publish().expect("publish");
        assert_eq!(std::fs::read(&target).expect("read"), b"first run");
        assert!(!partial_path(&target).exists());
    }

    /// A partial file nobody holds (a killed run's) is kept unless replacing is asked.
    #[test]
    fn a_stale_partial_file_is_kept_unless_forced() {
        let target = dir().join("stale.h5");
        std::fs::write(partial_path(&target), b"killed run").expect("write");
        let e = PartialFile::claim(&target, false).expect_err("stale claim");
        assert!(e.message.contains("--force"), "{e}");
        assert_eq!(
            std::fs::read(partial_path(&target)).expect("read"),
            b"killed run"
        );
        let claim = PartialFile::claim(&target, true).expect("forced claim");
        assert_eq!(std::fs::metadata(claim.path()).expect("meta").len(), 0);
    }
}
