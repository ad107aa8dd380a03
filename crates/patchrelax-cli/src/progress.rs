//! A one-line progress display on stderr for multi-frame runs, shown only when stderr is a terminal (logs and
//! test harnesses see nothing but the final summary or the one-line error).

use std::io::{IsTerminal, Write};
use std::sync::Mutex;

/// Progress state; updated from rayon workers.
pub struct Progress {
    enabled: bool,
    state: Mutex<State>,
}

#[derive(Default)]
struct State {
    label: String,
    done: usize,
    total: usize,
    shown: bool,
}

impl Progress {
    /// Progress on stderr when it is a terminal, silent otherwise.
    pub fn stderr() -> Self {
        Progress { enabled: std::io::stderr().is_terminal(), state: Mutex::new(State::default()) }
    }

    /// Record one event.
    pub fn update(&self, event: patchrelax_usd::Progress) {
        if !self.enabled {
            return;
        }
        let Ok(mut s) = self.state.lock() else { return };
        match event {
            patchrelax_usd::Progress::Prim { index, count, path, frames } => {
                s.label = format!("prim {}/{count} {path}", index + 1);
                s.done = 0;
                s.total = frames;
            }
            patchrelax_usd::Progress::Frame => s.done += 1,
            patchrelax_usd::Progress::Write { path } => {
                if s.shown {
                    let line = format!("\r\x1b[2Kwriting {}", path.display());
                    let mut err = std::io::stderr().lock();
                    let _ = err.write_all(line.as_bytes());
                    let _ = err.flush();
                }
                return;
            }
        }
        if s.total > 1 {
            let line = format!("\r\x1b[2Krelaxing {}: frame {}/{}", s.label, s.done, s.total);
            let mut err = std::io::stderr().lock();
            let _ = err.write_all(line.as_bytes());
            let _ = err.flush();
            s.shown = true;
        }
    }

    /// Clear the line.
    pub fn finish(&self) {
        if let Ok(s) = self.state.lock()
            && s.shown
        {
            let mut err = std::io::stderr().lock();
            let _ = err.write_all(b"\r\x1b[2K");
            let _ = err.flush();
        }
    }
}
