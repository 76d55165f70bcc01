//! Byte transports between host and car. The protocol is a byte stream (COBS frames), so
//! every transport only moves bytes; CAN segments the stream into 8-byte frames.
//!
//! A transport is split into a sending and a receiving half so one thread can block on
//! receive while others send.

pub mod can;
pub mod fault;
pub mod mem;
pub mod serial;

use std::io;
use std::time::Duration;

/// Sending half.
pub trait ByteTx: Send {
    /// Send all of `bytes`.
    fn send(&mut self, bytes: &[u8]) -> io::Result<()>;
}

/// Receiving half.
pub trait ByteRx: Send {
    /// Wait up to `timeout` for bytes; `Ok(0)` means the timeout passed with nothing received.
    /// A closed peer is an error of kind `BrokenPipe`/`UnexpectedEof`.
    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize>;
}

/// A bidirectional byte link.
pub trait Transport: Send {
    /// Human-readable endpoint, for logs and errors.
    fn describe(&self) -> String;
    /// Split into independently usable halves.
    fn split(self: Box<Self>) -> io::Result<(Box<dyn ByteTx>, Box<dyn ByteRx>)>;
}

/// Where to connect, parsed from `serial:PATH[@BAUD]`, `can:IFACE[#NODE]` or `mock`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Endpoint {
    Serial { path: String, baud: u32 },
    Can { iface: String, node: u8 },
    Mock,
}

impl std::str::FromStr for Endpoint {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "mock" {
            return Ok(Endpoint::Mock);
        }
        if let Some(rest) = s.strip_prefix("serial:") {
            let (path, baud) = match rest.rsplit_once('@') {
                Some((p, b)) => (
                    p,
                    b.parse()
                        .map_err(|_| format!("`{s}`: baud rate `{b}` is not an integer"))?,
                ),
                None => (rest, serial::DEFAULT_BAUD),
            };
            if path.is_empty() {
                return Err(format!(
                    "`{s}`: expected serial:PATH, e.g. serial:/dev/ttyUSB0"
                ));
            }
            return Ok(Endpoint::Serial {
                path: path.into(),
                baud,
            });
        }
        if let Some(rest) = s.strip_prefix("can:") {
            let (iface, node) = match rest.split_once('#') {
                Some((i, n)) => (
                    i,
                    n.parse()
                        .map_err(|_| format!("`{s}`: node id `{n}` is not 0..=127"))?,
                ),
                None => (rest, 0),
            };
            if iface.is_empty() || node > can::MAX_NODE {
                return Err(format!(
                    "`{s}`: expected can:IFACE[#NODE] with NODE 0..={}",
                    can::MAX_NODE
                ));
            }
            return Ok(Endpoint::Can {
                iface: iface.into(),
                node,
            });
        }
        Err(format!(
            "`{s}`: expected serial:PATH[@BAUD], can:IFACE[#NODE] or mock"
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_endpoints() {
        assert_eq!("mock".parse::<Endpoint>().unwrap(), Endpoint::Mock);
        assert_eq!(
            "serial:/dev/ttyUSB0@115200".parse::<Endpoint>().unwrap(),
            Endpoint::Serial {
                path: "/dev/ttyUSB0".into(),
                baud: 115200
            }
        );
        assert_eq!(
            "serial:/dev/pts/3".parse::<Endpoint>().unwrap(),
            Endpoint::Serial {
                path: "/dev/pts/3".into(),
                baud: serial::DEFAULT_BAUD
            }
        );
        assert_eq!(
            "can:vcan0#3".parse::<Endpoint>().unwrap(),
            Endpoint::Can {
                iface: "vcan0".into(),
                node: 3
            }
        );
        assert!("tcp:1.2.3.4"
            .parse::<Endpoint>()
            .unwrap_err()
            .contains("expected"));
        assert!("can:vcan0#999".parse::<Endpoint>().is_err());
    }
}
