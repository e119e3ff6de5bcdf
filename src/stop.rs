//! Stopping a run: a flag that SIGINT / SIGTERM (or a caller) sets, and waits that wake the
//! moment it is set, so a node paced at a slow rate still ends at once and finishes its bag.
//!
//! ```
//! use rigsim::stop::Stop;
//! use std::time::{Duration, Instant};
//! let stop = Stop::new();
//! let s = stop.clone();
//! std::thread::spawn(move || s.request());
//! let t = Instant::now();
//! assert!(stop.sleep(Duration::from_secs(60)), "woken by the request");
//! assert!(t.elapsed() < Duration::from_secs(10));
//! ```

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

#[derive(Debug, Default)]
struct Inner {
    flag: AtomicBool,
    lock: Mutex<()>,
    wake: Condvar,
}

/// A stop request shared by the threads of a run (clones share it).
#[derive(Debug, Clone, Default)]
pub struct Stop(Arc<Inner>);

/// The process's stop request (see [`Stop::process`]).
static PROCESS: std::sync::OnceLock<Stop> = std::sync::OnceLock::new();

impl Stop {
    pub fn new() -> Self {
        Self::default()
    }

    /// The process's stop request: the one the command line's SIGINT / SIGTERM handler sets.
    /// Long set-up loops that are not handed a [`Stop`] (the model's warm-up) check it, so a
    /// signal ends them too.
    pub fn process() -> Stop {
        PROCESS.get_or_init(Stop::new).clone()
    }

    /// Asks everything waiting on this to stop; returns true if it had been asked before.
    pub fn request(&self) -> bool {
        let before = self.0.flag.swap(true, Ordering::SeqCst);
        // taking the lock orders the flag before any waiter's next check
        drop(self.0.lock.lock());
        self.0.wake.notify_all();
        before
    }

    pub fn is_requested(&self) -> bool {
        self.0.flag.load(Ordering::SeqCst)
    }

    /// Waits until `deadline` or a stop request; true when stopped.
    pub fn sleep_until(&self, deadline: Instant) -> bool {
        let mut guard = match self.0.lock.lock() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        };
        loop {
            if self.is_requested() {
                return true;
            }
            let now = Instant::now();
            if now >= deadline {
                return false;
            }
            guard = match self.0.wake.wait_timeout(guard, deadline - now) {
                Ok((g, _)) => g,
                Err(p) => p.into_inner().0,
            };
        }
    }

    /// Waits `d` or until a stop request; true when stopped. A wait too long to represent
    /// waits for the stop request alone.
    pub fn sleep(&self, d: Duration) -> bool {
        match Instant::now().checked_add(d) {
            Some(deadline) => self.sleep_until(deadline),
            None => loop {
                if self.sleep(Duration::from_secs(3600)) {
                    return true;
                }
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sleep_ends_at_its_deadline_without_a_request() {
        let stop = Stop::new();
        let t = Instant::now();
        assert!(!stop.sleep(Duration::from_millis(30)));
        assert!(t.elapsed() >= Duration::from_millis(30));
        assert!(!stop.request());
        assert!(stop.request(), "the second request knows the first");
        assert!(stop.sleep(Duration::MAX), "a stopped run does not sleep");
    }
}
