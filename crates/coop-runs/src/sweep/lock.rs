//! The output directory's advisory locks (flock(2), released by the OS when the process ends,
//! however it ends): a sweep without `--shard` holds `DIR/.coop-sweep.lock` exclusively; a part
//! holds it shared and `DIR/.coop-sweep.part-I-of-N.lock` exclusively. So a second sweep into the
//! same directory, or a second run of the same part, refuses at once, naming the holder's pid
//! (each holder writes its pid into the file it holds exclusively), while the parts of one
//! sharded sweep may share a directory.

use std::fs::File;
use std::path::{Path, PathBuf};

use super::error::SweepError;
use super::plan::Shard;

const MAIN: &str = ".coop-sweep.lock";
const PART_PREFIX: &str = ".coop-sweep.part-";

/// The locks a running sweep holds on its output directory (released when dropped).
pub(crate) struct OutLock {
    dir: PathBuf,
    main: File,
    /// The part's own lock (None without `--shard`).
    part: Option<(Shard, File)>,
    /// The main lock is held exclusively (without `--shard`, or a part during `--redo`).
    exclusive: bool,
}

#[derive(Clone, Copy)]
enum Mode {
    Shared,
    Exclusive,
}

/// Takes the lock without waiting: Ok(false) when someone else holds a conflicting one.
#[cfg(unix)]
fn try_lock(f: &File, mode: Mode) -> std::io::Result<bool> {
    use std::os::unix::io::AsRawFd;
    let op = match mode {
        Mode::Shared => libc::LOCK_SH,
        Mode::Exclusive => libc::LOCK_EX,
    };
    // SAFETY: flock on a file descriptor this `File` owns; no memory is passed.
    if unsafe { libc::flock(f.as_raw_fd(), op | libc::LOCK_NB) } == 0 {
        return Ok(true);
    }
    let e = std::io::Error::last_os_error();
    if e.kind() == std::io::ErrorKind::WouldBlock {
        Ok(false)
    } else {
        Err(e)
    }
}

/// Without flock(2) (not Unix) the directory is not locked.
#[cfg(not(unix))]
fn try_lock(_f: &File, _mode: Mode) -> std::io::Result<bool> {
    Ok(true)
}

fn open(path: &Path) -> Result<File, SweepError> {
    std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(|source| SweepError::Io {
            what: "cannot open the lock file",
            path: path.to_path_buf(),
            source,
        })
}

fn lock_err(path: &Path) -> impl FnOnce(std::io::Error) -> SweepError + '_ {
    move |source| SweepError::Io {
        what: "cannot lock",
        path: path.to_path_buf(),
        source,
    }
}

/// Writes this process's pid into a file it holds exclusively.
fn write_pid(f: &File) {
    use std::io::{Seek, Write};
    let mut f = f;
    let _ = f.set_len(0);
    let _ = f.rewind();
    let _ = write!(f, "{}", std::process::id());
}

fn read_pid(path: &Path) -> Option<u32> {
    std::fs::read_to_string(path).ok()?.trim().parse().ok()
}

fn pid_text(pid: Option<u32>) -> String {
    pid.map_or_else(|| "pid unknown".to_string(), |p| format!("pid {p}"))
}

/// The parts running in `dir` now (held part locks), as `part I of N (pid P)`.
fn running_parts(dir: &Path) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for e in entries.filter_map(Result::ok) {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = name
            .strip_prefix(PART_PREFIX)
            .and_then(|r| r.strip_suffix(".lock"))
        else {
            continue;
        };
        let held = File::open(e.path())
            .ok()
            .is_some_and(|f| matches!(try_lock(&f, Mode::Shared), Ok(false)));
        if held {
            let part = rest.replace("-of-", " of ");
            out.push(format!("part {part} ({})", pid_text(read_pid(&e.path()))));
        }
    }
    out.sort();
    out
}

fn busy(dir: &Path, message: String) -> SweepError {
    SweepError::Locked {
        path: dir.to_path_buf(),
        message: format!("{message}; wait for it to end, or use another --out"),
    }
}

impl OutLock {
    /// Locks `dir` for a sweep (of part `shard`, if given), refusing when another holds it.
    pub(crate) fn acquire(dir: &Path, shard: Option<Shard>) -> Result<OutLock, SweepError> {
        let main_path = dir.join(MAIN);
        let main = open(&main_path)?;
        let Some(s) = shard else {
            if !try_lock(&main, Mode::Exclusive).map_err(lock_err(&main_path))? {
                let parts = running_parts(dir);
                let who = if parts.is_empty() {
                    format!("{})", pid_text(read_pid(&main_path)))
                } else {
                    format!("parts of a sharded sweep: {})", parts.join(", "))
                };
                return Err(busy(
                    dir,
                    format!("another coop sweep is running into this directory ({who}"),
                ));
            }
            write_pid(&main);
            return Ok(OutLock {
                dir: dir.to_path_buf(),
                main,
                part: None,
                exclusive: true,
            });
        };
        if !try_lock(&main, Mode::Shared).map_err(lock_err(&main_path))? {
            return Err(busy(
                dir,
                format!(
                    "another coop sweep is running into this directory, all of its runs ({})",
                    pid_text(read_pid(&main_path))
                ),
            ));
        }
        let part_path = dir.join(format!("{PART_PREFIX}{}-of-{}.lock", s.index, s.count));
        let part = open(&part_path)?;
        if !try_lock(&part, Mode::Exclusive).map_err(lock_err(&part_path))? {
            return Err(busy(
                dir,
                format!(
                    "part {} of {} is already running into this directory ({})",
                    s.index,
                    s.count,
                    pid_text(read_pid(&part_path))
                ),
            ));
        }
        write_pid(&part);
        Ok(OutLock {
            dir: dir.to_path_buf(),
            main,
            part: Some((s, part)),
            exclusive: false,
        })
    }

    /// `--redo` of a part: the whole directory for the time of clearing it (refused while other
    /// parts run there).
    pub(crate) fn exclusive_for_redo(&mut self) -> Result<(), SweepError> {
        if self.exclusive {
            return Ok(());
        }
        let main_path = self.dir.join(MAIN);
        if !try_lock(&self.main, Mode::Exclusive).map_err(lock_err(&main_path))? {
            let others: Vec<String> = running_parts(&self.dir)
                .into_iter()
                .filter(|p| !p.ends_with(&format!("(pid {}))", std::process::id())))
                .collect();
            return Err(busy(
                &self.dir,
                format!(
                    "--redo removes the previous results, which needs the directory to itself, \
                     but other parts are running into it ({})",
                    others.join(", ")
                ),
            ));
        }
        self.exclusive = true;
        Ok(())
    }

    /// A part back to sharing the directory with the other parts (after `--redo`).
    pub(crate) fn shared_again(&mut self) -> Result<(), SweepError> {
        if self.part.is_none() || !self.exclusive {
            return Ok(());
        }
        let main_path = self.dir.join(MAIN);
        try_lock(&self.main, Mode::Shared).map_err(lock_err(&main_path))?;
        self.exclusive = false;
        Ok(())
    }
}

impl Drop for OutLock {
    /// Clears the pid this process wrote (closing the files releases the locks).
    fn drop(&mut self) {
        match &self.part {
            Some((_, f)) => {
                let _ = f.set_len(0);
            }
            None => {
                let _ = self.main.set_len(0);
            }
        }
    }
}
