//! A request to stop, from SIGINT or SIGTERM: the first signal asks the run (sweep,
//! bench) to stop at its next control step and finalize its files; a second one ends
//! the process at once, with the exit code of the first (130 for SIGINT, 143 for
//! SIGTERM: 128 + the signal's number, as a shell reports a process killed by it).
//!
//! [`Interrupt::process`] connects the process' signals (once); an [`Interrupt`] of
//! one's own ([`Interrupt::new`], [`Interrupt::request`]) stops a run without a signal.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

/// A signal that asks to stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// SIGINT (Ctrl-C).
    Int,
    /// SIGTERM (`kill`, a scheduler pre-empting a job).
    Term,
}

impl Signal {
    /// `SIGINT` or `SIGTERM`.
    pub fn name(self) -> &'static str {
        match self {
            Signal::Int => "SIGINT",
            Signal::Term => "SIGTERM",
        }
    }

    /// The signal's number (POSIX: SIGINT 2, SIGTERM 15).
    pub fn number(self) -> u8 {
        match self {
            Signal::Int => 2,
            Signal::Term => 15,
        }
    }

    /// The exit code of a process stopped by it: 128 + its number (130, 143).
    pub fn exit_code(self) -> u8 {
        128 + self.number()
    }

    fn from_number(n: usize) -> Option<Signal> {
        match n {
            2 => Some(Signal::Int),
            15 => Some(Signal::Term),
            _ => None,
        }
    }
}

/// Whether, and by which signal, stopping was asked for.
#[derive(Debug, Default)]
pub struct Interrupt {
    requested: Arc<AtomicBool>,
    /// The first signal's number (0: none).
    signal: Arc<AtomicUsize>,
}

/// Two interrupts are the same when they are one object (a run's options compare).
impl PartialEq for Interrupt {
    fn eq(&self, other: &Self) -> bool {
        std::ptr::eq(self, other)
    }
}

impl Interrupt {
    /// An interrupt no signal sets ([`Self::request`] does).
    pub fn new() -> Self {
        Self::default()
    }

    /// The process' interrupt, connected to SIGINT and SIGTERM on the first call: from
    /// then on the first of these signals sets it and a second one ends the process at
    /// once with the first one's exit code.
    pub fn process() -> std::io::Result<&'static Interrupt> {
        static PROCESS: OnceLock<Interrupt> = OnceLock::new();
        static INSTALLED: OnceLock<Result<(), String>> = OnceLock::new();
        let interrupt = PROCESS.get_or_init(Interrupt::new);
        INSTALLED
            .get_or_init(|| interrupt.connect().map_err(|e| e.to_string()))
            .clone()
            .map_err(std::io::Error::other)?;
        Ok(interrupt)
    }

    /// Connect SIGINT and SIGTERM. The handlers run in the order registered: the exit
    /// when a signal came before, then the signal's number (kept if one came before),
    /// then the request.
    fn connect(&self) -> std::io::Result<()> {
        use signal_hook::consts::{SIGINT, SIGTERM};
        for (signal, which) in [(SIGINT, Signal::Int), (SIGTERM, Signal::Term)] {
            let first = Arc::clone(&self.signal);
            let requested = Arc::clone(&self.requested);
            let n = which.number() as usize;
            // SAFETY: the action only loads and stores atomics and calls `_exit`, all
            // async-signal-safe.
            unsafe {
                signal_hook::low_level::register(signal, move || {
                    if requested.load(Ordering::SeqCst) {
                        let code = Signal::from_number(first.load(Ordering::SeqCst))
                            .unwrap_or(which)
                            .exit_code();
                        signal_hook::low_level::exit(code as i32);
                    }
                    let _ = first.compare_exchange(0, n, Ordering::SeqCst, Ordering::SeqCst);
                    requested.store(true, Ordering::SeqCst);
                })?;
            }
        }
        Ok(())
    }

    /// Ask to stop, as `signal` does.
    pub fn request(&self, signal: Signal) {
        let _ = self.signal.compare_exchange(
            0,
            signal.number() as usize,
            Ordering::SeqCst,
            Ordering::SeqCst,
        );
        self.requested.store(true, Ordering::SeqCst);
    }

    /// The first signal that asked to stop, if one did.
    pub fn requested(&self) -> Option<Signal> {
        if !self.requested.load(Ordering::SeqCst) {
            return None;
        }
        Some(Signal::from_number(self.signal.load(Ordering::SeqCst)).unwrap_or(Signal::Int))
    }
}

/// Whether `interrupt` (when there is one) asks to stop.
pub fn requested(interrupt: Option<&Interrupt>) -> Option<Signal> {
    interrupt.and_then(Interrupt::requested)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_request_is_kept_and_names_the_exit_code() {
        let i = Interrupt::new();
        assert_eq!(i.requested(), None);
        i.request(Signal::Term);
        i.request(Signal::Int);
        assert_eq!(i.requested(), Some(Signal::Term));
        assert_eq!(i.requested().unwrap().exit_code(), 143);
        assert_eq!(Signal::Int.exit_code(), 130);
        assert_eq!(requested(None), None);
        assert_eq!(requested(Some(&i)), Some(Signal::Term));
    }
}
