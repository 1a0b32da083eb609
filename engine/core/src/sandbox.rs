//! Trial reads of a user's file in a child process, for readers that call into a C library.
//!
//! libhdf5 (1.10, as Debian ships it) trusts the sizes stored inside a file: fuzzing found a
//! damaged variable-length string that makes it copy 64 GB, and a damaged size field that makes
//! it allocate 383 GB, far below any check the Rust readers can make (`fuzz/report.md`). Those
//! faults would take the studio or a training run down with the file. So every HDF5 reader first
//! reads its file in a forked child with a bounded address space and a time limit; a crash, a
//! refused allocation or a hang there becomes an error naming the file, and only a file the child
//! read cleanly is read again in this process. The same isolation browsers give their image and
//! font decoders; the price is reading a good file twice.

use std::path::Path;
use std::time::Duration;

/// Why the trial read of a file failed.
#[derive(Debug, thiserror::Error)]
pub enum TrialError {
    /// The reader refused the file; its own message, which names the file.
    #[error("{0}")]
    Refused(String),
    /// The library died on the file (a signal, a sanitizer report or a refused allocation).
    #[error(
        "{file}: the HDF5 library failed reading this file ({how}); the file is damaged, truncated or not one this reader writes"
    )]
    Crashed {
        /// The file.
        file: String,
        /// How the child ended.
        how: String,
    },
    /// The read did not end within its time limit.
    #[error(
        "{file}: reading did not finish within {seconds} s; the file is damaged or far larger than it looks"
    )]
    TimedOut {
        /// The file.
        file: String,
        /// The limit.
        seconds: u64,
    },
    /// No child process could be started.
    #[error("{file}: could not start the isolated read: {message}")]
    Unavailable {
        /// The file.
        file: String,
        /// The operating system's message.
        message: String,
    },
}

/// What a trial read may use: the address space it may add and the wall-clock time it may take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Budget {
    /// Bytes of address space the child may map beyond what it inherits.
    pub memory_bytes: u64,
    /// Time before the child is killed.
    pub time: Duration,
}

impl Budget {
    /// The budget for a file of `len` bytes: 2 GiB plus 16 times the file (the readers here
    /// store uncompressed arrays, so a good file needs about its own size), and 20 s plus one
    /// second per 5 MB (a good file reads at hundreds of MB per second).
    pub fn for_file(len: u64) -> Budget {
        Budget {
            memory_bytes: (2u64 << 30).saturating_add(len.saturating_mul(16)),
            time: Duration::from_secs(20 + len / 5_000_000),
        }
    }
}

/// Exit code of a child whose reader returned an error (its message follows on the pipe).
const REFUSED: i32 = 3;
/// Exit code of a child whose reader panicked.
const PANICKED: i32 = 4;
/// Longest reader message passed back.
const MESSAGE_LIMIT: usize = 64 * 1024;

/// Runs `read` on `file` in a child process within the file's [`Budget`]. `Ok` when the reader
/// accepted the file; otherwise why not. `read` must not touch state this process needs later
/// (the child's memory is discarded).
pub fn trial_read<E: std::fmt::Display>(
    file: &Path,
    read: impl FnOnce() -> Result<(), E>,
) -> Result<(), TrialError> {
    let len = std::fs::metadata(file).map(|m| m.len()).unwrap_or(0);
    trial_read_within(file, Budget::for_file(len), read)
}

/// [`trial_read`] with an explicit budget.
#[cfg(unix)]
pub fn trial_read_within<E: std::fmt::Display>(
    file: &Path,
    budget: Budget,
    read: impl FnOnce() -> Result<(), E>,
) -> Result<(), TrialError> {
    let name = file.display().to_string();
    let unavailable = |e: std::io::Error| TrialError::Unavailable {
        file: name.clone(),
        message: e.to_string(),
    };
    let mut fds = [0 as libc::c_int; 2];
    // SAFETY: `fds` has room for the two descriptors pipe2 writes.
    if unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) } != 0 {
        return Err(unavailable(std::io::Error::last_os_error()));
    }
    let [read_end, write_end] = fds;
    // The fork happens under hdf5-metno's library lock, so no other thread of this process is
    // inside libhdf5 (holding its state half-changed) when the child's copy is made; the child
    // is the lock's owner and may enter the library again.
    let pid = hdf5::sync::sync(|| {
        // SAFETY: the child only runs the reader and leaves through `_exit`.
        let pid = unsafe { libc::fork() };
        if pid == 0 {
            run_child(read_end, write_end, budget, read);
        }
        pid
    });
    // SAFETY: the write end belongs to the child now; closing ours lets the read see its end.
    unsafe { libc::close(write_end) };
    if pid < 0 {
        let e = std::io::Error::last_os_error();
        // SAFETY: our read end, not used again.
        unsafe { libc::close(read_end) };
        return Err(unavailable(e));
    }
    let (message, finished) = collect_message(read_end, budget.time);
    // SAFETY: our read end, not used again.
    unsafe { libc::close(read_end) };
    if !finished {
        // SAFETY: `pid` is our own child, not yet reaped.
        unsafe { libc::kill(pid, libc::SIGKILL) };
    }
    let status = wait_for(pid).map_err(unavailable)?;
    if !finished {
        return Err(TrialError::TimedOut {
            file: name,
            seconds: budget.time.as_secs(),
        });
    }
    judge(status, message, name)
}

/// Without `fork`, the reader runs in this process and only its own errors are caught.
#[cfg(not(unix))]
pub fn trial_read_within<E: std::fmt::Display>(
    _file: &Path,
    _budget: Budget,
    read: impl FnOnce() -> Result<(), E>,
) -> Result<(), TrialError> {
    read().map_err(|e| TrialError::Refused(e.to_string()))
}

/// The child: bound the address space, run the reader, report, and leave without running this
/// process's exit handlers (they belong to the parent).
#[cfg(unix)]
fn run_child<E: std::fmt::Display>(
    read_end: libc::c_int,
    write_end: libc::c_int,
    budget: Budget,
    read: impl FnOnce() -> Result<(), E>,
) -> ! {
    // SAFETY: the parent's end of the pipe, unused here.
    unsafe { libc::close(read_end) };
    limit_address_space(budget.memory_bytes);
    let code = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(read)) {
        Ok(Ok(())) => 0,
        Ok(Err(e)) => {
            let text = e.to_string();
            let bytes = &text.as_bytes()[..text.len().min(MESSAGE_LIMIT)];
            let mut done = 0;
            while done < bytes.len() {
                // SAFETY: writes from a live slice to our pipe end.
                let n = unsafe {
                    libc::write(write_end, bytes[done..].as_ptr().cast(), bytes.len() - done)
                };
                if n <= 0 {
                    break;
                }
                done += n as usize;
            }
            REFUSED
        }
        Err(_) => PANICKED,
    };
    // SAFETY: ends the child at once, as a forked child must.
    unsafe { libc::_exit(code) }
}

/// Caps the child's address space at what it has now plus `extra` bytes, so an allocation the
/// file's sizes ask for fails inside the library instead of exhausting the machine. What it has
/// now is read from `/proc/self/statm`; without it (not Linux) the cap is left unset.
#[cfg(unix)]
fn limit_address_space(extra: u64) {
    let Some(pages) = std::fs::read_to_string("/proc/self/statm")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<u64>().ok())
    else {
        return;
    };
    // SAFETY: sysconf has no preconditions.
    let page = unsafe { libc::sysconf(libc::_SC_PAGESIZE) }.max(4096) as u64;
    let cap = pages.saturating_mul(page).saturating_add(extra);
    let limit = libc::rlimit {
        rlim_cur: cap as libc::rlim_t,
        rlim_max: cap as libc::rlim_t,
    };
    // SAFETY: a valid rlimit for our own process.
    unsafe { libc::setrlimit(libc::RLIMIT_AS, &limit) };
}

/// Reads the child's message until it closes the pipe (it ended) or the time is up; the flag
/// says whether it ended in time.
#[cfg(unix)]
fn collect_message(fd: libc::c_int, time: Duration) -> (String, bool) {
    let deadline = std::time::Instant::now() + time;
    let mut message = Vec::new();
    let mut buf = [0u8; 4096];
    loop {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        if left.is_zero() {
            return (String::from_utf8_lossy(&message).into_owned(), false);
        }
        let mut poll = libc::pollfd {
            fd,
            events: libc::POLLIN,
            revents: 0,
        };
        let wait_ms = left.as_millis().min(i32::MAX as u128) as libc::c_int;
        // SAFETY: one valid pollfd.
        let ready = unsafe { libc::poll(&mut poll, 1, wait_ms) };
        if ready < 0 {
            if std::io::Error::last_os_error().kind() == std::io::ErrorKind::Interrupted {
                continue;
            }
            return (String::from_utf8_lossy(&message).into_owned(), false);
        }
        if ready == 0 {
            continue;
        }
        // SAFETY: reads into a live buffer of the given length.
        let n = unsafe { libc::read(fd, buf.as_mut_ptr().cast(), buf.len()) };
        if n < 0 && std::io::Error::last_os_error().kind() == std::io::ErrorKind::Interrupted {
            continue;
        }
        if n <= 0 {
            return (String::from_utf8_lossy(&message).into_owned(), true);
        }
        if message.len() < MESSAGE_LIMIT {
            message.extend_from_slice(&buf[..n as usize]);
        }
    }
}

/// Reaps the child, returning its wait status.
#[cfg(unix)]
fn wait_for(pid: libc::pid_t) -> std::io::Result<libc::c_int> {
    let mut status = 0;
    loop {
        // SAFETY: waits for our own child into a live status word.
        if unsafe { libc::waitpid(pid, &mut status, 0) } >= 0 {
            return Ok(status);
        }
        let e = std::io::Error::last_os_error();
        if e.kind() != std::io::ErrorKind::Interrupted {
            return Err(e);
        }
    }
}

/// What the child's wait status and message say about the file.
#[cfg(unix)]
fn judge(status: libc::c_int, message: String, file: String) -> Result<(), TrialError> {
    if libc::WIFSIGNALED(status) {
        let signal = libc::WTERMSIG(status);
        let how = match signal {
            libc::SIGSEGV => "segmentation fault".to_string(),
            libc::SIGBUS => "bus error".to_string(),
            libc::SIGABRT => "aborted".to_string(),
            libc::SIGKILL => "killed, most likely out of memory".to_string(),
            s => format!("signal {s}"),
        };
        return Err(TrialError::Crashed { file, how });
    }
    match libc::WEXITSTATUS(status) {
        0 => Ok(()),
        REFUSED => Err(TrialError::Refused(message)),
        PANICKED => Err(TrialError::Crashed {
            file,
            how: "the reader panicked".into(),
        }),
        code => Err(TrialError::Crashed {
            file,
            how: format!("exit status {code}"),
        }),
    }
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;

    fn path() -> &'static Path {
        Path::new("lesson.h5")
    }

    #[test]
    fn a_clean_read_passes_and_a_refusal_keeps_the_readers_message() {
        assert!(trial_read(path(), || Ok::<(), String>(())).is_ok());
        let e = trial_read(path(), || Err("lesson.h5: no dataset \"gesture\"")).unwrap_err();
        assert!(matches!(&e, TrialError::Refused(m) if m == "lesson.h5: no dataset \"gesture\""));
    }

    #[test]
    fn a_crash_in_the_child_is_an_error_and_this_process_goes_on() {
        let e = trial_read(path(), || -> Result<(), String> {
            // SAFETY: kills the child only, as a segmentation fault in libhdf5 would (the
            // default action, not Rust's stack-overflow handler, which returns on a raised one).
            unsafe {
                libc::signal(libc::SIGSEGV, libc::SIG_DFL);
                libc::raise(libc::SIGSEGV);
            }
            Ok(())
        })
        .unwrap_err();
        let text = e.to_string();
        assert!(text.starts_with("lesson.h5: "), "{text}");
        assert!(text.contains("segmentation fault"), "{text}");
    }

    #[test]
    fn a_runaway_allocation_fails_inside_the_budget() {
        let budget = Budget {
            memory_bytes: 256 << 20,
            time: Duration::from_secs(20),
        };
        let e = trial_read_within(path(), budget, || -> Result<(), String> {
            let mut v: Vec<u8> = Vec::new();
            v.try_reserve_exact(4 << 30)
                .map_err(|_| "lesson.h5: 4 GiB refused".to_string())?;
            Ok(())
        })
        .unwrap_err();
        assert!(
            matches!(&e, TrialError::Refused(m) if m.contains("4 GiB refused")),
            "{e}"
        );
    }

    #[test]
    fn a_hang_is_killed_at_the_time_limit() {
        let budget = Budget {
            memory_bytes: 1 << 30,
            time: Duration::from_millis(300),
        };
        let e = trial_read_within(path(), budget, || -> Result<(), String> {
            std::thread::sleep(Duration::from_secs(30));
            Ok(())
        })
        .unwrap_err();
        assert!(matches!(e, TrialError::TimedOut { .. }), "{e}");
    }
}
