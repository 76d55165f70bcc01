//! Rollout worker processes (`rocket-train rl --workers W`): the trainer starts W child
//! processes (`rocket-train rl-worker`), each stepping its own `envs` TaskEnvs with its own
//! copy of the policy, and restarts any that die.
//!
//! **Boundary** (what the networked version of the scale-out issue replaces):
//! * worker → trainer: a stream of messages on the worker's stdout, each
//!   `[tag u8][len u32 LE][payload]`: a fragment (its safetensors bytes, as the store writes
//!   them), a finished episode (JSON) or a progress report after every tick (JSON: steps
//!   executed, envs rebuilt, steps dropped, steps in fragments still open). The trainer
//!   reads each worker on its own thread into one bounded queue, so a trainer that falls
//!   behind blocks the workers (back-pressure) instead of piling up stale fragments.
//! * trainer → workers: the weights. After every update the trainer writes
//!   `RUN/broadcast/policy.safetensors` (temp + rename) and then `RUN/broadcast/version.json`
//!   (the policy version and the value normaliser, which the workers need to denormalise
//!   values). A worker checks `version.json` before every tick and reloads when the version
//!   moved. A fragment is labelled with the version the worker acted with, so the replay's
//!   `max_staleness` sees the real policy lag.
//!
//! **Faults.** A worker whose stream ends (it crashed, was killed, or wrote a torn message)
//! is reaped and started again with a fresh worker id (fragment keys stay unique, and the
//! GAE chains of the dead worker simply end). Its lost work is counted: the steps in the
//! fragments it still had open at its last progress report. A worker exits by itself when
//! its stdout is closed (the trainer is gone).

use super::fragment::Fragment;
use super::normalize::EwmaNormalizer;
use super::rollout::{EpisodeEnd, Rollout, RolloutConfig, TaskSampler, TickOut};
use super::run::RlConfig;
use crate::checkpoint;
use crate::il::write_atomic;
use crate::model::Rocket2;
use anyhow::{bail, Context, Result};
use export::model_config::ModelConfig;
use rocket_rng::Xoshiro256StarStar;
use rocket_tasks::TaskStore;
use serde::{Deserialize, Serialize};
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError, SyncSender};
use std::time::Duration;
use tch::nn;

const TAG_FRAGMENT: u8 = 1;
const TAG_EPISODE: u8 = 2;
const TAG_PROGRESS: u8 = 3;
/// The largest message a reader accepts (a fragment of 1024 steps at 128 px is ~50 MB).
const MAX_MESSAGE: u32 = 1 << 30;

/// What every worker of a run is told (`RUN/workers/spec.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct WorkerSpec {
    pub config: RlConfig,
    pub tasks: PathBuf,
    /// The frozen reference (the imitation checkpoint).
    pub reference: PathBuf,
    /// `RUN/broadcast`.
    pub broadcast: PathBuf,
    pub device: String,
    /// libtorch intra-op threads per worker.
    pub threads: i32,
}

/// `RUN/broadcast/version.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Broadcast {
    pub version: u64,
    pub norm: EwmaNormalizer,
}

/// A worker's report after each tick.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    pub steps: u64,
    pub failures: u64,
    pub dropped_steps: u64,
    /// Steps in fragments not yet complete.
    pub open_steps: u64,
}

/// One message of the worker stream.
#[derive(Debug)]
pub enum Msg {
    Fragment(Box<Fragment>),
    Episode(EpisodeEnd),
    Progress(Progress),
}

/// Writes one message.
pub fn write_msg(w: &mut impl Write, m: &Msg) -> Result<()> {
    let (tag, payload) = match m {
        Msg::Fragment(f) => (TAG_FRAGMENT, f.to_bytes()?),
        Msg::Episode(e) => (TAG_EPISODE, serde_json::to_vec(e)?),
        Msg::Progress(p) => (TAG_PROGRESS, serde_json::to_vec(p)?),
    };
    let len = u32::try_from(payload.len()).context("a message over 4 GiB")?;
    w.write_all(&[tag])?;
    w.write_all(&len.to_le_bytes())?;
    w.write_all(&payload)?;
    Ok(())
}

/// Reads one message; `None` at a clean end of stream (between messages). A stream that
/// ends inside a message, an unknown tag or a payload that does not parse is an error.
pub fn read_msg(r: &mut impl Read) -> Result<Option<Msg>> {
    let mut head = [0u8; 5];
    let mut got = 0;
    while got < head.len() {
        match r.read(&mut head[got..])? {
            0 if got == 0 => return Ok(None),
            0 => bail!("the stream ended inside a message header"),
            n => got += n,
        }
    }
    let len = u32::from_le_bytes(head[1..5].try_into().expect("4 bytes"));
    if len > MAX_MESSAGE {
        bail!("a message of {len} bytes (the limit is {MAX_MESSAGE})");
    }
    let mut payload = vec![0u8; len as usize];
    r.read_exact(&mut payload)
        .context("the stream ended inside a message")?;
    Ok(Some(match head[0] {
        TAG_FRAGMENT => Msg::Fragment(Box::new(Fragment::from_bytes(
            &payload,
            Path::new("<worker stream>"),
        )?)),
        TAG_EPISODE => Msg::Episode(serde_json::from_slice(&payload)?),
        TAG_PROGRESS => Msg::Progress(serde_json::from_slice(&payload)?),
        t => bail!("unknown message tag {t}"),
    }))
}

/// Publishes the weights and the normaliser for the workers (weights first, each file
/// written then renamed).
pub fn publish(dir: &Path, vs: &nn::VarStore, version: u64, norm: &EwmaNormalizer) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    checkpoint::save(vs, dir.join("policy.safetensors"))?;
    let b = Broadcast {
        version,
        norm: norm.clone(),
    };
    write_atomic(&dir.join("version.json"), &serde_json::to_vec(&b)?)
}

fn read_broadcast(dir: &Path) -> Result<Broadcast> {
    let p = dir.join("version.json");
    let text = std::fs::read(&p).with_context(|| format!("reading {}", p.display()))?;
    serde_json::from_slice(&text)
        .with_context(|| format!("{}: not a broadcast record", p.display()))
}

/// `rocket-train rl-worker`: runs until its stdout closes.
pub fn worker_main(spec_path: &Path, id: u32, seed: u64) -> Result<()> {
    let text = std::fs::read_to_string(spec_path)
        .with_context(|| format!("reading {}", spec_path.display()))?;
    let spec: WorkerSpec = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a worker spec", spec_path.display()))?;
    tch::set_num_threads(spec.threads.max(1));
    let device = crate::il::parse_device(&spec.device)?;
    let c = &spec.config;
    let mcfg = ModelConfig::preset_or_file(&c.model)?;
    let store = TaskStore::open(&spec.tasks)?;
    let mut sampler = TaskSampler::new(&store.tasks, &c.family_mix()?, &c.difficulty_mix()?, seed)?;
    let load = |path: &Path| -> Result<(nn::VarStore, Rocket2)> {
        let mut vs = nn::VarStore::new(device);
        let m = Rocket2::new(&vs, &mcfg);
        checkpoint::load_into(&mut vs, &checkpoint::StateDict::read(path)?)?;
        Ok((vs, m))
    };
    let (_ref_vs, reference) = load(&spec.reference)?;
    let mut b = read_broadcast(&spec.broadcast)?;
    let (mut vs, model) = load(&spec.broadcast.join("policy.safetensors"))?;
    let mut roll = Rollout::new(
        RolloutConfig {
            worker: id,
            envs: c.envs,
            fragment_len: c.fragment_len,
            seed: seed ^ 0x9E37_79B9_7F4A_7C15,
            deadline: c.batch_deadline_ms.map(Duration::from_millis),
            progress_reward: c.reward.progress,
        },
        &mcfg,
        device,
    )?;
    let mut out = BufWriter::new(std::io::stdout().lock());
    loop {
        if let Ok(nb) = read_broadcast(&spec.broadcast) {
            if nb.version != b.version {
                // A newer file may land between the two reads: then the fragments are
                // labelled older than the weights, which only overstates the lag.
                if let Ok(sd) =
                    checkpoint::StateDict::read(spec.broadcast.join("policy.safetensors"))
                {
                    checkpoint::load_into(&mut vs, &sd)?;
                    b = nb;
                }
            }
        }
        let TickOut {
            fragments,
            episodes,
            steps,
            failures,
            dropped_steps,
            ..
        } = roll.tick(&model, Some(&reference), b.version, &mut sampler, &b.norm)?;
        let mut msgs: Vec<Msg> = episodes.into_iter().map(Msg::Episode).collect();
        msgs.extend(fragments.into_iter().map(|f| Msg::Fragment(Box::new(f))));
        msgs.push(Msg::Progress(Progress {
            steps: steps as u64,
            failures: failures as u64,
            dropped_steps: dropped_steps as u64,
            open_steps: roll.open_steps() as u64,
        }));
        for m in &msgs {
            if write_msg(&mut out, m).is_err() {
                return Ok(()); // the trainer is gone
            }
        }
        if out.flush().is_err() {
            return Ok(());
        }
    }
}

enum Event {
    Msg(Msg),
    Closed(String),
}

struct Slot {
    child: Child,
    /// Which start of this slot the events come from.
    generation: u64,
    last_open_steps: u64,
    /// Consecutive starts of this slot that ended before it delivered a fragment.
    barren_starts: u32,
}

/// A slot whose worker dies this many times in a row without delivering a fragment stops
/// the run (a crash loop: a bad spec, a missing file), naming its log.
const MAX_BARREN_STARTS: u32 = 5;

/// The trainer's side: W worker processes and the queue their streams feed.
pub struct WorkerPool {
    exe: PathBuf,
    spec: PathBuf,
    logs: PathBuf,
    slots: Vec<Slot>,
    tx: SyncSender<(usize, u64, Event)>,
    rx: Receiver<(usize, u64, Event)>,
    rng: Xoshiro256StarStar,
    generation: u64,
    /// Workers restarted after their stream ended.
    pub restarts: u64,
    /// Steps lost with them (in fragments they had open).
    pub lost_steps: u64,
}

impl WorkerPool {
    /// Writes `RUN/workers/spec.json` and starts `n` workers of `exe` (`rocket-train`).
    pub fn start(exe: &Path, run: &Path, spec: &WorkerSpec, n: usize, seed: u64) -> Result<Self> {
        let dir = run.join("workers");
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let spec_path = dir.join("spec.json");
        write_atomic(&spec_path, &serde_json::to_vec_pretty(spec)?)?;
        let (tx, rx) = sync_channel(16 * n.max(1));
        let mut pool = WorkerPool {
            exe: exe.to_path_buf(),
            spec: spec_path,
            logs: dir,
            slots: Vec::new(),
            tx,
            rx,
            rng: Xoshiro256StarStar::new(seed),
            generation: 0,
            restarts: 0,
            lost_steps: 0,
        };
        for i in 0..n {
            let s = pool.spawn(i)?;
            pool.slots.push(s);
        }
        pool.write_pids()?;
        Ok(pool)
    }

    /// The workers' process ids (also in `RUN/workers/pids.json`).
    pub fn pids(&self) -> Vec<u32> {
        self.slots.iter().map(|s| s.child.id()).collect()
    }

    fn write_pids(&self) -> Result<()> {
        write_atomic(
            &self.logs.join("pids.json"),
            &serde_json::to_vec(&self.pids())?,
        )
    }

    fn spawn(&mut self, i: usize) -> Result<Slot> {
        self.generation += 1;
        let generation = self.generation;
        // A fresh id per start: fragment keys never collide with a dead worker's.
        let id = self.rng.next_u64() as u32;
        let seed = self.rng.next_u64();
        let log_path = self.logs.join(format!("worker-{i}.log"));
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&log_path)
            .with_context(|| format!("opening {}", log_path.display()))?;
        let mut child = Command::new(&self.exe)
            .arg("rl-worker")
            .arg("--spec")
            .arg(&self.spec)
            .args(["--id", &id.to_string(), "--seed", &seed.to_string()])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::from(log))
            .spawn()
            .with_context(|| format!("starting worker {i} ({} rl-worker)", self.exe.display()))?;
        let stdout: ChildStdout = child.stdout.take().expect("piped");
        let tx = self.tx.clone();
        std::thread::Builder::new()
            .name(format!("rl-worker-{i}"))
            .spawn(move || {
                let mut r = BufReader::with_capacity(1 << 20, stdout);
                loop {
                    match read_msg(&mut r) {
                        Ok(Some(m)) => {
                            if tx.send((i, generation, Event::Msg(m))).is_err() {
                                return;
                            }
                        }
                        Ok(None) => {
                            let _ = tx.send((i, generation, Event::Closed("exited".into())));
                            return;
                        }
                        Err(e) => {
                            let _ = tx.send((i, generation, Event::Closed(format!("{e:#}"))));
                            return;
                        }
                    }
                }
            })
            .context("starting a reader thread")?;
        Ok(Slot {
            child,
            generation,
            last_open_steps: 0,
            barren_starts: 0,
        })
    }

    /// Blocks for the next events (at least one message, at most `max` of them) and returns
    /// what they carried, restarting any worker whose stream ended.
    pub fn collect(&mut self, max: usize) -> Result<TickOut> {
        let mut out = TickOut::default();
        let mut n = 0;
        while n < max.max(1) {
            let ev = if n == 0 {
                match self.rx.recv_timeout(Duration::from_secs(600)) {
                    Ok(ev) => ev,
                    Err(RecvTimeoutError::Timeout) => {
                        bail!(
                            "no rollout worker reported for 10 minutes (logs in {})",
                            self.logs.display()
                        )
                    }
                    Err(RecvTimeoutError::Disconnected) => bail!("every worker queue closed"),
                }
            } else {
                match self.rx.try_recv() {
                    Ok(ev) => ev,
                    Err(_) => break,
                }
            };
            n += 1;
            let (i, generation, ev) = ev;
            if self.slots[i].generation != generation {
                continue; // from a worker already replaced
            }
            match ev {
                Event::Msg(Msg::Fragment(f)) => {
                    self.slots[i].barren_starts = 0;
                    out.fragments.push(*f);
                }
                Event::Msg(Msg::Episode(e)) => out.episodes.push(e),
                Event::Msg(Msg::Progress(p)) => {
                    out.steps += p.steps as usize;
                    out.failures += p.failures as usize;
                    out.dropped_steps += p.dropped_steps as usize;
                    self.slots[i].last_open_steps = p.open_steps;
                }
                Event::Closed(why) => {
                    let _ = self.slots[i].child.kill();
                    let status = self.slots[i].child.wait().ok();
                    eprintln!(
                        "rl: worker {i} stopped ({why}; {}), restarting it; see {}",
                        status.map_or("status unknown".into(), |s| s.to_string()),
                        self.logs.join(format!("worker-{i}.log")).display()
                    );
                    self.restarts += 1;
                    self.lost_steps += self.slots[i].last_open_steps;
                    let barren = self.slots[i].barren_starts + 1;
                    if barren >= MAX_BARREN_STARTS {
                        bail!(
                            "rollout worker {i} stopped {barren} times in a row before delivering a fragment ({why}); see {}",
                            self.logs.join(format!("worker-{i}.log")).display()
                        );
                    }
                    self.slots[i] = self.spawn(i)?;
                    self.slots[i].barren_starts = barren;
                    self.write_pids()?;
                }
            }
        }
        Ok(out)
    }
}

impl Drop for WorkerPool {
    fn drop(&mut self) {
        for s in &mut self.slots {
            let _ = s.child.kill();
            let _ = s.child.wait();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_round_trip_and_torn_streams_are_errors() {
        let key = crate::rl::fragment::FragmentKey {
            worker: 3,
            env: 1,
            seq: 7,
        };
        let f =
            crate::rl::fragment::tests::random_fragment(key, 2, 8, &mut Xoshiro256StarStar::new(5));
        let e = EpisodeEnd {
            family: rocket_tasks::Family::Approach,
            difficulty: rocket_tasks::Difficulty::Hard,
            success: true,
            steps: 12,
            ret: 1.0,
        };
        let p = Progress {
            steps: 8,
            failures: 1,
            dropped_steps: 3,
            open_steps: 5,
        };
        let mut buf = Vec::new();
        for m in [
            Msg::Fragment(Box::new(f.clone())),
            Msg::Episode(e),
            Msg::Progress(p),
        ] {
            write_msg(&mut buf, &m).unwrap();
        }
        let mut r = &buf[..];
        match read_msg(&mut r).unwrap() {
            Some(Msg::Fragment(g)) => assert_eq!(*g, f),
            other => panic!("expected the fragment, got {other:?}"),
        }
        assert!(matches!(read_msg(&mut r).unwrap(), Some(Msg::Episode(x)) if x == e));
        assert!(matches!(read_msg(&mut r).unwrap(), Some(Msg::Progress(x)) if x == p));
        assert!(read_msg(&mut r).unwrap().is_none());
        // Cut inside the fragment: an error, not a short fragment.
        let mut r = &buf[..buf.len() / 2];
        assert!(read_msg(&mut r).is_err());
        // An unknown tag.
        let mut bad = buf.clone();
        bad[0] = 9;
        let e = read_msg(&mut &bad[..]).unwrap_err().to_string();
        assert!(e.contains("tag 9"), "{e}");
    }
}
