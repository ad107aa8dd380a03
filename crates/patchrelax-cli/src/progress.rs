//! Progress on stderr for multi-frame runs: on a terminal a one-line display rewritten in place; otherwise (farm
//! logs, pipes) a plain line every N frames of a prim with its frame rate, so a long run in a log shows it is moving
//! (short runs, and test harnesses, see nothing but the final summary or the one-line error).

use std::io::{IsTerminal, Write};
use std::sync::Mutex;
use std::time::Instant;

/// Frames between two progress lines when stderr is not a terminal (`relax --progress-every`).
pub const EVERY: usize = 100;

/// Progress state; updated from rayon workers.
pub struct Progress {
    terminal: bool,
    /// Frames between lines off a terminal; 0: none.
    every: usize,
    state: Mutex<State>,
}

struct State {
    label: String,
    done: usize,
    total: usize,
    shown: bool,
    started: Instant,
}

impl Progress {
    /// Progress on stderr: the in-place line on a terminal, else a line every `every` frames (0: none).
    pub fn stderr(every: usize) -> Self {
        let state = State { label: String::new(), done: 0, total: 0, shown: false, started: Instant::now() };
        Progress { terminal: std::io::stderr().is_terminal(), every, state: Mutex::new(state) }
    }

    /// Record one event.
    pub fn update(&self, event: patchrelax_usd::Progress) {
        if !self.terminal && self.every == 0 {
            return;
        }
        let Ok(mut s) = self.state.lock() else { return };
        match event {
            patchrelax_usd::Progress::Prim { index, count, path, frames } => {
                s.label = format!("prim {}/{count} {path}", index + 1);
                s.done = 0;
                s.total = frames;
                s.started = Instant::now();
            }
            patchrelax_usd::Progress::Frame => s.done += 1,
            patchrelax_usd::Progress::Write { path } => {
                if s.shown && self.terminal {
                    let line = format!("\r\x1b[2Kwriting {}", path.display());
                    let mut err = std::io::stderr().lock();
                    let _ = err.write_all(line.as_bytes());
                    let _ = err.flush();
                }
                return;
            }
        }
        if !self.terminal {
            if s.done > 0 && s.done % self.every == 0 {
                let rate = s.done as f64 / s.started.elapsed().as_secs_f64().max(1e-9);
                eprintln!("patchrelax: relaxing {}: frame {}/{} ({rate:.1} frames/s)", s.label, s.done, s.total);
            }
        } else if s.total > 1 {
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
            && self.terminal
        {
            let mut err = std::io::stderr().lock();
            let _ = err.write_all(b"\r\x1b[2K");
            let _ = err.flush();
        }
    }
}
