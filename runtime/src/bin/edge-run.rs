//! `edge-run`: the ROCKET policy on the car. Thin: flags → `runtime::edge`.

use anyhow::Result;
use clap::Parser;
use firmware_bridge::Endpoint;
use runtime::edge::{EdgeOptions, EdgeRun, Interaction};
use runtime::policy::Provider;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

#[derive(Parser)]
#[command(about = "Run the exported ROCKET policy on the car: camera → policy → action map → car")]
struct Cli {
    /// v4l2:/dev/videoN, dir:PATH (image sequence), mcap:FILE (replay), or
    /// mock[:LAYOUT][:N][:start=SEED|X,Y,YAW] (the simulator's car room, LAYOUT easy, hard or
    /// open, the car starting at trial pose SEED or at X,Y metres facing YAW degrees; with
    /// --bridge mock it follows the mock car and the run ends when the car reaches the ball)
    #[arg(long)]
    camera: String,
    /// Goal view image (PNG/JPEG)
    #[arg(long)]
    goal: PathBuf,
    /// Target mask on the goal view (PNG, same size as the goal image; nonzero = target)
    #[arg(long)]
    goal_mask: Option<PathBuf>,
    /// Target box on the goal view, pixels: x0,y0,x1,y1
    #[arg(long)]
    goal_box: Option<String>,
    #[arg(long, value_enum, default_value = "approach")]
    interaction: Interaction,
    /// Exported model directory (manifest.json + graphs)
    #[arg(long)]
    model: PathBuf,
    /// serial:PATH[@BAUD], can:IFACE[#NODE] or mock
    #[arg(long, default_value = "mock")]
    bridge: Endpoint,
    /// Car config TOML (default: embedded configs/car/default.toml)
    #[arg(long)]
    car_config: Option<PathBuf>,
    /// Ticks per second: each tick has a deadline of 1/hz (finite, > 0)
    #[arg(long, default_value_t = 2.0, value_parser = parse_hz, allow_hyphen_values = true)]
    hz: f64,
    /// Run ticks back to back with no deadline (replays, offline evaluation); overrides --hz
    #[arg(long)]
    no_deadline: bool,
    /// Classifier-free guidance with scale K: a second, unconditioned pass (zero goal,
    /// obj_id −1) on the same model, mixed as (1+K)·cond − K·uncond (ROCKET-2's cfg_coef)
    #[arg(long, value_name = "K", allow_hyphen_values = true)]
    cfg_scale: Option<f32>,
    #[arg(long)]
    max_steps: Option<u64>,
    /// Record the run to this MCAP file
    #[arg(long)]
    record: Option<PathBuf>,
    /// Sample actions with this seed (default: greedy)
    #[arg(long)]
    seed: Option<u64>,
    /// Sampling temperature with --seed: softmax(logp / T)
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    temperature: f32,
    /// The buttons head's own temperature with --seed (0: greedy buttons, the camera still
    /// sampled at --temperature); default: --temperature
    #[arg(long, value_name = "T", allow_hyphen_values = true)]
    buttons_temperature: Option<f32>,
    /// Action-mapping table (default: embedded configs/action_maps/robot_car.toml)
    #[arg(long)]
    action_map: Option<PathBuf>,
    /// ONNX Runtime intra-op threads
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Execution provider: cpu, cuda or tensorrt (the last two need an ONNX Runtime built
    /// with them, e.g. the onnxruntime-gpu library via ORT_DYLIB_PATH)
    #[arg(long = "ep", value_enum, default_value_t = Provider::Cpu)]
    ep: Provider,
    /// Refuse camera frames older than this many ms
    #[arg(long, default_value_t = 1000)]
    max_frame_age_ms: u64,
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

fn run() -> Result<()> {
    let cli = Cli::parse();
    let shutdown = Arc::new(AtomicBool::new(false));
    {
        let s = shutdown.clone();
        ctrlc::set_handler(move || s.store(true, Ordering::Relaxed))?;
    }
    let opts = EdgeOptions {
        camera: cli.camera,
        goal: cli.goal,
        goal_mask: cli.goal_mask,
        goal_box: cli.goal_box,
        interaction: cli.interaction,
        model: cli.model,
        bridge: cli.bridge,
        car_config: cli.car_config,
        // The loop reads 0 as no deadline.
        hz: if cli.no_deadline { 0.0 } else { cli.hz },
        cfg_scale: cli.cfg_scale,
        max_steps: cli.max_steps,
        record: cli.record,
        seed: cli.seed,
        temperature: cli.temperature,
        buttons_temperature: cli.buttons_temperature,
        action_map: cli.action_map,
        threads: cli.threads,
        provider: cli.ep,
        max_frame_age: Duration::from_millis(cli.max_frame_age_ms),
        argv: std::env::args().collect(),
        clock: runtime::clock::system(),
    };
    let summary = EdgeRun::start(opts, shutdown)?.run()?;
    println!(
        "steps {}  end {:?}  overruns {}  stale frames {}  mean tick {:.1} ms",
        summary.steps, summary.end, summary.overruns, summary.stale_frames, summary.mean_tick_ms
    );
    // The last few actions (the recording has every one).
    let first = summary.steps - summary.actions.len() as u64;
    for (i, a) in summary.actions.iter().enumerate() {
        println!(
            "action {}: buttons {} camera {}",
            first + i as u64,
            a.buttons,
            a.camera
        );
    }
    // Scripts read this line (scripts/room_trials.sh).
    if let runtime::edge::EndReason::RoomCollision(what) = summary.end {
        println!(
            "room: hit the {what} after {} step{} (the car's footprint touched it)",
            summary.steps,
            if summary.steps == 1 { "" } else { "s" }
        );
    } else if let Some(ok) = summary.room_success {
        if ok {
            println!(
                "room: success after {} step{} (within 0.5 m of the ball, ball in view)",
                summary.steps,
                if summary.steps == 1 { "" } else { "s" }
            );
        } else {
            println!("room: not at the ball");
        }
    }
    if let Some(p) = summary.record {
        println!("recorded {}", p.display());
    }
    Ok(())
}

/// `--hz`: a finite rate above 0 (0, negatives, NaN and infinity are refused).
fn parse_hz(s: &str) -> Result<f64, String> {
    let hz: f64 = s
        .parse()
        .map_err(|_| format!("`{s}` is not a number; expected ticks per second, e.g. 2"))?;
    if hz.is_finite() && hz > 0.0 {
        Ok(hz)
    } else {
        Err(format!(
            "{s} is not a rate; expected a finite number of ticks per second above 0 \
             (for no deadline use --no-deadline)"
        ))
    }
}
