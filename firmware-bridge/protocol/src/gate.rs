//! Firmware-side command gate and watchdog. Pure state machines over an injected millisecond
//! clock, so the real firmware, the mock car and unit tests share them.
//!
//! Sequence rule. The host issues commands one at a time and retransmits a command with the
//! *same* sequence number until it is acknowledged. The car executes a command only if its
//! sequence number is newer than the last executed one; an equal or older one is a retransmit
//! whose ack was lost, so it is acknowledged again but not executed twice. `Hello` resets the
//! gate (a new host process starts its numbering afresh). Heartbeats bypass the gate: they only
//! feed the watchdog, so a heartbeat can never make a lost command look like a duplicate.

use crate::seq_newer;

/// What to do with a command that passed the CRC.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Admit {
    /// New command: execute it, then ack.
    Execute,
    /// Retransmit of an executed command (or a stale one): ack again, do not execute.
    Duplicate,
}

/// Duplicate suppression by sequence number.
#[derive(Debug, Clone, Copy, Default)]
pub struct SeqGate {
    last: Option<u16>,
}

impl SeqGate {
    pub const fn new() -> Self {
        Self { last: None }
    }

    /// Forget the numbering (on `Hello`).
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// Decide about a command with sequence number `seq`.
    pub fn admit(&mut self, seq: u16) -> Admit {
        match self.last {
            Some(last) if !seq_newer(seq, last) => Admit::Duplicate,
            _ => {
                self.last = Some(seq);
                Admit::Execute
            }
        }
    }

    /// Last executed sequence number.
    pub fn last(&self) -> Option<u16> {
        self.last
    }
}

/// Watchdog verdict for one control tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WatchdogState {
    /// Fed recently enough (or never armed).
    Ok,
    /// Expired at this tick: stop the motors now.
    JustTripped,
    /// Still expired; motors must stay stopped until the next valid command.
    Tripped,
}

/// Stops the car when no valid frame arrived within `timeout_ms`.
///
/// Armed by the first valid frame; a tripped watchdog is re-armed by the next one.
#[derive(Debug, Clone, Copy)]
pub struct Watchdog {
    timeout_ms: u32,
    last_feed_ms: Option<u32>,
    tripped: bool,
}

impl Watchdog {
    pub const fn new(timeout_ms: u32) -> Self {
        Self {
            timeout_ms,
            last_feed_ms: None,
            tripped: false,
        }
    }

    pub fn timeout_ms(&self) -> u32 {
        self.timeout_ms
    }

    /// A valid frame (command or heartbeat) arrived at `now_ms`.
    pub fn feed(&mut self, now_ms: u32) {
        self.last_feed_ms = Some(now_ms);
        self.tripped = false;
    }

    /// Evaluate at a control tick.
    pub fn check(&mut self, now_ms: u32) -> WatchdogState {
        let Some(last) = self.last_feed_ms else {
            return WatchdogState::Ok;
        };
        if self.tripped {
            return WatchdogState::Tripped;
        }
        // Signed difference: a feed stamped slightly after this tick (the receive path and the
        // control loop read the clock separately) counts as "just fed", not as 49 days ago.
        let elapsed = now_ms.wrapping_sub(last) as i32;
        if elapsed >= 0 && elapsed as u32 >= self.timeout_ms {
            self.tripped = true;
            WatchdogState::JustTripped
        } else {
            WatchdogState::Ok
        }
    }

    pub fn is_tripped(&self) -> bool {
        self.tripped
    }

    /// When the last valid frame arrived.
    pub fn last_feed_ms(&self) -> Option<u32> {
        self.last_feed_ms
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn retransmit_is_not_executed_twice() {
        let mut g = SeqGate::new();
        assert_eq!(g.admit(7), Admit::Execute);
        assert_eq!(g.admit(7), Admit::Duplicate);
        assert_eq!(g.admit(6), Admit::Duplicate);
        assert_eq!(g.admit(8), Admit::Execute);
    }

    #[test]
    fn sequence_wraps() {
        let mut g = SeqGate::new();
        assert_eq!(g.admit(u16::MAX), Admit::Execute);
        assert_eq!(g.admit(0), Admit::Execute);
        assert_eq!(g.admit(u16::MAX), Admit::Duplicate);
    }

    #[test]
    fn reset_accepts_restarted_numbering() {
        let mut g = SeqGate::new();
        assert_eq!(g.admit(500), Admit::Execute);
        g.reset();
        assert_eq!(g.admit(1), Admit::Execute);
    }

    #[test]
    fn watchdog_trips_at_timeout_and_rearms() {
        let mut w = Watchdog::new(300);
        assert_eq!(w.check(10_000), WatchdogState::Ok, "unarmed");
        w.feed(1000);
        assert_eq!(w.check(1299), WatchdogState::Ok);
        assert_eq!(w.check(1300), WatchdogState::JustTripped);
        assert_eq!(w.check(1310), WatchdogState::Tripped);
        w.feed(1400);
        assert_eq!(w.check(1500), WatchdogState::Ok);
    }

    #[test]
    fn feed_stamped_after_the_tick_does_not_trip() {
        let mut w = Watchdog::new(300);
        w.feed(1005);
        assert_eq!(w.check(1000), WatchdogState::Ok);
    }

    #[test]
    fn watchdog_survives_clock_wrap() {
        let mut w = Watchdog::new(300);
        w.feed(u32::MAX - 100);
        assert_eq!(w.check(100), WatchdogState::Ok);
        assert_eq!(w.check(199), WatchdogState::JustTripped);
    }
}
