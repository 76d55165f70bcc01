//! `car`: host CLI for the Mecanum car. Thin: parses flags, calls `firmware_bridge`.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use firmware_bridge::{open_endpoint, CarConfig, CarLink, Endpoint};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[derive(Parser)]
#[command(about = "Drive the Mecanum car over serial, CAN or an in-process mock")]
struct Cli {
    /// serial:PATH[@BAUD], can:IFACE[#NODE] or mock
    #[arg(long, default_value = "mock")]
    link: Endpoint,
    /// Car config TOML (default: the embedded configs/car/default.toml)
    #[arg(long)]
    config: Option<PathBuf>,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Handshake and print the car's identity and one telemetry record
    Info,
    /// Hold a body twist, then stop
    Twist {
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        vx: f64,
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        vy: f64,
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        wz: f64,
        #[arg(long, default_value_t = 1000)]
        duration_ms: u64,
    },
    /// Translate by dx/dy metres
    Move {
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        dx: f64,
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        dy: f64,
    },
    /// Yaw in place by degrees (counter-clockwise positive)
    Rotate {
        #[arg(long, allow_negative_numbers = true)]
        deg: f64,
    },
    /// Set the camera pitch, degrees
    Pitch {
        #[arg(long, allow_negative_numbers = true)]
        deg: f64,
    },
    /// Sound the beeper
    Beep {
        #[arg(long, default_value_t = 880)]
        freq_hz: u16,
        #[arg(long, default_value_t = 200)]
        duration_ms: u64,
    },
    /// Brake now
    Stop,
    /// Stream telemetry
    Telemetry {
        #[arg(long, default_value_t = 2.0)]
        seconds: f64,
    },
    /// Drive a square (side in metres, in steps), printing odometry after each leg
    Square {
        #[arg(long, default_value_t = 1.0)]
        side: f64,
        #[arg(long, default_value_t = 0.1)]
        step: f64,
    },
}

fn main() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    if let Err(e) = run() {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn print_odom(label: &str, link: &CarLink) -> Result<()> {
    let t = link
        .wait_telemetry(Duration::from_secs(1))
        .context("waiting for telemetry")?;
    println!(
        "{label:<12} x={:+.3} m  y={:+.3} m  yaw={:+7.2} deg  pitch={:+.1} deg  battery={} mV  faults={:#06x}",
        t.x_m,
        t.y_m,
        (t.yaw_rad as f64).to_degrees(),
        t.camera_pitch_deg,
        t.battery_mv,
        t.faults
    );
    Ok(())
}

fn run() -> Result<()> {
    let cli = Cli::parse();
    let cfg = match &cli.config {
        Some(p) => CarConfig::from_file(p)?,
        None => CarConfig::embedded_default(),
    };
    let cancel = Arc::new(AtomicBool::new(false));
    {
        let cancel = cancel.clone();
        ctrlc::set_handler(move || cancel.store(true, Ordering::Relaxed))
            .context("installing the Ctrl+C handler")?;
    }
    let (transport, _mock) =
        open_endpoint(&cli.link, &cfg).with_context(|| format!("opening {:?}", cli.link))?;
    let link = CarLink::connect_with_cancel(transport, cfg, cancel.clone())
        .context("connecting to the car")?;
    let info = link.info();
    eprintln!(
        "connected: protocol v{}, firmware {}.{}.{}, watchdog {} ms",
        info.protocol, info.firmware[0], info.firmware[1], info.firmware[2], info.watchdog_ms
    );
    // Whatever happens below, `link` is dropped on the way out, which sends Stop.
    let result = (|| -> Result<()> {
        match cli.cmd {
            Cmd::Info => print_odom("telemetry", &link)?,
            Cmd::Twist {
                vx,
                vy,
                wz,
                duration_ms,
            } => {
                let d = Duration::from_millis(duration_ms);
                link.twist(vx, vy, wz, d)?;
                let end = Instant::now() + d;
                while Instant::now() < end {
                    if cancel.load(Ordering::Relaxed) {
                        anyhow::bail!("interrupted");
                    }
                    if link.status() == firmware_bridge::LinkStatus::Lost {
                        anyhow::bail!("link to the car lost");
                    }
                    std::thread::sleep(Duration::from_millis(20));
                }
                print_odom("after twist", &link)?;
            }
            Cmd::Move { dx, dy } => {
                link.translate(dx, dy)?;
                print_odom("after move", &link)?;
            }
            Cmd::Rotate { deg } => {
                link.rotate(deg)?;
                print_odom("after rotate", &link)?;
            }
            Cmd::Pitch { deg } => link.camera_pitch(deg)?,
            Cmd::Beep {
                freq_hz,
                duration_ms,
            } => link.beep(freq_hz, Duration::from_millis(duration_ms))?,
            Cmd::Stop => link.stop()?,
            Cmd::Telemetry { seconds } => {
                let end = Instant::now() + Duration::from_secs_f64(seconds);
                while Instant::now() < end && !cancel.load(Ordering::Relaxed) {
                    print_odom("telemetry", &link)?;
                    std::thread::sleep(Duration::from_millis(200));
                }
            }
            Cmd::Square { side, step } => {
                anyhow::ensure!(side > 0.0 && step > 0.0, "--side and --step must be > 0");
                print_odom("start", &link)?;
                let steps = (side / step).round().max(1.0) as usize;
                for leg in 1..=4 {
                    for _ in 0..steps {
                        link.translate(side / steps as f64, 0.0)?;
                    }
                    link.rotate(90.0)?;
                    print_odom(&format!("leg {leg}"), &link)?;
                }
            }
        }
        Ok(())
    })();
    let stats = link.stats();
    link.shutdown().context("sending stop")?;
    tracing::debug!(?stats, "link statistics");
    result
}
