//! When the recorders hand what they hold to the OS ([`FlushSchedule`]): at the first
//! control step that is at least [`FLUSH_EVERY_S`] of simulated time **and**
//! [`FLUSH_EVERY_WALL_S`] of wall-clock time after the last flush (or after the start,
//! t = 0, when the schedule was made). A process killed without warning thus loses at most about a second of work
//! — one simulated second of a run slower than real time, one wall second of a faster
//! one — while a run far faster than real time does not close an MCAP chunk every
//! simulated second: each chunk is compressed on its own and carries its own copy of the
//! messages resent every second (the plan, the scene), which at one chunk per simulated
//! second made the one-hour free-camera recording of README ("Performance") 115 MB instead
//! of 50 MB.

use std::time::{Duration, Instant};

/// Least simulated time (s) between two flushes.
pub const FLUSH_EVERY_S: f64 = 1.0;
/// Least wall-clock time (s) between two flushes.
pub const FLUSH_EVERY_WALL_S: f64 = 1.0;

/// The flush times of one recorder.
#[derive(Debug, Clone)]
pub struct FlushSchedule {
    /// The last flush (or the start): simulated and wall-clock time.
    last: (f64, Instant),
    wall: Duration,
}

impl Default for FlushSchedule {
    fn default() -> Self {
        Self::new(Duration::from_secs_f64(FLUSH_EVERY_WALL_S))
    }
}

impl FlushSchedule {
    /// Flushes at least [`FLUSH_EVERY_S`] simulated and `wall` wall-clock time apart,
    /// the first that long after t = 0 and now.
    pub fn new(wall: Duration) -> Self {
        Self {
            last: (0.0, Instant::now()),
            wall,
        }
    }

    /// Whether to flush after the step of simulated time `t_s`; when it says so, the
    /// flush is counted as done.
    pub fn due(&mut self, t_s: f64) -> bool {
        let now = Instant::now();
        let (t, at) = self.last;
        let due = t_s - t >= FLUSH_EVERY_S - 1e-9 && now.duration_since(at) >= self.wall;
        if due {
            self.last = (t_s, now);
        }
        due
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flush_needs_a_simulated_second_and_the_wall_time() {
        // No wall-time bound: every simulated second.
        let mut every_second = FlushSchedule::new(Duration::ZERO);
        let flushed: Vec<u32> = (0..=300)
            .filter(|k| every_second.due(*k as f64 / 60.0))
            .collect();
        assert_eq!(flushed, [60, 120, 180, 240, 300]);
        // A wall-time bound that a fast loop does not reach: none.
        let mut slow_wall = FlushSchedule::new(Duration::from_secs(3600));
        assert_eq!(
            (0..=300)
                .filter(|k| slow_wall.due(*k as f64 / 60.0))
                .count(),
            0
        );
    }
}
