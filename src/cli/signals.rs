//! SIGINT and SIGTERM. A command that writes as it goes (`run`, `compare`) stops
//! after its current step on the first signal, closes its file and exits with 130
//! (SIGINT) or 143 (SIGTERM); a second signal exits at once, with everything flushed
//! so far kept. Every other command exits at once on the first.
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::flag;

/// The exit code of a process stopped by `signal` (128 + its number).
fn exit_code_of(signal: i32) -> i32 {
    128 + signal
}

/// The interrupt flag a command polls, and which signal set it.
#[derive(Clone)]
pub(crate) struct Interrupt {
    /// Set by the first SIGINT or SIGTERM.
    pub stop: Arc<AtomicBool>,
    which: Arc<AtomicUsize>,
}

impl Interrupt {
    /// Install the handlers. `graceful`: the first signal only sets [`Self::stop`]
    /// (the command stops itself); otherwise the first signal exits.
    pub fn install(graceful: bool) -> Self {
        let stop = Arc::new(AtomicBool::new(!graceful));
        let which = Arc::new(AtomicUsize::new(0));
        for signal in [SIGINT, SIGTERM] {
            // Registration order is the order the actions run in: exit if the flag
            // is already set (a second signal), then set it. A handler that cannot
            // be installed leaves the default action, which also ends the process.
            let _ = flag::register_conditional_shutdown(signal, exit_code_of(signal), stop.clone());
            let _ = flag::register_usize(signal, which.clone(), signal as usize);
            let _ = flag::register(signal, stop.clone());
        }
        Self { stop, which }
    }

    /// The exit code of a command that stopped on the interrupt (`code` 130 from the
    /// run's own stop reason): 143 when it was SIGTERM.
    pub fn exit_code(&self, code: u8) -> u8 {
        match self.which.load(Ordering::Relaxed) {
            s if s == SIGTERM as usize && code == 130 => 143,
            _ => code,
        }
    }

    /// Whether a signal arrived.
    pub fn requested(&self) -> bool {
        self.stop.load(Ordering::Relaxed) && self.which.load(Ordering::Relaxed) != 0
    }
}
