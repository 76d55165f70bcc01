//! The networked scale-out (issue 13): a trainer process and any number of rollout worker
//! processes, on any machines, joined by a NATS JetStream server and an object store.
//!
//! ```text
//!  worker ──put fragment object──▶ object store ◀──get (checksum checked)── trainer
//!     │                              (dir / NAS / S3 …)                         ▲
//!     └──index message (id, key, version, steps, bytes, CRC-32C, object)──▶ JetStream stream
//!  trainer ──put weights object, then KV `current`──▶ workers watch, swap between ticks
//!  worker ──heartbeat into KV `live` (TTL)──▶ trainer reports live workers, lost leases
//! ```
//!
//! * **Fragments.** A worker puts each finished fragment (its safetensors bytes, as the
//!   directory store writes them) at `RUN/frags/<id>.safetensors` in the store, then
//!   publishes an index message ([`IndexMsg`], ~300 bytes of JSON) on the run's stream with
//!   the fragment id as `Nats-Msg-Id`, so a retried publish is deduplicated by the server.
//!   The stream is a bounded work queue (`max_msgs`, `max_bytes`, discard new): when the
//!   trainer lags, publishes are refused and workers wait and retry (back-pressure) instead
//!   of filling disks.
//! * **Consumption.** The trainer pulls from one durable consumer with explicit acks. It
//!   reads the object, checks size and checksum against the message (a corrupt or truncated
//!   object is counted and dropped, its message terminated), adds the entry to the replay,
//!   writes the replay and the consumed-fragment ledger to `RUN/net_state.json` (temp +
//!   rename), and only then acks. A trainer killed before its acks gets the messages again
//!   after `ack_wait`; the ledger makes consumption idempotent (an id already consumed is
//!   acked and skipped), and it counts every training use, so no fragment is trained on more
//!   than `max_reuse` times across restarts.
//! * **Weights.** After each update the trainer puts `RUN/weights/v<version>.safetensors`
//!   and then sets the KV key `current` ([`WeightsRecord`]: version, object, size, checksum,
//!   value normaliser). Workers watch the key and swap weights between inference batches;
//!   fragments carry the version they were acted with, so staleness holds across machines.
//! * **Liveness.** Workers put a [`Heartbeat`] under `w<id>` in a KV bucket whose entries
//!   expire after the lease TTL. The trainer watches the bucket, reports the live workers in
//!   its metrics and logs a lease that expired. A worker may join or leave at any time; a
//!   restarted one takes a fresh id.
//! * **The run's inputs** travel through the store too: the trainer puts `spec.json` (the RL
//!   config), `reference.safetensors` (the KL anchor) and `tasks/tasks.jsonl`, so a worker
//!   needs only `--nats`, `--store` and `--run`.

use super::fragment::{
    checksum, meta_of, Fragment, FragmentError, FragmentKey, FragmentMeta, FragmentStore,
};
use super::normalize::EwmaNormalizer;
use super::replay::Replay;
use super::rollout::{EpisodeEnd, Rollout, RolloutConfig, TaskSampler, TickOut};
use super::run::RlConfig;
use crate::checkpoint;
use crate::il::write_atomic;
use crate::model::Rocket2;
use anyhow::{bail, Context, Result};
use async_nats::jetstream::{self, consumer, kv, stream};
use bytes::Bytes;
use export::model_config::ModelConfig;
use futures::StreamExt;
use object_store::path::Path as ObjPath;
use object_store::{ObjectStore, ObjectStoreExt, PutPayload};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tch::nn;

/// How a trainer or worker reaches the bus and the store.
#[derive(Clone, Debug)]
pub struct NetOptions {
    /// NATS server URL(s), comma-separated (`nats://host:4222`).
    pub nats: String,
    /// Object store URL: `file:///path`, a plain directory path, or (with the matching
    /// feature) `s3://bucket/prefix`, `gs://…`, `az://…`.
    pub store: String,
    /// The run's name: its stream, buckets and store prefix (`[A-Za-z0-9_-]+`).
    pub run: String,
    /// Stream bounds: messages and bytes waiting for the trainer (back-pressure).
    pub max_msgs: i64,
    pub max_bytes: i64,
    /// How long the trainer may hold a message unacked before the server redelivers it.
    pub ack_wait: Duration,
    /// A worker's lease: heartbeats older than this have expired.
    pub lease_ttl: Duration,
    /// Test hook: the trainer aborts in this iteration after receiving fragments and before
    /// recording or acking them (a crash at the worst moment).
    pub fault_abort_before_ack: Option<u64>,
}

impl NetOptions {
    pub fn new(nats: &str, store: &str, run: &str) -> Self {
        NetOptions {
            nats: nats.into(),
            store: store.into(),
            run: run.into(),
            max_msgs: 256,
            max_bytes: 64 << 20,
            ack_wait: Duration::from_secs(30),
            lease_ttl: Duration::from_secs(10),
            fault_abort_before_ack: None,
        }
    }
}

/// The names a run uses on the bus.
#[derive(Clone, Debug)]
struct Names {
    stream: String,
    subject: String,
    episodes: String,
    weights: String,
    live: String,
}

impl Names {
    fn new(run: &str) -> Result<Names> {
        if run.is_empty()
            || !run
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            bail!("--run {run:?}: expected a name of letters, digits, `_` and `-`");
        }
        Ok(Names {
            stream: format!("ROCKET_{run}_FRAGS"),
            subject: format!("rocket.{run}.frags"),
            episodes: format!("rocket.{run}.episodes"),
            weights: format!("rocket_{run}_weights"),
            live: format!("rocket_{run}_live"),
        })
    }
}

/// One fragment's index message on the stream.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IndexMsg {
    pub id: String,
    /// The object's path relative to the run's prefix.
    pub object: String,
    pub meta: FragmentMeta,
    pub host: String,
}

/// The KV key `current` of the weights bucket.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct WeightsRecord {
    pub version: u64,
    pub object: String,
    pub bytes: u64,
    pub crc32c: u32,
    pub norm: EwmaNormalizer,
    /// The run is over: workers exit.
    #[serde(default)]
    pub stop: bool,
}

/// A worker's heartbeat (KV `live`, key `w<id>`).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Heartbeat {
    pub worker: u32,
    pub host: String,
    pub pid: u32,
    pub envs: usize,
    /// Env steps and fragments published so far.
    pub steps: u64,
    pub fragments: u64,
    /// Time spent waiting on a full stream (back-pressure), ms.
    pub blocked_ms: u64,
    /// The policy version acting.
    pub version: u64,
    #[serde(default)]
    pub leaving: bool,
}

/// `spec.json` in the store: what a worker needs to act for the run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunSpec {
    pub config: RlConfig,
    pub reference: String,
    pub tasks: String,
    pub lease_ttl_ms: u64,
}

fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "unknown".into())
}

/// The object store and the run's prefix in it.
#[derive(Clone)]
pub struct Store {
    inner: Arc<dyn ObjectStore>,
    prefix: ObjPath,
    url: String,
}

impl Store {
    /// Opens `url` (see [`NetOptions::store`]) with the run's prefix `run/`.
    pub fn open(url: &str, run: &str) -> Result<Store> {
        let parsed = match url::Url::parse(url) {
            Ok(u) if u.scheme().len() > 1 => u,
            _ => {
                // A plain directory path.
                let p = PathBuf::from(url);
                std::fs::create_dir_all(&p)
                    .with_context(|| format!("--store {url}: creating the directory"))?;
                let abs = p
                    .canonicalize()
                    .with_context(|| format!("--store {url}: resolving the directory"))?;
                url::Url::from_directory_path(&abs)
                    .map_err(|_| anyhow::anyhow!("--store {url}: not an absolute directory"))?
            }
        };
        if parsed.scheme() == "file" {
            let p = parsed
                .to_file_path()
                .map_err(|_| anyhow::anyhow!("--store {url}: not a local path"))?;
            std::fs::create_dir_all(&p)
                .with_context(|| format!("--store {url}: creating {}", p.display()))?;
        }
        let (inner, base) = object_store::parse_url(&parsed).with_context(|| {
            format!(
                "--store {url}: expected file:///dir, a directory, or s3://, gs://, az:// (with train's s3/gcs/azure features)"
            )
        })?;
        let prefix = ObjPath::from(
            format!("{}/{run}", base.as_ref().trim_end_matches('/')).trim_start_matches('/'),
        );
        Ok(Store {
            inner: Arc::from(inner),
            prefix,
            url: url.into(),
        })
    }

    fn path(&self, rel: &str) -> ObjPath {
        ObjPath::from(format!("{}/{rel}", self.prefix.as_ref()))
    }

    pub async fn put(&self, rel: &str, bytes: Vec<u8>) -> Result<()> {
        self.inner
            .put(&self.path(rel), PutPayload::from(bytes))
            .await
            .with_context(|| format!("{}: putting {rel}", self.url))?;
        Ok(())
    }

    /// The object's bytes, `None` when it does not exist.
    pub async fn get(&self, rel: &str) -> Result<Option<Bytes>> {
        match self.inner.get(&self.path(rel)).await {
            Ok(r) => Ok(Some(
                r.bytes()
                    .await
                    .with_context(|| format!("{}: reading {rel}", self.url))?,
            )),
            Err(object_store::Error::NotFound { .. }) => Ok(None),
            Err(e) => Err(e).with_context(|| format!("{}: getting {rel}", self.url)),
        }
    }

    pub async fn delete(&self, rel: &str) -> Result<()> {
        match self.inner.delete(&self.path(rel)).await {
            Ok(()) | Err(object_store::Error::NotFound { .. }) => Ok(()),
            Err(e) => Err(e).with_context(|| format!("{}: deleting {rel}", self.url)),
        }
    }

    /// Objects under `rel/`, as (path relative to the run, size).
    pub async fn list(&self, rel: &str) -> Result<Vec<(String, u64)>> {
        let base = self.path(rel);
        let mut out = Vec::new();
        let mut s = self.inner.list(Some(&base));
        let strip = format!("{}/", self.prefix.as_ref());
        while let Some(m) = s.next().await {
            let m = m.with_context(|| format!("{}: listing {rel}", self.url))?;
            let p = m.location.as_ref();
            out.push((p.strip_prefix(&strip).unwrap_or(p).to_string(), m.size));
        }
        out.sort();
        Ok(out)
    }
}

/// The object path of a fragment.
pub fn frag_object(key: &FragmentKey) -> String {
    format!("frags/{}.safetensors", key.id())
}

/// Checks `bytes` against an index entry and parses them.
pub fn check_fragment(meta: &FragmentMeta, bytes: &[u8]) -> Result<Fragment, FragmentError> {
    let id = meta.key.id();
    let bad = |message: String| FragmentError::Invalid {
        id: id.clone(),
        message,
    };
    if bytes.len() as u64 != meta.bytes {
        return Err(bad(format!(
            "{} bytes in the store, {} in the index (truncated?)",
            bytes.len(),
            meta.bytes
        )));
    }
    let crc = checksum(bytes);
    if crc != meta.crc32c {
        return Err(bad(format!(
            "CRC-32C {crc:08x} in the store, {:08x} in the index (corrupt)",
            meta.crc32c
        )));
    }
    let f = Fragment::from_bytes(bytes, Path::new(&frag_object(&meta.key)))?;
    if f.key != meta.key || f.version != meta.version || f.len() != meta.steps {
        return Err(bad(
            "the object's header does not match its index entry".into()
        ));
    }
    Ok(f)
}

/// [`FragmentStore`] over the object store: the trainer's replay reads fragments where the
/// workers put them. Its index holds the entries the trainer accepted ([`ObjFragStore::adopt`]).
pub struct ObjFragStore {
    rt: Arc<tokio::runtime::Runtime>,
    store: Store,
    index: Mutex<BTreeMap<FragmentKey, FragmentMeta>>,
}

impl ObjFragStore {
    pub fn new(rt: Arc<tokio::runtime::Runtime>, store: Store) -> Self {
        ObjFragStore {
            rt,
            store,
            index: Mutex::new(BTreeMap::new()),
        }
    }

    /// Indexes a fragment a worker put.
    pub fn adopt(&self, meta: FragmentMeta) {
        self.index
            .lock()
            .expect("index lock")
            .insert(meta.key, meta);
    }
}

fn store_err(key: &FragmentKey, e: anyhow::Error) -> FragmentError {
    FragmentError::Io {
        path: PathBuf::from(frag_object(key)),
        source: std::io::Error::other(format!("{e:#}")),
    }
}

impl FragmentStore for ObjFragStore {
    fn put(&self, f: &Fragment) -> Result<FragmentMeta, FragmentError> {
        let bytes = f.to_bytes()?;
        let meta = meta_of(f, &bytes);
        self.rt
            .block_on(self.store.put(&frag_object(&f.key), bytes))
            .map_err(|e| store_err(&f.key, e))?;
        self.adopt(meta.clone());
        Ok(meta)
    }

    fn get(&self, key: &FragmentKey) -> Result<Fragment, FragmentError> {
        let meta = self
            .index
            .lock()
            .expect("index lock")
            .get(key)
            .cloned()
            .ok_or_else(|| FragmentError::Missing(key.id()))?;
        let bytes = self
            .rt
            .block_on(self.store.get(&frag_object(key)))
            .map_err(|e| store_err(key, e))?
            .ok_or_else(|| FragmentError::Missing(key.id()))?;
        check_fragment(&meta, &bytes)
    }

    fn remove(&self, key: &FragmentKey) -> Result<(), FragmentError> {
        self.rt
            .block_on(self.store.delete(&frag_object(key)))
            .map_err(|e| store_err(key, e))?;
        self.index.lock().expect("index lock").remove(key);
        Ok(())
    }

    fn list(&self) -> Vec<FragmentMeta> {
        self.index
            .lock()
            .expect("index lock")
            .values()
            .cloned()
            .collect()
    }
}

fn runtime() -> Result<Arc<tokio::runtime::Runtime>> {
    Ok(Arc::new(
        tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .context("starting the tokio runtime")?,
    ))
}

async fn connect(url: &str, name: &str) -> Result<async_nats::Client> {
    async_nats::ConnectOptions::new()
        .name(name)
        .retry_on_initial_connect()
        .max_reconnects(None)
        .connection_timeout(Duration::from_secs(5))
        .event_callback(|ev| async move {
            match ev {
                async_nats::Event::Disconnected => {
                    eprintln!("net: disconnected from NATS, reconnecting")
                }
                async_nats::Event::Connected => eprintln!("net: connected to NATS"),
                _ => {}
            }
        })
        .connect(url)
        .await
        .with_context(|| format!("--nats {url}: connecting"))
}

/// Retries `f` with a capped exponential backoff until it succeeds or `deadline` passes.
async fn retry<T, F, Fut>(what: &str, deadline: Duration, mut f: F) -> Result<T>
where
    F: FnMut() -> Fut,
    Fut: std::future::Future<Output = Result<T>>,
{
    let t0 = Instant::now();
    let mut wait = Duration::from_millis(50);
    let mut warned = false;
    loop {
        match f().await {
            Ok(v) => return Ok(v),
            Err(e) => {
                if t0.elapsed() > deadline {
                    return Err(e).with_context(|| format!("{what}: gave up after {deadline:?}"));
                }
                if !warned && t0.elapsed() > Duration::from_secs(2) {
                    eprintln!("net: {what} failing ({e:#}), retrying");
                    warned = true;
                }
                tokio::time::sleep(wait).await;
                wait = (wait * 2).min(Duration::from_secs(1));
            }
        }
    }
}

/// How long a step that needs the server keeps retrying through an outage.
const OUTAGE: Duration = Duration::from_secs(120);

/// What `RUN/net_state.json` holds: the replay and the ledger of consumed fragments, written
/// before every ack and before every update.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct NetState {
    pub replay: Option<Replay>,
    /// Every fragment id ever accepted, with the times it was trained on.
    pub consumed: BTreeMap<String, u32>,
    pub counts: NetCounts,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NetCounts {
    /// Index messages accepted into the replay.
    pub received: u64,
    /// Redeliveries of fragments already consumed (acked and skipped).
    pub duplicates: u64,
    /// Messages delivered more than once by the server.
    pub redelivered: u64,
    /// Fragments whose object was missing, truncated or corrupt (skipped).
    pub corrupt: u64,
    /// Worker leases that expired.
    pub lost_workers: u64,
    /// Bytes of the accepted fragments' index messages (what the bus carried) and of their
    /// objects (what the store carried).
    #[serde(default)]
    pub index_bytes: u64,
    #[serde(default)]
    pub store_bytes: u64,
    /// Worker processes seen joining (a restarted worker joins anew).
    #[serde(default)]
    pub joined_workers: u64,
}

impl NetState {
    pub fn load(path: &Path) -> Result<Option<NetState>> {
        match std::fs::read_to_string(path) {
            Ok(t) => {
                Ok(Some(serde_json::from_str(&t).with_context(|| {
                    format!("{}: not a net state", path.display())
                })?))
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(e).with_context(|| format!("reading {}", path.display())),
        }
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        write_atomic(path, &serde_json::to_vec(self)?)
    }

    /// Writes the ledger with `replay` and `counts` (the replay is not kept in memory here).
    pub fn save_with(&mut self, replay: &Replay, counts: NetCounts, path: &Path) -> Result<()> {
        self.replay = Some(replay.clone());
        self.counts = counts;
        let r = self.save(path);
        self.replay = None;
        r
    }
}

struct LiveEntry {
    seen: Instant,
    hb: Heartbeat,
}

/// What one [`NetTrainer::receive`] brought.
#[derive(Default)]
pub struct Received {
    pub fresh: Vec<FragmentMeta>,
    pub episodes: Vec<EpisodeEnd>,
}

/// The trainer's end of the bus.
pub struct NetTrainer {
    rt: Arc<tokio::runtime::Runtime>,
    opts: NetOptions,
    names: Names,
    store: Store,
    consumer: consumer::PullConsumer,
    weights: kv::Store,
    live: Arc<Mutex<BTreeMap<String, LiveEntry>>>,
    episodes: Arc<Mutex<Vec<EpisodeEnd>>>,
    joined: Arc<std::sync::atomic::AtomicU64>,
    /// `joined_workers` before this process started.
    joined_base: u64,
    /// Received messages not yet acked.
    pending: Vec<jetstream::Message>,
    pub counts: NetCounts,
}

impl NetTrainer {
    /// Connects, creates (or binds to) the run's stream, consumer and buckets, and puts the
    /// run's inputs in the store.
    pub fn connect(
        opts: &NetOptions,
        config: &RlConfig,
        tasks: &Path,
        reference: &Path,
        counts: NetCounts,
    ) -> Result<(NetTrainer, ObjFragStore)> {
        let names = Names::new(&opts.run)?;
        let rt = runtime()?;
        let store = Store::open(&opts.store, &opts.run)?;
        let (consumer, weights, live_kv, client) = rt.block_on(async {
            let client = connect(&opts.nats, "rocket-trainer").await?;
            let js = jetstream::new(client.clone());
            let cfg = stream::Config {
                name: names.stream.clone(),
                subjects: vec![names.subject.clone()],
                retention: stream::RetentionPolicy::WorkQueue,
                discard: stream::DiscardPolicy::New,
                max_messages: opts.max_msgs,
                max_bytes: opts.max_bytes,
                storage: stream::StorageType::File,
                duplicate_window: Duration::from_secs(120),
                ..Default::default()
            };
            let st = match js.get_stream(&names.stream).await {
                Ok(s) => s,
                Err(_) => js
                    .create_stream(cfg)
                    .await
                    .with_context(|| format!("creating the stream {}", names.stream))?,
            };
            let consumer: consumer::PullConsumer = st
                .get_or_create_consumer(
                    "trainer",
                    consumer::pull::Config {
                        durable_name: Some("trainer".into()),
                        ack_policy: consumer::AckPolicy::Explicit,
                        ack_wait: opts.ack_wait,
                        max_ack_pending: 4 * opts.max_msgs.max(1),
                        ..Default::default()
                    },
                )
                .await
                .context("creating the trainer's consumer")?;
            let weights = kv_bucket(&js, &names.weights, Duration::ZERO)
                .await
                .context("creating the weights bucket")?;
            let live = kv_bucket(&js, &names.live, opts.lease_ttl)
                .await
                .context("creating the liveness bucket")?;
            anyhow::Ok((consumer, weights, live, client))
        })?;
        // The run's inputs for the workers.
        let spec = RunSpec {
            config: config.clone(),
            reference: "reference.safetensors".into(),
            tasks: "tasks/tasks.jsonl".into(),
            lease_ttl_ms: opts.lease_ttl.as_millis() as u64,
        };
        let read = |p: &Path| std::fs::read(p).with_context(|| format!("reading {}", p.display()));
        let tasks_file = tasks.join(rocket_tasks::store::TASKS_FILE);
        let (ref_bytes, task_bytes) = (read(reference)?, read(&tasks_file)?);
        rt.block_on(async {
            store.put(&spec.reference, ref_bytes).await?;
            store.put(&spec.tasks, task_bytes).await?;
            store
                .put("spec.json", serde_json::to_vec_pretty(&spec)?)
                .await
        })?;
        let live = Arc::new(Mutex::new(BTreeMap::new()));
        let episodes = Arc::new(Mutex::new(Vec::new()));
        let joined = Arc::new(std::sync::atomic::AtomicU64::new(0));
        rt.spawn(watch_live(live_kv, live.clone(), joined.clone()));
        rt.spawn(collect_episodes(
            client,
            names.episodes.clone(),
            episodes.clone(),
        ));
        let frag_store = ObjFragStore::new(rt.clone(), store.clone());
        Ok((
            NetTrainer {
                rt,
                opts: opts.clone(),
                names,
                store,
                consumer,
                weights,
                live,
                episodes,
                joined,
                joined_base: counts.joined_workers,
                pending: Vec::new(),
                counts,
            },
            frag_store,
        ))
    }

    /// Pulls up to `max` index messages (waiting at most `wait` for the first), checks each
    /// fragment's object and returns the fresh ones; they stay unacked until
    /// [`NetTrainer::ack`]. Ids in `consumed` are redeliveries: acked and skipped.
    pub fn receive(
        &mut self,
        max: usize,
        wait: Duration,
        consumed: &BTreeMap<String, u32>,
        frag_store: &ObjFragStore,
    ) -> Result<Received> {
        let msgs: Vec<jetstream::Message> = self.rt.block_on(async {
            let fetched = self
                .consumer
                .fetch()
                .max_messages(max.max(1))
                .expires(wait)
                .messages()
                .await;
            let mut out = Vec::new();
            match fetched {
                Ok(mut s) => {
                    while let Some(m) = s.next().await {
                        match m {
                            Ok(m) => out.push(m),
                            Err(e) => {
                                eprintln!("net: fetch: {e}");
                                break;
                            }
                        }
                    }
                }
                Err(e) => {
                    eprintln!("net: fetch failed ({e}); the server may be restarting");
                    tokio::time::sleep(Duration::from_millis(500)).await;
                }
            }
            out
        });
        let mut got = Received::default();
        let mut seen_now = BTreeSet::new();
        for m in msgs {
            if m.info().map(|i| i.delivered > 1).unwrap_or(false) {
                self.counts.redelivered += 1;
            }
            let idx: IndexMsg = match serde_json::from_slice(&m.payload) {
                Ok(i) => i,
                Err(e) => {
                    eprintln!("net: an index message that does not parse ({e}); dropped");
                    self.counts.corrupt += 1;
                    self.term(m);
                    continue;
                }
            };
            if consumed.contains_key(&idx.id) || !seen_now.insert(idx.id.clone()) {
                self.counts.duplicates += 1;
                self.pending.push(m);
                continue;
            }
            let bytes = self.rt.block_on(retry("reading a fragment", OUTAGE, || {
                self.store.get(&idx.object)
            }))?;
            let checked = match bytes {
                None => Err(FragmentError::Missing(idx.id.clone())),
                Some(b) => check_fragment(&idx.meta, &b).map(|_| ()),
            };
            if let Err(e) = checked {
                eprintln!("net: fragment {} skipped: {e}", idx.id);
                self.counts.corrupt += 1;
                let _ = self.rt.block_on(self.store.delete(&idx.object));
                self.term(m);
                continue;
            }
            frag_store.adopt(idx.meta.clone());
            self.counts.received += 1;
            self.counts.index_bytes += m.payload.len() as u64;
            self.counts.store_bytes += idx.meta.bytes;
            got.fresh.push(idx.meta);
            self.pending.push(m);
        }
        got.episodes = std::mem::take(&mut *self.episodes.lock().expect("episodes lock"));
        Ok(got)
    }

    fn term(&self, m: jetstream::Message) {
        let _ = self
            .rt
            .block_on(async { m.ack_with(jetstream::AckKind::Term).await });
    }

    /// Acks every received message (call after `net_state.json` holds them). An ack that
    /// cannot reach the server is given up on: the message comes back and the ledger skips it.
    pub fn ack(&mut self) -> Result<()> {
        let pending = std::mem::take(&mut self.pending);
        self.rt.block_on(async {
            for m in pending {
                if let Err(e) = m.double_ack().await {
                    eprintln!("net: ack failed ({e}); the message will be redelivered and skipped");
                }
            }
        });
        Ok(())
    }

    /// Puts the weights object, then points the KV key `current` at it; old versions go.
    pub fn publish_weights(
        &mut self,
        vs: &nn::VarStore,
        version: u64,
        norm: &EwmaNormalizer,
        stop: bool,
    ) -> Result<()> {
        let tmp = std::env::temp_dir().join(format!(
            "rocket-weights-{}-{version}.safetensors",
            std::process::id()
        ));
        checkpoint::save(vs, &tmp)?;
        let bytes = std::fs::read(&tmp).with_context(|| format!("reading {}", tmp.display()))?;
        let _ = std::fs::remove_file(&tmp);
        let rec = WeightsRecord {
            version,
            object: format!("weights/v{version:010}.safetensors"),
            bytes: bytes.len() as u64,
            crc32c: checksum(&bytes),
            norm: norm.clone(),
            stop,
        };
        let store = self.store.clone();
        let weights = self.weights.clone();
        self.rt.block_on(async {
            let b = bytes.clone();
            retry("putting the weights", OUTAGE, || {
                store.put(&rec.object, b.clone())
            })
            .await?;
            let payload = serde_json::to_vec(&rec)?;
            retry("publishing the weights version", OUTAGE, || async {
                weights
                    .put("current", payload.clone().into())
                    .await
                    .map(|_| ())
                    .map_err(anyhow::Error::from)
            })
            .await?;
            // Keep the last few versions for workers still downloading.
            for (p, _) in store.list("weights").await.unwrap_or_default() {
                let v: Option<u64> = p
                    .strip_prefix("weights/v")
                    .and_then(|s| s.strip_suffix(".safetensors"))
                    .and_then(|s| s.parse().ok());
                if v.is_some_and(|v| v + 3 < version) {
                    let _ = store.delete(&p).await;
                }
            }
            anyhow::Ok(())
        })
    }

    /// Live workers now; logs and counts the leases that expired since the last call.
    pub fn liveness(&mut self) -> usize {
        let ttl = self.opts.lease_ttl;
        let mut live = self.live.lock().expect("live lock");
        let expired: Vec<String> = live
            .iter()
            .filter(|(_, e)| e.seen.elapsed() > ttl && !e.hb.leaving)
            .map(|(k, _)| k.clone())
            .collect();
        for k in expired {
            let e = live.remove(&k).expect("present");
            eprintln!(
                "trainer: worker {k} (host {}, pid {}) lease expired: no heartbeat for {:.1} s",
                e.hb.host,
                e.hb.pid,
                e.seen.elapsed().as_secs_f64()
            );
            self.counts.lost_workers += 1;
        }
        live.retain(|_, e| !(e.hb.leaving && e.seen.elapsed() > ttl));
        self.counts.joined_workers =
            self.joined_base + self.joined.load(std::sync::atomic::Ordering::Relaxed);
        live.values().filter(|e| !e.hb.leaving).count()
    }

    pub fn stream_name(&self) -> &str {
        &self.names.stream
    }
}

/// Binds to a KV bucket, creating it first if needed. The bucket's stream is created
/// directly with the KV conventions (ADR-8: `KV_<bucket>`, subjects `$KV.<bucket>.>`, one
/// value per key, rollups, direct gets), which every JetStream server since 2.9 accepts;
/// async-nats's own `create_key_value` expects a newer server's reply.
async fn kv_bucket(js: &jetstream::Context, bucket: &str, max_age: Duration) -> Result<kv::Store> {
    if let Ok(k) = js.get_key_value(bucket).await {
        return Ok(k);
    }
    let two_min = Duration::from_secs(120);
    let cfg = stream::Config {
        name: format!("KV_{bucket}"),
        subjects: vec![format!("$KV.{bucket}.>")],
        max_messages_per_subject: 1,
        max_age,
        duplicate_window: if max_age.is_zero() {
            two_min
        } else {
            max_age.min(two_min)
        },
        storage: stream::StorageType::File,
        allow_rollup: true,
        deny_delete: true,
        allow_direct: true,
        discard: stream::DiscardPolicy::New,
        num_replicas: 1,
        ..Default::default()
    };
    if let Err(e) = js.create_stream(cfg).await {
        // Another process may have created it meanwhile.
        if js.get_key_value(bucket).await.is_err() {
            return Err(anyhow::anyhow!("creating the stream KV_{bucket}: {e}"));
        }
    }
    js.get_key_value(bucket)
        .await
        .map_err(|e| anyhow::anyhow!("binding to the bucket {bucket}: {e}"))
}

/// Keeps `live` up to date from the liveness bucket, re-watching after an outage.
async fn watch_live(
    kv: kv::Store,
    live: Arc<Mutex<BTreeMap<String, LiveEntry>>>,
    joined: Arc<std::sync::atomic::AtomicU64>,
) {
    loop {
        if let Ok(mut w) = kv.watch_all().await {
            while let Some(e) = w.next().await {
                let Ok(e) = e else { break };
                match e.operation {
                    kv::Operation::Put => {
                        let Ok(hb) = serde_json::from_slice::<Heartbeat>(&e.value) else {
                            continue;
                        };
                        let mut l = live.lock().expect("live lock");
                        if !l.contains_key(&e.key) && !hb.leaving {
                            joined.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                            eprintln!(
                                "trainer: worker {} joined (host {}, pid {}, {} envs)",
                                e.key, hb.host, hb.pid, hb.envs
                            );
                        }
                        if hb.leaving && l.get(&e.key).is_some_and(|x| !x.hb.leaving) {
                            eprintln!("trainer: worker {} left", e.key);
                        }
                        l.insert(
                            e.key.clone(),
                            LiveEntry {
                                seen: Instant::now(),
                                hb,
                            },
                        );
                    }
                    kv::Operation::Delete | kv::Operation::Purge => {
                        live.lock().expect("live lock").remove(&e.key);
                    }
                }
            }
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
    }
}

async fn collect_episodes(
    client: async_nats::Client,
    subject: String,
    out: Arc<Mutex<Vec<EpisodeEnd>>>,
) {
    let Ok(mut sub) = client.subscribe(subject).await else {
        eprintln!("net: cannot subscribe to the episode reports");
        return;
    };
    while let Some(m) = sub.next().await {
        if let Ok(e) = serde_json::from_slice::<EpisodeEnd>(&m.payload) {
            out.lock().expect("episodes lock").push(e);
        }
    }
}

/// What `rocket-train worker` is told.
pub struct WorkerArgs {
    pub net: NetOptions,
    pub envs: Option<usize>,
    pub device: tch::Device,
    pub seed: u64,
    /// Appends the id of every fragment the server acknowledged (for audits and tests).
    pub ledger: Option<PathBuf>,
    /// Test hook: corrupt every K-th fragment object after putting it.
    pub corrupt_every: Option<u64>,
}

/// `rocket-train worker`: acts for the run until the trainer says stop.
pub fn worker_main(a: &WorkerArgs) -> Result<()> {
    let names = Names::new(&a.net.run)?;
    let rt = runtime()?;
    let store = Store::open(&a.net.store, &a.net.run)?;
    let client = rt.block_on(connect(&a.net.nats, "rocket-worker"))?;
    let js = {
        let _in_runtime = rt.enter(); // the context spawns its acker task
        jetstream::new(client.clone())
    };
    // The run's inputs (the trainer puts them before anything else).
    let spec: RunSpec = rt.block_on(async {
        let t0 = Instant::now();
        let mut told = false;
        loop {
            if let Some(b) = store.get("spec.json").await? {
                return serde_json::from_slice(&b)
                    .context("spec.json in the store: not a run spec");
            }
            if !told && t0.elapsed() > Duration::from_secs(2) {
                eprintln!(
                    "worker: waiting for the trainer of run {} (spec.json)",
                    a.net.run
                );
                told = true;
            }
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
    })?;
    let pid = std::process::id();
    let local = std::env::temp_dir().join(format!("rocket-worker-{}-{pid}", a.net.run));
    std::fs::create_dir_all(&local).with_context(|| format!("creating {}", local.display()))?;
    let _cleanup = RemoveOnDrop(local.clone());
    let fetch = |rel: &str, to: &Path| -> Result<()> {
        let b = rt
            .block_on(store.get(rel))?
            .with_context(|| format!("{rel} is not in the store"))?;
        std::fs::write(to, &b).with_context(|| format!("writing {}", to.display()))
    };
    let tasks_dir = local.join("tasks");
    std::fs::create_dir_all(&tasks_dir)?;
    fetch(
        &spec.tasks,
        &tasks_dir.join(rocket_tasks::store::TASKS_FILE),
    )?;
    fetch(&spec.reference, &local.join("reference.safetensors"))?;
    let c = &spec.config;
    let envs = a.envs.unwrap_or(c.envs);
    let mcfg = ModelConfig::preset_or_file(&c.model)?;
    let tstore = rocket_tasks::TaskStore::open(&tasks_dir)?;
    let mut sampler = TaskSampler::new(
        &tstore.tasks,
        &c.family_mix()?,
        &c.difficulty_mix()?,
        a.seed,
    )?;
    let device = a.device;
    let load_bytes = |vs: &mut nn::VarStore, bytes: &[u8]| -> Result<()> {
        let p = local.join("weights.safetensors");
        std::fs::write(&p, bytes)?;
        checkpoint::load_into(vs, &checkpoint::StateDict::read(&p)?)?;
        Ok(())
    };
    let mut ref_vs = nn::VarStore::new(device);
    let reference = Rocket2::new(&ref_vs, &mcfg);
    checkpoint::load_into(
        &mut ref_vs,
        &checkpoint::StateDict::read(local.join("reference.safetensors"))?,
    )?;
    let mut vs = nn::VarStore::new(device);
    let model = Rocket2::new(&vs, &mcfg);
    let (weights, live) = rt.block_on(async {
        let w = retry("opening the weights bucket", OUTAGE, || async {
            js.get_key_value(&names.weights)
                .await
                .map_err(anyhow::Error::from)
        })
        .await?;
        let l = retry("opening the liveness bucket", OUTAGE, || async {
            js.get_key_value(&names.live)
                .await
                .map_err(anyhow::Error::from)
        })
        .await?;
        anyhow::Ok((w, l))
    })?;
    let latest: Arc<Mutex<Option<WeightsRecord>>> = Arc::new(Mutex::new(None));
    rt.spawn(watch_weights(weights.clone(), latest.clone()));
    // The first weights.
    let t0 = Instant::now();
    let mut current = loop {
        if let Some(r) = latest.lock().expect("lock").clone() {
            break r;
        }
        if t0.elapsed() > OUTAGE {
            bail!("no weights published for run {} in {OUTAGE:?}", a.net.run);
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let get_weights = |rec: &WeightsRecord| -> Result<Option<Vec<u8>>> {
        let b = rt.block_on(retry("reading the weights", OUTAGE, || {
            store.get(&rec.object)
        }))?;
        Ok(b.and_then(|b| {
            (b.len() as u64 == rec.bytes && checksum(&b) == rec.crc32c).then(|| b.to_vec())
        }))
    };
    match get_weights(&current)? {
        Some(b) => load_bytes(&mut vs, &b)?,
        None => bail!("weights {} missing or corrupt in the store", current.object),
    }
    // A fresh id per process start: fragment keys never collide with a dead worker's.
    let mut idrng = rocket_rng::Xoshiro256StarStar::new(
        a.seed
            ^ u64::from(pid) << 32
            ^ std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_nanos() as u64)
                .unwrap_or(0),
    );
    let id = idrng.next_u64() as u32;
    let key = format!("w{id}");
    let hb = Arc::new(Mutex::new(Heartbeat {
        worker: id,
        host: host(),
        pid,
        envs,
        ..Default::default()
    }));
    let period = Duration::from_millis((spec.lease_ttl_ms / 3).max(100));
    {
        let (live, hb, key) = (live.clone(), hb.clone(), key.clone());
        rt.spawn(async move {
            loop {
                let v = serde_json::to_vec(&*hb.lock().expect("hb lock")).unwrap_or_default();
                let _ = live.put(&key, v.into()).await;
                tokio::time::sleep(period).await;
            }
        });
    }
    eprintln!(
        "worker {key}: acting for run {} with {envs} envs",
        a.net.run
    );
    let mut roll = Rollout::new(
        RolloutConfig {
            worker: id,
            envs,
            fragment_len: c.fragment_len,
            seed: a.seed ^ 0x9E37_79B9_7F4A_7C15 ^ u64::from(id),
            deadline: c.batch_deadline_ms.map(Duration::from_millis),
            progress_reward: c.reward.progress,
        },
        &mcfg,
        device,
    )?;
    let mut ledger = match &a.ledger {
        Some(p) => Some(
            std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(p)
                .with_context(|| format!("opening {}", p.display()))?,
        ),
        None => None,
    };
    let mut published = 0u64;
    let hostname = host();
    'run: loop {
        let rec = latest.lock().expect("lock").clone();
        if let Some(rec) = rec {
            if rec.stop {
                break 'run;
            }
            if rec.version != current.version {
                if let Some(b) = get_weights(&rec)? {
                    load_bytes(&mut vs, &b)?;
                    current = rec;
                }
            }
        }
        let TickOut {
            fragments,
            episodes,
            steps,
            ..
        } = roll.tick(
            &model,
            Some(&reference),
            current.version,
            &mut sampler,
            &current.norm,
        )?;
        for e in &episodes {
            let _ =
                rt.block_on(client.publish(names.episodes.clone(), serde_json::to_vec(e)?.into()));
        }
        for f in fragments {
            let bytes = f.to_bytes()?;
            let meta = meta_of(&f, &bytes);
            let idx = IndexMsg {
                id: f.key.id(),
                object: frag_object(&f.key),
                meta,
                host: hostname.clone(),
            };
            let corrupt = a
                .corrupt_every
                .is_some_and(|k| k > 0 && (published + 1) % k == 0);
            rt.block_on(retry("putting a fragment", OUTAGE, || {
                store.put(&idx.object, bytes.clone())
            }))?;
            if corrupt {
                // The test hook: the object loses its tail after its checksum was taken.
                let cut = bytes[..bytes.len() / 2].to_vec();
                rt.block_on(store.put(&idx.object, cut))?;
            }
            let payload = serde_json::to_vec(&idx)?;
            let t_block = Instant::now();
            let blocked_before = hb.lock().expect("hb lock").blocked_ms;
            let mut wait = Duration::from_millis(20);
            loop {
                let r = rt.block_on(async {
                    let ack = js
                        .send_publish(
                            names.subject.clone(),
                            jetstream::message::PublishMessage::build()
                                .payload(payload.clone().into())
                                .message_id(idx.id.clone()),
                        )
                        .await?;
                    anyhow::Ok(ack.await?)
                });
                match r {
                    Ok(_) => break,
                    Err(e) => {
                        // A full stream (the trainer lags) or an outage: wait and retry.
                        if latest
                            .lock()
                            .expect("lock")
                            .as_ref()
                            .is_some_and(|r| r.stop)
                        {
                            break 'run;
                        }
                        if t_block.elapsed() > Duration::from_secs(5)
                            && wait == Duration::from_secs(1)
                        {
                            eprintln!("worker {key}: publish refused ({e:#}); waiting");
                        }
                        std::thread::sleep(wait);
                        wait = (wait * 2).min(Duration::from_secs(1));
                        hb.lock().expect("hb lock").blocked_ms =
                            blocked_before + t_block.elapsed().as_millis() as u64;
                    }
                }
            }
            published += 1;
            if let Some(l) = ledger.as_mut() {
                use std::io::Write;
                let mark = if corrupt { "\tcorrupt" } else { "" };
                writeln!(l, "{}{mark}", idx.id)?;
                l.flush()?;
            }
            hb.lock().expect("hb lock").fragments = published;
        }
        let mut h = hb.lock().expect("hb lock");
        h.steps += steps as u64;
        h.version = current.version;
    }
    eprintln!("worker {key}: the run is over after {published} fragments");
    let leave = {
        let mut h = hb.lock().expect("hb lock");
        h.leaving = true;
        serde_json::to_vec(&*h)?
    };
    let _ = rt.block_on(live.put(&key, leave.into()));
    Ok(())
}

struct RemoveOnDrop(PathBuf);

impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

async fn watch_weights(kv: kv::Store, latest: Arc<Mutex<Option<WeightsRecord>>>) {
    loop {
        if let Ok(mut w) = kv.watch_with_history("current").await {
            while let Some(e) = w.next().await {
                let Ok(e) = e else { break };
                if e.operation == kv::Operation::Put {
                    if let Ok(r) = serde_json::from_slice::<WeightsRecord>(&e.value) {
                        *latest.lock().expect("lock") = Some(r);
                    }
                }
            }
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
    }
}

/// `rocket-train net-status`: the stream, the consumer and the live workers, as JSON.
pub fn status(nats: &str, run: &str) -> Result<serde_json::Value> {
    let names = Names::new(run)?;
    let rt = runtime()?;
    rt.block_on(async {
        let client = async_nats::ConnectOptions::new()
            .connection_timeout(Duration::from_secs(5))
            .connect(nats)
            .await
            .with_context(|| format!("--nats {nats}: connecting"))?;
        let js = jetstream::new(client);
        let mut st = js.get_stream(&names.stream).await.with_context(|| {
            format!(
                "no stream {} (has a trainer of run {run} started?)",
                names.stream
            )
        })?;
        let info = st.info().await?.clone();
        let mut c: consumer::PullConsumer = st
            .get_consumer("trainer")
            .await
            .map_err(|e| anyhow::anyhow!("the trainer's consumer: {e}"))?;
        let ci = c.info().await?.clone();
        let live = js.get_key_value(&names.live).await?;
        let mut workers = Vec::new();
        let mut keys = live.keys().await?;
        while let Some(k) = keys.next().await {
            let k = k?;
            if let Some(v) = live.get(&k).await? {
                if let Ok(hb) = serde_json::from_slice::<Heartbeat>(&v) {
                    workers.push(serde_json::to_value(hb)?);
                }
            }
        }
        Ok(serde_json::json!({
            "stream": names.stream,
            "messages": info.state.messages,
            "bytes": info.state.bytes,
            "last_seq": info.state.last_sequence,
            "ack_pending": ci.num_ack_pending,
            "pending": ci.num_pending,
            "redelivered": ci.num_redelivered,
            "workers": workers,
        }))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::fragment::tests::random_fragment;
    use rocket_rng::Xoshiro256StarStar;

    #[test]
    fn run_names_are_checked() {
        assert!(Names::new("exp-1_a").is_ok());
        for bad in ["", "a.b", "a b", "a*", "a>"] {
            let e = Names::new(bad).unwrap_err().to_string();
            assert!(e.contains("--run"), "{e}");
        }
    }

    #[test]
    fn the_object_store_detects_truncated_and_corrupt_fragments() {
        let tmp = tempfile::tempdir().unwrap();
        let rt = runtime().unwrap();
        let store = Store::open(tmp.path().to_str().unwrap(), "r1").unwrap();
        let fs = ObjFragStore::new(rt.clone(), store.clone());
        let key = FragmentKey {
            worker: 1,
            env: 2,
            seq: 3,
        };
        let f = random_fragment(key, 2, 8, &mut Xoshiro256StarStar::new(1));
        let meta = fs.put(&f).unwrap();
        assert_eq!(fs.get(&key).unwrap(), f);
        assert!(tmp
            .path()
            .join("r1/frags")
            .join(format!("{}.safetensors", key.id()))
            .exists());
        let bytes = f.to_bytes().unwrap();
        // Truncated.
        rt.block_on(store.put(&frag_object(&key), bytes[..bytes.len() - 10].to_vec()))
            .unwrap();
        let e = fs.get(&key).unwrap_err().to_string();
        assert!(e.contains("truncated"), "{e}");
        // Same length, one byte flipped.
        let mut flipped = bytes.clone();
        let n = flipped.len();
        flipped[n / 2] ^= 0x40;
        rt.block_on(store.put(&frag_object(&key), flipped)).unwrap();
        let e = fs.get(&key).unwrap_err().to_string();
        assert!(e.contains("corrupt"), "{e}");
        assert_eq!(fs.list(), vec![meta]);
        fs.remove(&key).unwrap();
        assert!(fs.list().is_empty());
        assert!(matches!(fs.get(&key), Err(FragmentError::Missing(_))));
        assert!(rt.block_on(store.list("frags")).unwrap().is_empty());
    }

    #[test]
    fn bad_store_urls_are_named() {
        let e = Store::open("nosuch://x/y", "r").err().unwrap().to_string();
        assert!(e.contains("--store nosuch://x/y"), "{e}");
    }
}
