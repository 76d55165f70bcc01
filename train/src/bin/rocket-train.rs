//! `rocket-train`: the training toolchain's command line (task synthesis today; imitation
//! and RL subcommands join it).
use anyhow::Result;
use clap::{Parser, Subcommand};
use rocket_tasks::SynthConfig;
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "rocket-train", version, about = "ROCKET training toolchain")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Synthesize cross-view tasks into a task store (DIR/tasks.jsonl + manifest.json).
    Synth {
        /// Number of tasks.
        #[arg(long)]
        count: u64,
        /// Seed: the same seed and arguments give the same store.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Family weights, e.g. approach=1,break=1,interact=1,melee_hunt=1,archery=1.
        #[arg(long)]
        mix: Option<String>,
        /// Difficulty levels, drawn uniformly, e.g. easy,medium,hard.
        #[arg(long, default_value = "easy,medium,hard")]
        difficulty: String,
        /// Episode time limit, steps.
        #[arg(long, default_value_t = 600)]
        time_limit: u32,
        /// Fewest target pixels in the 640×360 goal view.
        #[arg(long)]
        min_pixels: Option<u32>,
        /// Fraction of tasks with the entities spawned in the goal view.
        #[arg(long)]
        goal_fraction: Option<f64>,
        /// Fraction of bird's-eye goal views.
        #[arg(long)]
        birds_eye_fraction: Option<f64>,
        /// Tasks sharing a world seed and neighbourhood.
        #[arg(long)]
        tasks_per_site: Option<u32>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        #[arg(long)]
        out: PathBuf,
    },
    /// Contact sheets (PNG) per family × difficulty of a task store.
    TasksGallery {
        /// The task store directory.
        dir: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Tasks per sheet.
        #[arg(long, default_value_t = 6)]
        per_sheet: usize,
    },
}

fn main() {
    if let Err(e) = run(Cli::parse()) {
        eprintln!("rocket-train: error: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Synth {
            count,
            seed,
            mix,
            difficulty,
            time_limit,
            min_pixels,
            goal_fraction,
            birds_eye_fraction,
            tasks_per_site,
            threads,
            quiet,
            out,
        } => {
            let d = SynthConfig::default();
            let config = SynthConfig {
                seed,
                mix: match mix {
                    Some(m) => train::cli::parse_mix(&m)?,
                    None => d.mix.clone(),
                },
                difficulties: train::cli::parse_difficulties(&difficulty)?,
                time_limit,
                min_pixels: min_pixels.unwrap_or(d.min_pixels),
                goal_fraction: goal_fraction.unwrap_or(d.goal_fraction),
                birds_eye_fraction: birds_eye_fraction.unwrap_or(d.birds_eye_fraction),
                tasks_per_site: tasks_per_site.unwrap_or(d.tasks_per_site),
                ..d
            };
            let threads = threads
                .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
            train::cli::synth(config, count, threads, &out, quiet)
        }
        Command::TasksGallery {
            dir,
            out,
            per_sheet,
        } => train::cli::tasks_gallery(&dir, &out, per_sheet),
    }
}
