//! `mock-car`: serves the simulated car on a PTY (prints the tty path a host should open) or on
//! a CAN interface, running the same protocol code as the firmware.

use anyhow::{Context, Result};
use clap::Parser;
use firmware_bridge::transport::can::{CanTransport, Role, SocketCanBus};
use firmware_bridge::{CarConfig, MockCarServer};
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

#[derive(Parser)]
#[command(about = "Simulated Mecanum car speaking the car protocol")]
struct Cli {
    /// pty (default) or can:IFACE[#NODE]
    #[arg(long, default_value = "pty")]
    link: String,
    /// Car config TOML (default: the embedded configs/car/default.toml)
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override safety.watchdog_timeout_ms
    #[arg(long)]
    watchdog_ms: Option<u32>,
    /// Print the pose every this many seconds (0 = never)
    #[arg(long, default_value_t = 0.0, value_parser = parse_report_s, allow_hyphen_values = true)]
    report_s: f64,
}

fn main() {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .init();
    if let Err(e) = run() {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn run() -> Result<()> {
    let cli = Cli::parse();
    let mut cfg = match &cli.config {
        Some(p) => CarConfig::from_file(p)?,
        None => CarConfig::embedded_default(),
    };
    if let Some(ms) = cli.watchdog_ms {
        cfg = cfg.with_watchdog_ms(ms)?;
    }
    let server = if cli.link == "pty" {
        let s = MockCarServer::spawn_pty(cfg).context("creating the PTY pair")?;
        println!("{}", s.tty_path().unwrap_or("?"));
        s
    } else if let Some(rest) = cli.link.strip_prefix("can:") {
        let (iface, node) = match rest.split_once('#') {
            Some((i, n)) => (i, n.parse().context("CAN node id")?),
            None => (rest, 0u8),
        };
        let bus = SocketCanBus::open(iface)?;
        let s = MockCarServer::spawn(
            Box::new(CanTransport::new(Box::new(bus), node, Role::Car)),
            cfg,
        )?;
        println!("can:{iface}#{node}");
        s
    } else {
        anyhow::bail!("--link `{}`: expected pty or can:IFACE[#NODE]", cli.link);
    };
    std::io::stdout().flush()?;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed))?;
    }
    let mut since = 0.0;
    while !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(50));
        since += 0.05;
        if cli.report_s > 0.0 && since >= cli.report_s {
            since = 0.0;
            let car = server.car();
            let p = car.pose();
            eprintln!(
                "pose x={:+.3} y={:+.3} yaw={:+.1}deg wheels={:?}",
                p.x,
                p.y,
                p.yaw.to_degrees(),
                car.wheels().as_slice()
            );
        }
    }
    Ok(())
}

/// `--report-s`: seconds, finite and ≥ 0.
fn parse_report_s(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!(
            "`{s}`: expected seconds between pose reports, a finite number ≥ 0 (0 = never)"
        )),
    }
}
