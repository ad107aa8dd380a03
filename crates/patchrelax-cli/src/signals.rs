//! SIGINT and SIGTERM: remove the temporary files being written, then exit with 128 + the signal number (130,
//! 143), so an interrupted run leaves nothing behind. SIGPIPE: die quietly like other Unix tools
//! (`patchrelax info --json | head`).
//!
//! The two signals are blocked in every thread and received by one thread waiting in `sigwait`, so the cleanup
//! runs as ordinary code (it takes a lock and removes files, which a signal handler could not do safely). Only
//! `libc`, already in the dependency tree through the standard library's dependents, is used.
//!
//! Child processes started through [`spawn_tracked`] (`farm plan --engine local`'s tasks) get the same signal
//! and are waited for (up to [`CHILD_GRACE`], then killed), so no task goes on writing after this process ends.

/// Install the handling; call first thing in `main`, before any other thread exists (threads inherit the mask).
pub fn install() {
    // SAFETY: plain libc calls on a locally owned, initialised signal set; no handler is installed for
    // SIGINT/SIGTERM (they are only blocked), and SIG_DFL for SIGPIPE restores the default disposition.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::sigaddset(&mut set, libc::SIGTERM);
        if libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut()) != 0 {
            return; // keep the default behaviour rather than fail to start
        }
        let waiter = std::thread::Builder::new().name("signals".into()).spawn(move || {
            loop {
                let mut sig: libc::c_int = 0;
                if libc::sigwait(&set, &mut sig) == 0 {
                    let stopped = stop_children(sig);
                    let removed = patchrelax_usd::output::atomic::remove_temporaries();
                    let name = if sig == libc::SIGINT { "SIGINT" } else { "SIGTERM" };
                    let mut what = match removed {
                        0 => String::new(),
                        1 => "; removed 1 temporary file".to_owned(),
                        n => format!("; removed {n} temporary files"),
                    };
                    if stopped > 0 {
                        what.push_str(&format!(
                            "; stopped {stopped} task process{}",
                            if stopped == 1 { "" } else { "es" }
                        ));
                    }
                    let outcome = if patchrelax_usd::output::atomic::outputs_written() {
                        "the outputs had all been written already"
                    } else {
                        "no output written"
                    };
                    eprintln!("\npatchrelax: interrupted by {name}{what}; {outcome}");
                    libc::_exit(128 + sig);
                }
            }
        });
        if waiter.is_err() {
            libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut());
        }
    }
}

/// Process ids of the running children to stop on a signal.
static CHILDREN: std::sync::Mutex<Vec<u32>> = std::sync::Mutex::new(Vec::new());

/// How long a signalled child may take to remove its temporaries and exit before it is killed.
const CHILD_GRACE: std::time::Duration = std::time::Duration::from_secs(10);

fn children() -> std::sync::MutexGuard<'static, Vec<u32>> {
    CHILDREN.lock().unwrap_or_else(|e| e.into_inner())
}

/// Spawn `command` and record it, so a signal to this process stops it too. A signal being handled blocks this
/// (its handler keeps the list), so no child starts after the handler has stopped the others.
pub fn spawn_tracked(command: &mut std::process::Command) -> std::io::Result<std::process::Child> {
    let mut list = children();
    let child = command.spawn()?;
    list.push(child.id());
    Ok(child)
}

/// Forget a child once it has been waited for.
pub fn untrack(child: &std::process::Child) {
    children().retain(|&p| p != child.id());
}

/// Send `sig` to every tracked child and wait for each to exit (killing those that outlive [`CHILD_GRACE`]);
/// returns how many there were. The list stays held, so none is started afterwards.
fn stop_children(sig: libc::c_int) -> usize {
    let list = children();
    let pids: Vec<libc::pid_t> = list.iter().map(|&p| p as libc::pid_t).collect();
    std::mem::forget(list);
    // SAFETY: signals to and waits for this process's own children, by the ids spawn returned.
    unsafe {
        for &pid in &pids {
            libc::kill(pid, sig);
        }
        let start = std::time::Instant::now();
        for &pid in &pids {
            loop {
                let mut status = 0;
                let r = libc::waitpid(pid, &mut status, libc::WNOHANG);
                if r != 0 {
                    break; // exited (reaped here), or already reaped by the waiting thread (ECHILD)
                }
                if start.elapsed() > CHILD_GRACE {
                    libc::kill(pid, libc::SIGKILL);
                    libc::waitpid(pid, &mut status, 0);
                    break;
                }
                std::thread::sleep(std::time::Duration::from_millis(10));
            }
        }
    }
    pids.len()
}
