//! SIGINT and SIGTERM: remove the temporary files being written, then exit with 128 + the signal number (130,
//! 143), so an interrupted run leaves nothing behind. SIGPIPE: die quietly like other Unix tools
//! (`patchrelax info --json | head`).
//!
//! The two signals are blocked in every thread and received by one thread waiting in `sigwait`, so the cleanup
//! runs as ordinary code (it takes a lock and removes files, which a signal handler could not do safely). Only
//! `libc`, already in the dependency tree through the standard library's dependents, is used.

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
                    let removed = patchrelax_usd::atomic::remove_temporaries();
                    let name = if sig == libc::SIGINT { "SIGINT" } else { "SIGTERM" };
                    let what = match removed {
                        0 => String::new(),
                        1 => "; removed 1 temporary file".to_owned(),
                        n => format!("; removed {n} temporary files"),
                    };
                    eprintln!("\npatchrelax: interrupted by {name}{what}; no output written");
                    libc::_exit(128 + sig);
                }
            }
        });
        if waiter.is_err() {
            libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut());
        }
    }
}
