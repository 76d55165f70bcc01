//! Time, injected. The edge loop and the frame sources read the time from a [`Clock`]. It is
//! never `Instant::now()` directly, so the deadline, stale-frame and rate-holding behaviours can
//! be tested exactly with a [`MockClock`] instead of real-time runs at absurd rates.
//!
//! * [`SystemClock`]: the process's monotonic clock and the wall clock; `sleep_until` sleeps.
//! * [`MockClock`]: virtual time that moves only when told to. `sleep_until` jumps to the
//!   deadline. An optional *cost per reading* advances it on every `now()`, which models a
//!   pipeline whose stages take that long. A test can make every tick overrun, or every frame
//!   stale, deterministically.

use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// A source of time for the edge loop and the cameras.
pub trait Clock: Send + Sync + fmt::Debug {
    /// Monotonic now.
    fn now(&self) -> Instant;
    /// Block (or, for virtual time, jump) until `deadline`; returns at once if it has passed.
    fn sleep_until(&self, deadline: Instant);
    /// Wall-clock now, ns since the UNIX epoch (what recordings stamp).
    fn unix_ns(&self) -> u64;
}

/// The real clocks.
#[derive(Debug, Default, Clone, Copy)]
pub struct SystemClock;

impl Clock for SystemClock {
    fn now(&self) -> Instant {
        Instant::now()
    }

    fn sleep_until(&self, deadline: Instant) {
        let left = deadline.saturating_duration_since(Instant::now());
        if !left.is_zero() {
            std::thread::sleep(left);
        }
    }

    fn unix_ns(&self) -> u64 {
        unix_now_ns()
    }
}

/// ns since the UNIX epoch on the system clock (0 if the clock is before 1970).
pub fn unix_now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// The system clock as a shared [`Clock`].
pub fn system() -> Arc<dyn Clock> {
    Arc::new(SystemClock)
}

/// Virtual time for tests: starts at a fixed instant, moves only by [`MockClock::advance`],
/// [`Clock::sleep_until`] and the optional cost per reading.
pub struct MockClock {
    base: Instant,
    base_unix_ns: u64,
    offset_ns: AtomicU64,
    cost_ns: AtomicU64,
    sleeps: AtomicU64,
}

impl fmt::Debug for MockClock {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("MockClock")
            .field("elapsed", &self.elapsed())
            .field("cost_per_reading", &self.cost_per_reading())
            .finish()
    }
}

impl Default for MockClock {
    fn default() -> Self {
        Self::new()
    }
}

impl MockClock {
    /// Virtual time at 0, no cost per reading. The wall-clock stamps start at 2026-01-01.
    pub fn new() -> Self {
        Self {
            base: Instant::now(),
            base_unix_ns: 1_767_225_600_000_000_000,
            offset_ns: AtomicU64::new(0),
            cost_ns: AtomicU64::new(0),
            sleeps: AtomicU64::new(0),
        }
    }

    /// Every `now()` advances time by `cost` after reading it.
    pub fn with_cost_per_reading(cost: Duration) -> Self {
        let c = Self::new();
        c.set_cost_per_reading(cost);
        c
    }

    pub fn set_cost_per_reading(&self, cost: Duration) {
        self.cost_ns.store(cost.as_nanos() as u64, Ordering::SeqCst);
    }

    pub fn cost_per_reading(&self) -> Duration {
        Duration::from_nanos(self.cost_ns.load(Ordering::SeqCst))
    }

    /// Move time forward by `d`.
    pub fn advance(&self, d: Duration) {
        self.offset_ns
            .fetch_add(d.as_nanos() as u64, Ordering::SeqCst);
    }

    /// Virtual time since the clock was made.
    pub fn elapsed(&self) -> Duration {
        Duration::from_nanos(self.offset_ns.load(Ordering::SeqCst))
    }

    /// How many `sleep_until` calls had a deadline still ahead (and so moved time).
    pub fn sleeps(&self) -> u64 {
        self.sleeps.load(Ordering::SeqCst)
    }
}

impl Clock for MockClock {
    fn now(&self) -> Instant {
        let cost = self.cost_ns.load(Ordering::SeqCst);
        let t = self.offset_ns.fetch_add(cost, Ordering::SeqCst);
        self.base + Duration::from_nanos(t)
    }

    fn sleep_until(&self, deadline: Instant) {
        let target = deadline.saturating_duration_since(self.base).as_nanos() as u64;
        let before = self.offset_ns.fetch_max(target, Ordering::SeqCst);
        if before < target {
            self.sleeps.fetch_add(1, Ordering::SeqCst);
        }
    }

    fn unix_ns(&self) -> u64 {
        self.base_unix_ns + self.offset_ns.load(Ordering::SeqCst)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mock_time_moves_only_when_told() {
        let c = MockClock::new();
        let t0 = c.now();
        assert_eq!(c.now(), t0, "no cost: reading does not move time");
        c.advance(Duration::from_millis(30));
        assert_eq!(c.now() - t0, Duration::from_millis(30));
        c.sleep_until(t0 + Duration::from_millis(100));
        assert_eq!(c.elapsed(), Duration::from_millis(100));
        assert_eq!(c.sleeps(), 1);
        // A deadline in the past does not move time back, and is no sleep.
        c.sleep_until(t0 + Duration::from_millis(50));
        assert_eq!(c.elapsed(), Duration::from_millis(100));
        assert_eq!(c.sleeps(), 1);
        assert_eq!(c.unix_ns(), 1_767_225_600_000_000_000 + 100_000_000);
    }

    #[test]
    fn cost_per_reading_advances_after_each_read() {
        let c = MockClock::with_cost_per_reading(Duration::from_millis(7));
        let a = c.now();
        let b = c.now();
        assert_eq!(b - a, Duration::from_millis(7));
        assert_eq!(c.elapsed(), Duration::from_millis(14));
    }

    #[test]
    fn system_clock_sleeps_until_the_deadline() {
        let c = SystemClock;
        let t0 = c.now();
        c.sleep_until(t0 + Duration::from_millis(5));
        assert!(c.now() - t0 >= Duration::from_millis(5));
        assert!(c.unix_ns() > 1_700_000_000_000_000_000);
    }
}
