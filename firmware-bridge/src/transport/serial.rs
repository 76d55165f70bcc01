//! Serial transport over `serialport` (USB-UART to the motor controller, or a PTY).

use super::{ByteRx, ByteTx, Transport};
use serialport::SerialPort;
use std::io::{self, Read, Write};
use std::time::Duration;

pub const DEFAULT_BAUD: u32 = 115_200;

/// A serial port carrying the COBS stream.
pub struct SerialTransport {
    port: Box<dyn SerialPort>,
    name: String,
}

impl SerialTransport {
    /// Open a port by path (`/dev/ttyUSB0`, `/dev/pts/N`, …), 8N1, no flow control.
    pub fn open(path: &str, baud: u32) -> io::Result<Self> {
        let port = serialport::new(path, baud)
            .timeout(Duration::from_millis(20))
            .open()
            .map_err(|e| {
                io::Error::new(
                    io::ErrorKind::NotFound,
                    format!("opening serial port {path}: {e}"),
                )
            })?;
        Ok(Self {
            port,
            name: path.to_string(),
        })
    }

    /// Wrap an already open port (e.g. the master side of a PTY pair).
    pub fn from_port(port: Box<dyn SerialPort>, name: impl Into<String>) -> Self {
        Self {
            port,
            name: name.into(),
        }
    }
}

struct SerialTx(Box<dyn SerialPort>);
struct SerialRx {
    port: Box<dyn SerialPort>,
    timeout: Duration,
}

impl ByteTx for SerialTx {
    fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.0.write_all(bytes)?;
        self.0.flush()
    }
}

impl ByteRx for SerialRx {
    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        let timeout = timeout.max(Duration::from_millis(1));
        if timeout != self.timeout {
            self.port.set_timeout(timeout).map_err(io::Error::other)?;
            self.timeout = timeout;
        }
        match self.port.read(buf) {
            Ok(0) => Err(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                "serial port closed",
            )),
            Ok(n) => Ok(n),
            Err(e)
                if e.kind() == io::ErrorKind::TimedOut || e.kind() == io::ErrorKind::WouldBlock =>
            {
                Ok(0)
            }
            Err(e) if e.kind() == io::ErrorKind::Interrupted => Ok(0),
            Err(e) => Err(e),
        }
    }
}

impl Transport for SerialTransport {
    fn describe(&self) -> String {
        format!("serial:{}", self.name)
    }

    fn split(self: Box<Self>) -> io::Result<(Box<dyn ByteTx>, Box<dyn ByteRx>)> {
        let rx = self.port.try_clone().map_err(io::Error::other)?;
        let timeout = rx.timeout();
        Ok((
            Box::new(SerialTx(self.port)),
            Box::new(SerialRx { port: rx, timeout }),
        ))
    }
}
