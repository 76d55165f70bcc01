//! The bridge between the host and the Mecanum car.
//!
//! ```text
//!  car-protocol (no_std: wire types, framing, gate, watchdog)
//!        │
//!  firmware-bridge
//!    ├── transport  serial (serialport) · SocketCAN · in-memory · fault injection
//!    ├── kinematics Mecanum inverse/forward, saturation, SE(2) odometry (nalgebra)
//!    ├── host       CarLink: handshake, retried commands, heartbeats, link-loss detection
//!    ├── mock_car   firmware-side handler + motor model + watchdog, on a PTY or in memory
//!    └── bins       `car` (host CLI), `mock-car` (serves a PTY like a real device)
//! ```

pub mod config;
pub mod host;
pub mod kinematics;
pub mod mock_car;
pub mod transport;

pub use config::CarConfig;
pub use host::{CarLink, LinkError, LinkStatus};
pub use mock_car::{MockCar, MockCarServer};
pub use transport::Endpoint;

use transport::can::{CanTransport, Role, SocketCanBus};
use transport::serial::SerialTransport;
use transport::Transport;

/// Open the transport for an endpoint. `Endpoint::Mock` starts an in-process mock car on an
/// in-memory link and returns its server too (keep it alive as long as the link).
pub fn open_endpoint(
    endpoint: &Endpoint,
    cfg: &CarConfig,
) -> std::io::Result<(Box<dyn Transport>, Option<MockCarServer>)> {
    Ok(match endpoint {
        Endpoint::Serial { path, baud } => (Box::new(SerialTransport::open(path, *baud)?), None),
        Endpoint::Can { iface, node } => (
            Box::new(CanTransport::new(
                Box::new(SocketCanBus::open(iface)?),
                *node,
                Role::Host,
            )),
            None,
        ),
        Endpoint::Mock => {
            let (host, car) = transport::mem::pair();
            let server = MockCarServer::spawn(Box::new(car), cfg.clone())?;
            (Box::new(host), Some(server))
        }
    })
}
