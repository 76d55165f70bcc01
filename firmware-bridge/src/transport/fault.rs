//! Fault injection: wraps a transport and flips or drops bytes in both directions with a
//! seeded generator, for link-robustness tests and soak runs (`--fault-rate`).

use super::{ByteRx, ByteTx, Transport};
use std::io;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// What the injector did, shared between the halves.
#[derive(Debug, Default)]
pub struct FaultStats {
    pub bytes: AtomicU64,
    pub flipped: AtomicU64,
    pub dropped: AtomicU64,
}

impl FaultStats {
    pub fn flipped(&self) -> u64 {
        self.flipped.load(Ordering::Relaxed)
    }
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
    pub fn bytes(&self) -> u64 {
        self.bytes.load(Ordering::Relaxed)
    }
}

/// Each byte is, independently, flipped (XOR with a random non-zero value) with probability
/// `rate/2` or dropped with probability `rate/2`.
pub struct FaultyTransport {
    inner: Box<dyn Transport>,
    rate: f64,
    seed: u64,
    stats: Arc<FaultStats>,
}

impl FaultyTransport {
    pub fn new(inner: Box<dyn Transport>, rate: f64, seed: u64) -> Self {
        assert!((0.0..=1.0).contains(&rate), "fault rate must be in [0, 1]");
        Self {
            inner,
            rate,
            seed,
            stats: Arc::default(),
        }
    }

    pub fn stats(&self) -> Arc<FaultStats> {
        self.stats.clone()
    }
}

/// SplitMix64: tiny, seedable, good enough for fault patterns.
use rocket_rng::SplitMix64 as Rng;

struct Corrupter {
    rng: Rng,
    rate: f64,
    stats: Arc<FaultStats>,
}

impl Corrupter {
    /// Corrupt `bytes` in place, compacting dropped ones; returns the new length.
    fn apply(&mut self, bytes: &mut [u8]) -> usize {
        let mut out = 0;
        for i in 0..bytes.len() {
            let u = self.rng.next_f64();
            let mut b = bytes[i];
            if u < self.rate / 2.0 {
                self.stats.dropped.fetch_add(1, Ordering::Relaxed);
                continue;
            } else if u < self.rate {
                b ^= (self.rng.next_u64() % 255 + 1) as u8;
                self.stats.flipped.fetch_add(1, Ordering::Relaxed);
            }
            bytes[out] = b;
            out += 1;
        }
        self.stats
            .bytes
            .fetch_add(bytes.len() as u64, Ordering::Relaxed);
        out
    }
}

struct FaultTx {
    inner: Box<dyn ByteTx>,
    c: Corrupter,
    scratch: Vec<u8>,
}
struct FaultRx {
    inner: Box<dyn ByteRx>,
    c: Corrupter,
}

impl ByteTx for FaultTx {
    fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.scratch.clear();
        self.scratch.extend_from_slice(bytes);
        let n = self.c.apply(&mut self.scratch);
        if n == 0 {
            return Ok(());
        }
        self.inner.send(&self.scratch[..n])
    }
}

impl ByteRx for FaultRx {
    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        let n = self.inner.recv(buf, timeout)?;
        Ok(self.c.apply(&mut buf[..n]))
    }
}

impl Transport for FaultyTransport {
    fn describe(&self) -> String {
        format!("faulty({}, rate {})", self.inner.describe(), self.rate)
    }

    fn split(self: Box<Self>) -> io::Result<(Box<dyn ByteTx>, Box<dyn ByteRx>)> {
        let (tx, rx) = self.inner.split()?;
        let mk = |salt: u64| Corrupter {
            rng: Rng(self.seed ^ salt),
            rate: self.rate,
            stats: self.stats.clone(),
        };
        Ok((
            Box::new(FaultTx {
                inner: tx,
                c: mk(0x5EED_0001),
                scratch: Vec::new(),
            }),
            Box::new(FaultRx {
                inner: rx,
                c: mk(0x5EED_0002),
            }),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transport::mem;

    #[test]
    fn rate_is_respected_and_deterministic() {
        let run = || {
            let (a, b) = mem::pair();
            let f = FaultyTransport::new(Box::new(a), 0.01, 42);
            let stats = f.stats();
            let (mut tx, _rx) = Box::new(f).split().unwrap();
            let (_btx, mut brx) = Box::new(b).split().unwrap();
            let data = vec![0xAAu8; 100_000];
            tx.send(&data).unwrap();
            let mut got = vec![0u8; 200_000];
            let n = brx.recv(&mut got, Duration::from_millis(100)).unwrap();
            got.truncate(n);
            (stats.flipped(), stats.dropped(), got)
        };
        let (flipped, dropped, got) = run();
        assert!((400..=600).contains(&flipped), "flipped {flipped}");
        assert!((400..=600).contains(&dropped), "dropped {dropped}");
        assert_eq!(got.len() as u64, 100_000 - dropped);
        assert_eq!(got.iter().filter(|&&b| b != 0xAA).count() as u64, flipped);
        assert_eq!(run().2, got, "same seed, same faults");
    }
}
