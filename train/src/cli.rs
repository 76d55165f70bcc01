//! The `rocket-train` subcommands' implementations (the binary only parses arguments).

use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use rocket_tasks::store::Manifest;
use rocket_tasks::synth::Progress;
use rocket_tasks::{synthesize, Difficulty, Family, SynthConfig, TaskStore};
use std::path::Path;
use std::time::Instant;

/// Parses `approach=1,break=2,...` into family weights (families not named get 0).
pub fn parse_mix(s: &str) -> Result<Vec<(Family, f64)>> {
    let mut mix = Vec::new();
    for part in s.split(',').filter(|p| !p.trim().is_empty()) {
        let (name, w) = part
            .split_once('=')
            .with_context(|| format!("--mix: `{part}` must be FAMILY=WEIGHT, e.g. approach=1"))?;
        let family = Family::from_name(name.trim()).with_context(|| {
            format!("--mix: unknown family `{name}` (expected approach, break, interact, melee_hunt or archery)")
        })?;
        let w: f64 = w
            .trim()
            .parse()
            .with_context(|| format!("--mix: weight of {name} must be a number, got `{w}`"))?;
        if !(w.is_finite() && w >= 0.0) {
            bail!("--mix: weight of {name} must be finite and ≥ 0, got {w}");
        }
        if mix.iter().any(|(f, _)| *f == family) {
            bail!("--mix: {name} is given twice");
        }
        mix.push((family, w));
    }
    if mix.iter().map(|(_, w)| w).sum::<f64>() <= 0.0 {
        bail!("--mix: at least one family needs a positive weight");
    }
    Ok(mix)
}

/// Parses a comma list of names with `from_name`, dropping repeats; `flag`, `kind` and
/// `expected` go into the errors.
fn parse_list<T: PartialEq>(
    s: &str,
    flag: &str,
    kind: &str,
    expected: &str,
    from_name: fn(&str) -> Option<T>,
) -> Result<Vec<T>> {
    let mut out = Vec::new();
    for name in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let v = from_name(name)
            .with_context(|| format!("{flag}: unknown {kind} `{name}` (expected {expected})"))?;
        if !out.contains(&v) {
            out.push(v);
        }
    }
    if out.is_empty() {
        bail!("{flag}: name at least one of {expected}");
    }
    Ok(out)
}

/// Parses `approach,break,...` (`--family`).
pub fn parse_families(s: &str) -> Result<Vec<Family>> {
    parse_list(
        s,
        "--family",
        "family",
        "approach, break, interact, melee_hunt or archery",
        Family::from_name,
    )
}

/// Parses `easy,medium,hard`.
pub fn parse_difficulties(s: &str) -> Result<Vec<Difficulty>> {
    parse_list(
        s,
        "--difficulty",
        "level",
        "easy, medium or hard",
        Difficulty::from_name,
    )
}

struct Bar(ProgressBar);

impl Progress for Bar {
    fn task_done(&self) {
        self.0.inc(1);
    }
}

/// `MIN,MAX` → `[MIN, MAX]`: finite, 1 ≤ MIN ≤ MAX (a toy distance range, blocks).
pub fn parse_range(s: &str) -> Result<[f64; 2]> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let nums: Vec<f64> = parts.iter().filter_map(|p| p.parse().ok()).collect();
    match nums[..] {
        [lo, hi]
            if parts.len() == 2 && lo.is_finite() && hi.is_finite() && 1.0 <= lo && lo <= hi =>
        {
            Ok([lo, hi])
        }
        _ => bail!("`{s}`: expected MIN,MAX with 1 <= MIN <= MAX (blocks)"),
    }
}

/// `rocket-train synth --toy`: [`rocket_tasks::toy::toy_approach`] tasks as a store.
pub fn toy_tasks(
    count: u64,
    seed: u64,
    time_limit: u32,
    distance: [f64; 2],
    max_angle: f64,
    out: &Path,
) -> Result<()> {
    if count == 0 {
        bail!("--count must be at least 1");
    }
    if !(max_angle.is_finite() && (0.0..=180.0).contains(&max_angle)) {
        bail!("--toy-angle {max_angle}: expected 0 to 180 degrees");
    }
    let cfg = rocket_tasks::toy::ToyConfig {
        count: count as usize,
        seed,
        time_limit,
        distance,
        max_angle,
    };
    let tasks = rocket_tasks::toy::toy_approach(&cfg)?;
    let config = SynthConfig {
        seed,
        mix: vec![(rocket_tasks::Family::Approach, 1.0)],
        difficulties: vec![rocket_tasks::Difficulty::Easy],
        time_limit,
        ..SynthConfig::default()
    };
    let mut manifest = Manifest::new(&config, &tasks, Default::default());
    manifest.generator = Some("toy_approach".into());
    TaskStore::write(out, &tasks, &manifest)?;
    println!("{} toy approach tasks -> {}", tasks.len(), out.display());
    Ok(())
}

/// `rocket-train synth`: synthesizes `count` tasks into `out` and reports rates and
/// rejections.
pub fn synth(
    config: SynthConfig,
    count: u64,
    threads: usize,
    out: &Path,
    quiet: bool,
) -> Result<()> {
    config.validate()?;
    if count == 0 {
        bail!("--count must be at least 1");
    }
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(count)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} synth [{bar:40}] {pos}/{len} tasks  {per_sec}  eta {eta}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    let t = Instant::now();
    let (tasks, rejections) = synthesize(&config, count, threads, &Bar(bar.clone()))?;
    bar.finish_and_clear();
    let dt = t.elapsed().as_secs_f64();
    let manifest = Manifest::new(&config, &tasks, rejections);
    TaskStore::write(out, &tasks, &manifest)?;
    println!(
        "{} tasks in {:.1} s: {:.0} tasks/s on {} threads ({:.0} per thread) -> {}",
        tasks.len(),
        dt,
        tasks.len() as f64 / dt,
        threads,
        tasks.len() as f64 / dt / threads as f64,
        out.display()
    );
    let fams: Vec<String> = manifest
        .families
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    let diffs: Vec<String> = manifest
        .difficulties
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    println!("families: {}", fams.join(", "));
    println!("difficulties: {}", diffs.join(", "));
    let rej: Vec<String> = rejections
        .pairs()
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    println!(
        "rejected candidates: {} ({})",
        rejections.total(),
        rej.join(", ")
    );
    Ok(())
}

/// `rocket-train tasks-gallery`.
pub fn tasks_gallery(dir: &Path, out: &Path, per_sheet: usize) -> Result<()> {
    let store = TaskStore::open(dir)?;
    if store.tasks.is_empty() {
        bail!("{}: the store has no tasks", dir.display());
    }
    let files = rocket_tasks::gallery::contact_sheets(&store, out, per_sheet)?;
    for f in &files {
        println!("{}", f.display());
    }
    println!("{} contact sheets in {}", files.len(), out.display());
    Ok(())
}

/// `rocket-train ship`: the checkpoint `weights` (a file or a run directory), checked against
/// the model `config`, written as float16 safetensors to `out` (the shipped policy's format).
/// Returns the bytes written.
pub fn ship(weights: &Path, config: &str, out: &Path) -> Result<u64> {
    use crate::checkpoint::{load_into, write_half, StateDict};
    let file = if weights.is_dir() {
        weights.join("checkpoint.safetensors")
    } else {
        weights.to_path_buf()
    };
    let sd = StateDict::read(&file).with_context(|| format!("--weights {}", file.display()))?;
    let cfg = export::model_config::ModelConfig::preset_or_file(config)
        .with_context(|| format!("--config {config}"))?;
    let mut vs = tch::nn::VarStore::new(tch::Device::Cpu);
    let _model = crate::model::Rocket2::new(&vs, &cfg);
    load_into(&mut vs, &sd)
        .with_context(|| format!("--weights {}: not a {config} checkpoint", file.display()))?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    write_half(&sd, out)?;
    Ok(std::fs::metadata(out)
        .with_context(|| format!("reading back {}", out.display()))?
        .len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn family_and_difficulty_lists_parse_and_name_bad_input() {
        assert_eq!(
            parse_families("archery, approach,archery").unwrap(),
            vec![Family::Archery, Family::Approach]
        );
        let e = parse_families("approach,arch").unwrap_err().to_string();
        assert!(e.contains("--family: unknown family `arch`"), "{e}");
        let e = parse_families(" , ").unwrap_err().to_string();
        assert!(e.contains("--family: name at least one of"), "{e}");
        assert_eq!(
            parse_difficulties("hard,easy").unwrap(),
            vec![Difficulty::Hard, Difficulty::Easy]
        );
        let e = parse_difficulties("insane").unwrap_err().to_string();
        assert!(e.contains("--difficulty: unknown level `insane`"), "{e}");
    }
}
