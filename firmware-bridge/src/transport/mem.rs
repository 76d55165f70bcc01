//! In-memory byte channel: a connected pair, for tests and the `mock` endpoint.
//!
//! Each direction is one byte queue behind a mutex, with room for [`CAPACITY`] bytes reserved
//! up front. A send copies its bytes in and a receive copies them out, so once the queues are
//! warm neither side allocates. The edge loop's whole tick, bridge send included, is checked
//! allocation-free on this transport. Dropping a half closes its direction, as a
//! dropped channel end does, and the peer then gets `BrokenPipe`.

use super::{ByteRx, ByteTx, Transport};
use std::collections::VecDeque;
use std::io;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// Bytes each direction holds before a send has to grow the queue (which allocates).
pub const CAPACITY: usize = 64 * 1024;

#[derive(Default)]
struct Queue {
    bytes: VecDeque<u8>,
    /// One of the two ends is gone.
    closed: bool,
}

struct Pipe {
    q: Mutex<Queue>,
    ready: Condvar,
}

impl Pipe {
    fn new() -> Arc<Self> {
        Arc::new(Pipe {
            q: Mutex::new(Queue {
                bytes: VecDeque::with_capacity(CAPACITY),
                closed: false,
            }),
            ready: Condvar::new(),
        })
    }

    fn close(&self) {
        self.q.lock().unwrap_or_else(|e| e.into_inner()).closed = true;
        self.ready.notify_all();
    }
}

fn closed() -> io::Error {
    io::Error::new(io::ErrorKind::BrokenPipe, "in-memory peer closed")
}

/// One end of an in-memory link. Dropped unsplit, it closes both directions.
pub struct MemTransport {
    /// `None` once split.
    pipes: Option<(Arc<Pipe>, Arc<Pipe>)>,
    name: &'static str,
}

impl Drop for MemTransport {
    fn drop(&mut self) {
        if let Some((tx, rx)) = self.pipes.take() {
            tx.close();
            rx.close();
        }
    }
}

/// Two connected ends: bytes sent on one arrive at the other, in order.
pub fn pair() -> (MemTransport, MemTransport) {
    let (ab, ba) = (Pipe::new(), Pipe::new());
    (
        MemTransport {
            pipes: Some((ab.clone(), ba.clone())),
            name: "mem:a",
        },
        MemTransport {
            pipes: Some((ba, ab)),
            name: "mem:b",
        },
    )
}

/// The sending half; dropping it closes its direction (the peer's receive then fails).
struct MemTx(Arc<Pipe>);

/// The receiving half; dropping it closes its direction (the peer's send then fails).
struct MemRx(Arc<Pipe>);

impl Drop for MemTx {
    fn drop(&mut self) {
        self.0.close();
    }
}

impl Drop for MemRx {
    fn drop(&mut self) {
        self.0.close();
    }
}

impl ByteTx for MemTx {
    fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        let mut q = self.0.q.lock().unwrap_or_else(|e| e.into_inner());
        if q.closed {
            return Err(closed());
        }
        q.bytes.extend(bytes);
        drop(q);
        self.0.ready.notify_all();
        Ok(())
    }
}

impl ByteRx for MemRx {
    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        let pipe = &self.0;
        let deadline = Instant::now() + timeout;
        let mut q = pipe.q.lock().unwrap_or_else(|e| e.into_inner());
        while q.bytes.is_empty() {
            if q.closed {
                return Err(closed());
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(0);
            }
            q = pipe
                .ready
                .wait_timeout(q, left)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
        let n = q.bytes.len().min(buf.len());
        for (dst, src) in buf[..n].iter_mut().zip(q.bytes.drain(..n)) {
            *dst = src;
        }
        Ok(n)
    }
}

impl Transport for MemTransport {
    fn describe(&self) -> String {
        self.name.to_string()
    }

    fn split(mut self: Box<Self>) -> io::Result<(Box<dyn ByteTx>, Box<dyn ByteRx>)> {
        let (tx, rx) = self.pipes.take().ok_or_else(closed)?;
        Ok((Box::new(MemTx(tx)), Box::new(MemRx(rx))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_arrive_in_order_and_a_dropped_end_closes_the_link() {
        let (a, b) = pair();
        let (mut atx, mut arx) = Box::new(a).split().unwrap();
        let (mut btx, mut brx) = Box::new(b).split().unwrap();
        atx.send(b"hello ").unwrap();
        atx.send(b"world").unwrap();
        let mut buf = [0u8; 8];
        let n = brx.recv(&mut buf, Duration::from_millis(10)).unwrap();
        assert_eq!(&buf[..n], b"hello wo");
        let n = brx.recv(&mut buf, Duration::from_millis(10)).unwrap();
        assert_eq!(&buf[..n], b"rld");
        // Nothing pending: the timeout passes with 0 bytes.
        assert_eq!(brx.recv(&mut buf, Duration::from_millis(5)).unwrap(), 0);
        btx.send(b"back").unwrap();
        let n = arx.recv(&mut buf, Duration::from_millis(10)).unwrap();
        assert_eq!(&buf[..n], b"back");
        drop((btx, brx));
        assert_eq!(
            atx.send(b"x").unwrap_err().kind(),
            io::ErrorKind::BrokenPipe
        );
        assert_eq!(
            arx.recv(&mut buf, Duration::from_millis(5))
                .unwrap_err()
                .kind(),
            io::ErrorKind::BrokenPipe
        );
    }

    #[test]
    fn a_waiting_receiver_wakes_on_send() {
        let (a, b) = pair();
        let (mut atx, _arx) = Box::new(a).split().unwrap();
        let (_btx, mut brx) = Box::new(b).split().unwrap();
        let t = std::thread::spawn(move || {
            let mut buf = [0u8; 4];
            let n = brx.recv(&mut buf, Duration::from_secs(5)).unwrap();
            buf[..n].to_vec()
        });
        std::thread::sleep(Duration::from_millis(20));
        atx.send(b"ping").unwrap();
        assert_eq!(t.join().unwrap(), b"ping");
    }
}
