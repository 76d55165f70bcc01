//! In-memory byte channel: a connected pair, for tests and the `mock` endpoint.

use super::{ByteRx, ByteTx, Transport};
use std::io;
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError, Sender};
use std::time::Duration;

/// One end of an in-memory link.
pub struct MemTransport {
    tx: Sender<Vec<u8>>,
    rx: Receiver<Vec<u8>>,
    name: &'static str,
}

/// Two connected ends: bytes sent on one arrive at the other, in order.
pub fn pair() -> (MemTransport, MemTransport) {
    let (a_tx, b_rx) = channel();
    let (b_tx, a_rx) = channel();
    (
        MemTransport {
            tx: a_tx,
            rx: a_rx,
            name: "mem:a",
        },
        MemTransport {
            tx: b_tx,
            rx: b_rx,
            name: "mem:b",
        },
    )
}

struct MemTx(Sender<Vec<u8>>);
struct MemRx {
    rx: Receiver<Vec<u8>>,
    pending: Vec<u8>,
}

impl ByteTx for MemTx {
    fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.0
            .send(bytes.to_vec())
            .map_err(|_| io::Error::new(io::ErrorKind::BrokenPipe, "in-memory peer closed"))
    }
}

impl ByteRx for MemRx {
    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        if self.pending.is_empty() {
            match self.rx.recv_timeout(timeout) {
                Ok(chunk) => self.pending = chunk,
                Err(RecvTimeoutError::Timeout) => return Ok(0),
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(io::Error::new(
                        io::ErrorKind::BrokenPipe,
                        "in-memory peer closed",
                    ))
                }
            }
        }
        let n = self.pending.len().min(buf.len());
        buf[..n].copy_from_slice(&self.pending[..n]);
        self.pending.drain(..n);
        Ok(n)
    }
}

impl Transport for MemTransport {
    fn describe(&self) -> String {
        self.name.to_string()
    }

    fn split(self: Box<Self>) -> io::Result<(Box<dyn ByteTx>, Box<dyn ByteRx>)> {
        Ok((
            Box::new(MemTx(self.tx)),
            Box::new(MemRx {
                rx: self.rx,
                pending: Vec::new(),
            }),
        ))
    }
}
