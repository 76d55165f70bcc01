//! `rocket-train expert`: the scripted expert on a task store, written as a demonstration set
//! (`rocket_tasks::demo`) with a success report per family × difficulty.
//!
//! **DAgger** (`--policy ONNX_DIR`): a learner drives and the expert labels. Every step the
//! expert computes its action for the state the learner reached (the BC label); the exported
//! policy, through the same `EdgeModel` graphs and decoding as `edge-run`, picks what is
//! executed, except with probability `--beta` per step, when the expert's action is. The
//! learner is fed the executed action as its previous action, as it is at deployment. The
//! set records the learner's states with the expert's labels (steps the learner chose are
//! marked `perturbed`), so imitation on it teaches recovery from the learner's own mistakes:
//! facing the ground, walking off, a trunk in the way. The report is then the success of the
//! mixture that drove.

use crate::edge_policy::EdgePolicy;
use anyhow::{bail, Context, Result};
use export::vpt;
use indicatif::{ProgressBar, ProgressStyle};
use rocket_rng::Xoshiro256StarStar;
use rocket_tasks::demo::{
    record_episode_with, DemoConfig, DemoManifest, DemoWriter, EpisodeRecord,
};
use rocket_tasks::expert::{Expert, ExpertAction, ExpertConfig};
use rocket_tasks::report::Tally;
use rocket_tasks::vpt::from_env;
use rocket_tasks::{GoalRenderer, GoalView, TaskEnv, TaskStore};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;
use voxel_sim::pixel_env::ObsConfig;

/// What `rocket-train expert` runs.
#[derive(Clone, Debug)]
pub struct ExpertArgs {
    pub tasks: PathBuf,
    /// Episodes: the store's tasks in order, cycling (each pass with new perturbations).
    pub episodes: usize,
    pub out: PathBuf,
    pub size: usize,
    pub epsilon: f64,
    pub burst: u32,
    pub search: bool,
    /// Target pixels that end the search (`--search-pixels`).
    pub search_pixels: usize,
    /// Gaze-locked walking (`--gaze`, `ExpertConfig::gaze`).
    pub gaze: bool,
    pub seed: u64,
    pub threads: usize,
    pub shard_frames: usize,
    pub report: Option<PathBuf>,
    /// DAgger: this exported model drives (see the module docs).
    pub policy: Option<PathBuf>,
    /// DAgger: probability per step that the expert's action is executed instead.
    pub beta: f64,
    /// DAgger: the learner's sampling temperature (seeded Gumbel-max, as `edge-run`).
    pub temperature: f32,
    pub quiet: bool,
}

impl Default for ExpertArgs {
    /// `rocket-train expert`'s defaults (one thread), with no store, output or episodes yet.
    fn default() -> Self {
        ExpertArgs {
            tasks: PathBuf::new(),
            episodes: 0,
            out: PathBuf::new(),
            size: 64,
            epsilon: 0.0,
            burst: 4,
            search: false,
            search_pixels: rocket_tasks::expert::SEEN_PIXELS,
            gaze: false,
            seed: 0,
            threads: 1,
            shard_frames: 16384,
            report: None,
            policy: None,
            beta: 0.0,
            temperature: 1.0,
            quiet: false,
        }
    }
}

/// The learner of a DAgger episode: the exported policy's driver, sampling its actions; with
/// probability `beta` per step the expert's label is executed instead.
struct Learner<'a, 'm> {
    driver: &'a mut EdgePolicy<'m>,
    rng: Xoshiro256StarStar,
    beta: f64,
}

impl<'a, 'm> Learner<'a, 'm> {
    /// A learner for one episode of `task`, its sampling and β draws seeded by the episode
    /// (so the set does not depend on the threads); the driver is reused across episodes.
    fn begin(
        driver: &'a mut EdgePolicy<'m>,
        task: &rocket_tasks::Task,
        goal: &GoalView,
        seed: u64,
        a: &ExpertArgs,
    ) -> Result<Self> {
        driver.set_sampler(Some(vpt::Sampler::with_temperature(
            seed ^ 0x5A3F,
            a.temperature,
        )));
        driver.begin(&goal.rgb, &goal.mask, task.obj_id)?;
        Ok(Learner {
            driver,
            rng: Xoshiro256StarStar::new(seed ^ 0xBE7A),
            beta: a.beta,
        })
    }

    /// The learner's step in `env`'s current state: `None` when the expert's action runs.
    /// The model steps either way, so its memory holds every frame.
    fn act(
        &mut self,
        env: &mut TaskEnv,
        expert: &ExpertAction,
    ) -> Result<Option<voxel_sim::Action>> {
        let a = self.driver.decide(env.obs().rgb)?;
        if self.beta > 0.0 && self.rng.next_f64() < self.beta {
            self.driver
                .executed(&rocket_tasks::expert::classes(&expert.executed));
            return Ok(None);
        }
        Ok(Some(from_env(&self.driver.executed(&a))))
    }
}

/// The flags every demonstration recorder checks first, in this order.
pub(crate) fn check_recording(
    episodes: usize,
    size: usize,
    epsilon: f64,
    threads: usize,
) -> Result<()> {
    if episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    if !(16..=512).contains(&size) {
        bail!("--size {size}: expected 16 to 512 pixels");
    }
    if !(0.0..=1.0).contains(&epsilon) {
        bail!("--epsilon {epsilon}: expected a probability in [0, 1]");
    }
    if threads == 0 {
        bail!("--threads must be at least 1");
    }
    Ok(())
}

/// Records episodes `0..episodes` on `threads` threads and adds them to `writer` in episode
/// order, whatever order the threads finish in, so a set does not depend on the thread count.
/// Each thread builds its own recorder with `recorder` (its env, renderer, learner…) and calls
/// it with the episode index; `seen` sees every episode just before it is written. A progress
/// bar (`label`, hidden when `quiet`) counts episodes and frames. Finishes the set, prints its
/// size and rate, and returns its manifest.
pub(crate) fn record_in_order<R>(
    label: &str,
    quiet: bool,
    threads: usize,
    episodes: usize,
    mut writer: DemoWriter,
    recorder: &(dyn Fn() -> Result<R> + Sync),
    mut seen: impl FnMut(usize, &EpisodeRecord),
) -> Result<DemoManifest>
where
    R: FnMut(usize) -> Result<EpisodeRecord>,
{
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(episodes as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} {label} [{{bar:40}}] {{pos}}/{{len}} episodes  {{per_sec}}  eta {{eta}}  {{msg}}"
        ))
        .expect("valid template")
        .progress_chars("=> "),
    );
    let next = AtomicUsize::new(0);
    let t0 = Instant::now();
    let (tx, rx) = std::sync::mpsc::sync_channel::<(usize, Result<EpisodeRecord>)>(2 * threads);
    let mut frames = 0usize;
    std::thread::scope(|s| -> Result<()> {
        for _ in 0..threads {
            let (tx, next) = (tx.clone(), &next);
            s.spawn(move || {
                let mut record = match recorder() {
                    Ok(r) => r,
                    Err(e) => {
                        let _ = tx.send((0, Err(e)));
                        return;
                    }
                };
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= episodes || tx.send((i, record(i))).is_err() {
                        return;
                    }
                }
            });
        }
        drop(tx);
        let mut pending = BTreeMap::new();
        let mut want = 0;
        for (i, rec) in rx {
            pending.insert(i, rec?);
            while let Some(rec) = pending.remove(&want) {
                seen(want, &rec);
                frames += rec.steps.len();
                writer.add(&rec)?;
                want += 1;
                bar.inc(1);
                bar.set_message(format!("{frames} frames"));
            }
        }
        Ok(())
    })?;
    bar.finish_and_clear();
    let dir = writer.dir().to_path_buf();
    let m = writer.finish()?;
    let dt = t0.elapsed().as_secs_f64();
    println!(
        "{} episodes, {} frames, {} segments in {:.1} s ({:.0} frames/s on {} threads) -> {}",
        m.episodes,
        m.frames,
        m.segments,
        dt,
        m.frames as f64 / dt,
        threads,
        dir.display()
    );
    Ok(m)
}

/// Runs the expert and writes the set; returns the tally.
pub fn expert(a: &ExpertArgs) -> Result<Tally> {
    check_recording(a.episodes, a.size, a.epsilon, a.threads)?;
    if a.search_pixels == 0 || a.search_pixels > a.size * a.size {
        bail!(
            "--search-pixels {}: expected 1 to {} (the pixels of a {}×{} frame)",
            a.search_pixels,
            a.size * a.size,
            a.size,
            a.size
        );
    }
    if !(0.0..=1.0).contains(&a.beta) {
        bail!("--beta {}: expected a probability in [0, 1]", a.beta);
    }
    if !vpt::Sampler::valid_temperature(a.temperature) {
        bail!(
            "--temperature {}: expected a finite number above 0",
            a.temperature
        );
    }
    if a.policy.is_none() && (a.beta != 0.0 || a.temperature != 1.0) {
        bail!("--beta and --temperature steer the DAgger learner: add --policy ONNX_DIR");
    }
    let model = match &a.policy {
        Some(dir) => {
            let m = runtime::policy::EdgeModel::load(dir, 1).with_context(|| {
                format!("--policy {}: loading the exported model", dir.display())
            })?;
            let s = m.cfg.image_size();
            if s != a.size {
                bail!(
                    "--policy {} takes {s}×{s} frames but --size is {}: pass --size {s}",
                    dir.display(),
                    a.size
                );
            }
            Some(m)
        }
        None => None,
    };
    let store = TaskStore::open(&a.tasks)?;
    if store.tasks.is_empty() {
        bail!("{}: the store has no tasks", a.tasks.display());
    }
    let mut source = BTreeMap::new();
    source.insert("tasks".into(), a.tasks.display().to_string());
    source.insert("epsilon".into(), a.epsilon.to_string());
    source.insert("burst".into(), a.burst.to_string());
    source.insert("search".into(), a.search.to_string());
    source.insert("search_pixels".into(), a.search_pixels.to_string());
    source.insert("gaze".into(), a.gaze.to_string());
    source.insert("seed".into(), a.seed.to_string());
    if let Some(p) = &a.policy {
        source.insert("dagger_policy".into(), p.display().to_string());
        source.insert("dagger_beta".into(), a.beta.to_string());
        source.insert("dagger_temperature".into(), a.temperature.to_string());
    }
    source.insert(
        "argv".into(),
        std::env::args().collect::<Vec<_>>().join(" "),
    );
    let config = DemoConfig {
        image_size: a.size,
        shard_frames: a.shard_frames,
        scene: a.size % rocket_tasks::demo::SCENE_CELL == 0,
        ..DemoConfig::default()
    };
    let writer = DemoWriter::create(&a.out, config.clone(), source)?;
    let mut tally = Tally::default();
    let (store, config) = (&store, &config);
    let recorder = || -> Result<_> {
        let mut env = TaskEnv::new(ObsConfig {
            width: a.size,
            height: a.size,
            ids: true,
        });
        let mut goals = GoalRenderer::new();
        // The learner's driver (model and episode state), carried across episodes.
        let mut learner = model
            .as_ref()
            .map(|m| EdgePolicy::new(m, None))
            .transpose()?;
        Ok(move |i: usize| -> Result<EpisodeRecord> {
            let task = &store.tasks[i % store.tasks.len()];
            let seed = rocket_rng::splitmix64(a.seed ^ (i as u64).wrapping_mul(0x9E37));
            let mut ex = Expert::new(ExpertConfig {
                epsilon: a.epsilon,
                burst: a.burst,
                search: a.search,
                search_pixels: a.search_pixels,
                gaze: a.gaze,
                seed,
            });
            (|| -> Result<EpisodeRecord> {
                let goal = goals.goal(task, a.size, a.size)?;
                let (len, g) = (config.min_relabel_len, &goal);
                match learner.as_mut() {
                    Some(driver) => {
                        let mut l = Learner::begin(driver, task, g, seed, a)?;
                        record_episode_with(&mut env, task, &mut ex, g, len, &mut |env, x| {
                            l.act(env, x)
                        })
                    }
                    None => {
                        record_episode_with(&mut env, task, &mut ex, g, len, &mut |_, _| Ok(None))
                    }
                }
            })()
            .with_context(|| format!("task {}", task.id))
        })
    };
    record_in_order(
        "expert",
        a.quiet,
        a.threads,
        a.episodes,
        writer,
        &recorder,
        |i, rec| {
            let task = &store.tasks[i % store.tasks.len()];
            tally.add(
                task.family,
                task.difficulty,
                rec.success,
                rec.reached,
                rec.steps.len() as u32,
                None,
            );
        },
    )?;
    let report = tally.report();
    print!("{}", report.to_markdown());
    if let Some(p) = &a.report {
        report
            .write(p)
            .with_context(|| format!("writing {}", p.display()))?;
        println!("report: {} (+ .md)", p.display());
    }
    Ok(tally)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn search_pixels_outside_the_frame_is_an_error_naming_the_flag() {
        let mut a = ExpertArgs {
            tasks: PathBuf::from("no-such-store"),
            episodes: 1,
            out: PathBuf::from("no-such-out"),
            size: 16,
            search: true,
            search_pixels: 0,
            quiet: true,
            ..ExpertArgs::default()
        };
        let e = expert(&a).unwrap_err().to_string();
        assert!(e.contains("--search-pixels 0: expected 1 to 256"), "{e}");
        a.search_pixels = 257;
        let e = expert(&a).unwrap_err().to_string();
        assert!(e.contains("--search-pixels 257: expected 1 to 256"), "{e}");
        // In range, the next check is the store itself.
        a.search_pixels = 256;
        let e = format!("{:#}", expert(&a).unwrap_err());
        assert!(e.contains("no-such-store"), "{e}");
    }

    /// `--gaze` reaches the expert and the set records it; the gaze expert solves the near,
    /// in-view toy tasks.
    #[test]
    fn gaze_is_recorded_in_the_set_and_solves_toy_tasks() {
        let tmp = tempfile::tempdir().unwrap();
        let tasks = tmp.path().join("toy");
        let d = rocket_tasks::toy::ToyConfig::default();
        crate::cli::toy_tasks(4, 9, 60, d.distance, d.max_angle, &tasks).unwrap();
        let out = tmp.path().join("demos");
        let tally = expert(&ExpertArgs {
            tasks,
            episodes: 4,
            out: out.clone(),
            size: 32,
            search: true,
            gaze: true,
            quiet: true,
            ..ExpertArgs::default()
        })
        .unwrap();
        assert_eq!(tally.report().overall.episodes, 4);
        assert!(
            tally.report().overall.success >= 0.75,
            "{:?}",
            tally.report().overall
        );
        let set = rocket_tasks::demo::DemoSet::open(&out).unwrap();
        assert_eq!(
            set.manifest.source.get("gaze").map(String::as_str),
            Some("true")
        );
    }
}
