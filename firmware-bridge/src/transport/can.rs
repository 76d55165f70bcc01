//! CAN transport: the COBS byte stream carried in classic CAN 2.0A frames (11-bit ids,
//! up to 8 data bytes).
//!
//! ID map (node `N` = 0..=127, default 0):
//!
//! | id            | direction   | content                                   |
//! |---------------|-------------|-------------------------------------------|
//! | `0x100 + 2N`  | host → car  | next 1..=8 bytes of the host's COBS stream |
//! | `0x101 + 2N`  | car → host  | next 1..=8 bytes of the car's COBS stream  |
//!
//! Segmentation: a protocol frame (≤ `MAX_ENCODED_LEN` = 55 bytes) is cut into consecutive
//! 8-byte CAN frames, the last one shorter; the COBS `0x00` delimiter marks where a protocol
//! frame ends, so no extra segmentation header is needed and a lost CAN frame costs exactly
//! the protocol frame it belonged to (its CRC fails) — the same recovery as on serial. The
//! host → car id is numerically lower, so commands win arbitration against telemetry.
//!
//! Running against real interfaces: `sudo modprobe vcan && sudo ip link add dev vcan0 type
//! vcan && sudo ip link set up vcan0`, then `mock-car --link can:vcan0` and
//! `car --link can:vcan0 square`; on hardware `sudo ip link set can0 up type can bitrate 500000`.

use super::{ByteRx, ByteTx, Transport};
use std::collections::VecDeque;
use std::io;
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

pub const MAX_NODE: u8 = 127;
const HOST_TO_CAR_BASE: u16 = 0x100;

/// Which side of the link this endpoint is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Host,
    Car,
}

/// CAN ids used by node `node` (host → car, car → host).
pub const fn ids(node: u8) -> (u16, u16) {
    let base = HOST_TO_CAR_BASE + 2 * node as u16;
    (base, base + 1)
}

/// A classic CAN data frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CanFrame8 {
    pub id: u16,
    pub len: u8,
    pub data: [u8; 8],
}

impl CanFrame8 {
    pub fn new(id: u16, bytes: &[u8]) -> Self {
        assert!(bytes.len() <= 8 && id <= 0x7FF);
        let mut data = [0u8; 8];
        data[..bytes.len()].copy_from_slice(bytes);
        Self {
            id,
            len: bytes.len() as u8,
            data,
        }
    }
    pub fn payload(&self) -> &[u8] {
        &self.data[..self.len as usize]
    }
}

pub trait CanTx: Send {
    fn send_frame(&mut self, frame: &CanFrame8) -> io::Result<()>;
}
pub trait CanRx: Send {
    /// `Ok(None)` on timeout.
    fn recv_frame(&mut self, timeout: Duration) -> io::Result<Option<CanFrame8>>;
}
/// A CAN interface that can be split into halves.
pub trait CanBus: Send {
    fn describe(&self) -> String;
    fn split(self: Box<Self>) -> io::Result<(Box<dyn CanTx>, Box<dyn CanRx>)>;
}

/// The byte stream over a CAN bus.
pub struct CanTransport {
    bus: Box<dyn CanBus>,
    tx_id: u16,
    rx_id: u16,
}

impl CanTransport {
    pub fn new(bus: Box<dyn CanBus>, node: u8, role: Role) -> Self {
        let (h2c, c2h) = ids(node);
        let (tx_id, rx_id) = match role {
            Role::Host => (h2c, c2h),
            Role::Car => (c2h, h2c),
        };
        Self { bus, tx_id, rx_id }
    }
}

struct StreamTx {
    tx: Box<dyn CanTx>,
    id: u16,
}
struct StreamRx {
    rx: Box<dyn CanRx>,
    id: u16,
    pending: VecDeque<u8>,
}

impl ByteTx for StreamTx {
    fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        for chunk in bytes.chunks(8) {
            self.tx.send_frame(&CanFrame8::new(self.id, chunk))?;
        }
        Ok(())
    }
}

impl ByteRx for StreamRx {
    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        let deadline = Instant::now() + timeout;
        while self.pending.is_empty() {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.rx.recv_frame(left)? {
                // Frames of other nodes and our own direction share the bus: skip them.
                Some(f) if f.id == self.id => self.pending.extend(f.payload()),
                Some(_) => {}
                None => return Ok(0),
            }
            if Instant::now() >= deadline && self.pending.is_empty() {
                return Ok(0);
            }
        }
        let n = self.pending.len().min(buf.len());
        for (dst, src) in buf.iter_mut().zip(self.pending.drain(..n)) {
            *dst = src;
        }
        Ok(n)
    }
}

impl Transport for CanTransport {
    fn describe(&self) -> String {
        format!(
            "{} (tx id {:#05x}, rx id {:#05x})",
            self.bus.describe(),
            self.tx_id,
            self.rx_id
        )
    }

    fn split(self: Box<Self>) -> io::Result<(Box<dyn ByteTx>, Box<dyn ByteRx>)> {
        let (tx, rx) = self.bus.split()?;
        Ok((
            Box::new(StreamTx { tx, id: self.tx_id }),
            Box::new(StreamRx {
                rx,
                id: self.rx_id,
                pending: VecDeque::new(),
            }),
        ))
    }
}

// ---------------------------------------------------------------------------------------------
// In-memory bus: every frame a node sends is delivered to every other node, in order.

/// A shared in-memory CAN bus; make nodes with [`MemCanBus::node`].
/// Attached nodes: (node index, its inbox).
type Nodes = Arc<Mutex<Vec<(usize, Sender<CanFrame8>)>>>;

#[derive(Clone, Default)]
pub struct MemCanBus {
    nodes: Nodes,
    frames_sent: Arc<Mutex<u64>>,
}

/// One node on a [`MemCanBus`].
pub struct MemCanNode {
    bus: MemCanBus,
    me: usize,
    rx: Receiver<CanFrame8>,
}

impl MemCanBus {
    pub fn new() -> Self {
        Self::default()
    }

    /// Attach a node.
    pub fn node(&self) -> MemCanNode {
        let (tx, rx) = channel();
        let mut nodes = self.nodes.lock().unwrap();
        let me = nodes.len();
        nodes.push((me, tx));
        MemCanNode {
            bus: self.clone(),
            me,
            rx,
        }
    }

    /// Frames put on the bus so far.
    pub fn frames_sent(&self) -> u64 {
        *self.frames_sent.lock().unwrap()
    }
}

struct MemCanTx {
    bus: MemCanBus,
    me: usize,
}
struct MemCanRx(Receiver<CanFrame8>);

impl CanTx for MemCanTx {
    fn send_frame(&mut self, frame: &CanFrame8) -> io::Result<()> {
        let nodes = self.bus.nodes.lock().unwrap();
        for (id, tx) in nodes.iter() {
            if *id != self.me {
                // A detached node just misses frames, as on a real bus.
                let _ = tx.send(*frame);
            }
        }
        *self.bus.frames_sent.lock().unwrap() += 1;
        Ok(())
    }
}

impl CanRx for MemCanRx {
    fn recv_frame(&mut self, timeout: Duration) -> io::Result<Option<CanFrame8>> {
        match self.0.recv_timeout(timeout) {
            Ok(f) => Ok(Some(f)),
            Err(RecvTimeoutError::Timeout) => Ok(None),
            Err(RecvTimeoutError::Disconnected) => {
                Err(io::Error::new(io::ErrorKind::BrokenPipe, "CAN bus gone"))
            }
        }
    }
}

impl CanBus for MemCanNode {
    fn describe(&self) -> String {
        format!("memcan:node{}", self.me)
    }
    fn split(self: Box<Self>) -> io::Result<(Box<dyn CanTx>, Box<dyn CanRx>)> {
        Ok((
            Box::new(MemCanTx {
                bus: self.bus,
                me: self.me,
            }),
            Box::new(MemCanRx(self.rx)),
        ))
    }
}

// ---------------------------------------------------------------------------------------------
// SocketCAN (Linux): `can0`, `vcan0`, …

/// A Linux SocketCAN interface.
pub struct SocketCanBus {
    iface: String,
}

impl SocketCanBus {
    /// Checks that the interface can be opened now, so a typo fails at connect time.
    pub fn open(iface: &str) -> io::Result<Self> {
        use socketcan::Socket;
        socketcan::CanSocket::open(iface).map_err(|e| {
            io::Error::new(
                e.kind(),
                format!("opening SocketCAN interface {iface}: {e}"),
            )
        })?;
        Ok(Self {
            iface: iface.to_string(),
        })
    }
}

struct SocketCanTx(socketcan::CanSocket);
struct SocketCanRx(socketcan::CanSocket);

impl CanTx for SocketCanTx {
    fn send_frame(&mut self, frame: &CanFrame8) -> io::Result<()> {
        use socketcan::{EmbeddedFrame, Socket, StandardId};
        let id = StandardId::new(frame.id).ok_or_else(|| io::Error::other("CAN id above 0x7FF"))?;
        let f = socketcan::CanFrame::new(id, frame.payload())
            .ok_or_else(|| io::Error::other("CAN payload above 8 bytes"))?;
        self.0.write_frame(&f)
    }
}

impl CanRx for SocketCanRx {
    fn recv_frame(&mut self, timeout: Duration) -> io::Result<Option<CanFrame8>> {
        use socketcan::{EmbeddedFrame, Id, Socket};
        match self
            .0
            .read_frame_timeout(timeout.max(Duration::from_millis(1)))
        {
            Ok(f) => match f.id() {
                Id::Standard(id) if f.data().len() <= 8 && !f.is_remote_frame() => {
                    Ok(Some(CanFrame8::new(id.as_raw(), f.data())))
                }
                _ => Ok(None),
            },
            Err(e)
                if e.kind() == io::ErrorKind::TimedOut || e.kind() == io::ErrorKind::WouldBlock =>
            {
                Ok(None)
            }
            Err(e) => Err(e),
        }
    }
}

impl CanBus for SocketCanBus {
    fn describe(&self) -> String {
        format!("can:{}", self.iface)
    }
    fn split(self: Box<Self>) -> io::Result<(Box<dyn CanTx>, Box<dyn CanRx>)> {
        use socketcan::Socket;
        // Two sockets on one interface: the kernel loops our own frames back to the other
        // socket, which the stream receiver drops by id.
        let tx = socketcan::CanSocket::open(&self.iface)?;
        let rx = socketcan::CanSocket::open(&self.iface)?;
        Ok((Box::new(SocketCanTx(tx)), Box::new(SocketCanRx(rx))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stream_is_segmented_into_8_byte_frames_and_reassembled() {
        let bus = MemCanBus::new();
        let host = Box::new(CanTransport::new(Box::new(bus.node()), 3, Role::Host));
        let car = Box::new(CanTransport::new(Box::new(bus.node()), 3, Role::Car));
        let (mut htx, _hrx) = host.split().unwrap();
        let (_ctx, mut crx) = car.split().unwrap();
        let msg: Vec<u8> = (1..=55u8).collect();
        htx.send(&msg).unwrap();
        assert_eq!(bus.frames_sent(), 7, "55 bytes = 6 full frames + 7 bytes");
        let mut got = Vec::new();
        let mut buf = [0u8; 16];
        while got.len() < msg.len() {
            let n = crx.recv(&mut buf, Duration::from_millis(200)).unwrap();
            assert!(n > 0, "timed out after {} bytes", got.len());
            got.extend_from_slice(&buf[..n]);
        }
        assert_eq!(got, msg);
    }

    #[test]
    fn frames_of_other_nodes_are_ignored() {
        let bus = MemCanBus::new();
        let other = Box::new(CanTransport::new(Box::new(bus.node()), 4, Role::Host));
        let car = Box::new(CanTransport::new(Box::new(bus.node()), 3, Role::Car));
        let (mut otx, _) = other.split().unwrap();
        let (_, mut crx) = car.split().unwrap();
        otx.send(&[1, 2, 3]).unwrap();
        let mut buf = [0u8; 8];
        assert_eq!(crx.recv(&mut buf, Duration::from_millis(50)).unwrap(), 0);
    }

    #[test]
    fn id_map() {
        assert_eq!(ids(0), (0x100, 0x101));
        assert_eq!(ids(5), (0x10A, 0x10B));
        assert_eq!(ids(MAX_NODE), (0x1FE, 0x1FF));
    }
}
