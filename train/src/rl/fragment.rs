//! Fragments: fixed-length contiguous pieces of one env's experience (ROCKET-3's unit of
//! rollout storage), and the store they are written to.
//!
//! A fragment holds, per step, the frame the policy saw (u8, training resolution), the
//! action classes it took, the reward, the episode flags, the task and interaction ids, the
//! behaviour log-probabilities of both heads and the behaviour value. Once per fragment it
//! holds **the policy memory at its first step** (every block's K/V cache and validity) and
//! the value of the observation after its last step. The trainer replays the fragment from
//! that memory with tBPTT, so nothing per step is needed to rebuild the recurrent state.
//!
//! Behaviour log-probabilities are stored (two floats per step) rather than recomputed
//! before GAE as MineStudio does: the importance ratio is then taken against the policy
//! that actually acted, whatever the policy lag.
//!
//! # The directory store
//! `DIR/frags/<id>.safetensors`, each written to `DIR/tmp/` and renamed, so a fragment
//! that exists is whole; `DIR/index.json` lists every fragment with its CRC-32C, byte size,
//! env, sequence number and policy version (also written then renamed). A read checks the
//! size and checksum against the index. [`FragmentStore`] is the trait the networked store
//! of the scale-out issue implements too.

use rocket_tasks::demo::{bytes_of, pod};
use safetensors::tensor::{Dtype, TensorView};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Step flags: the first step of an episode.
pub const FIRST: u8 = 1;
/// The episode terminated after this step's action (success or death).
pub const DONE: u8 = 2;
/// The episode hit its time limit after this step's action.
pub const TRUNCATED: u8 = 4;

/// One block's memory at the fragment's first step: K and V (M, H) f32 and validity (M).
#[derive(Clone, Debug, PartialEq)]
pub struct BlockMemory {
    pub k: Vec<f32>,
    pub v: Vec<f32>,
    pub valid: Vec<u8>,
}

/// Which env a fragment came from and where in its stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct FragmentKey {
    pub worker: u32,
    pub env: u32,
    /// The fragment's index in its env's stream: consecutive fragments of one env chain.
    pub seq: u64,
}

impl FragmentKey {
    /// The file stem: `w<worker>-e<env>-<seq>`.
    pub fn id(&self) -> String {
        format!("w{}-e{}-{:010}", self.worker, self.env, self.seq)
    }
}

/// A fragment of `len` steps at `size`×`size`.
#[derive(Clone, Debug, PartialEq)]
pub struct Fragment {
    pub key: FragmentKey,
    /// The policy version that acted (the trainer's iteration when the worker took weights).
    pub version: u64,
    pub size: usize,
    /// (T, S, S, 3).
    pub frames: Vec<u8>,
    pub buttons: Vec<i64>,
    pub camera: Vec<i64>,
    pub reward: Vec<f32>,
    /// [`FIRST`] | [`DONE`] | [`TRUNCATED`] per step.
    pub flags: Vec<u8>,
    pub task_id: Vec<i64>,
    pub obj_id: Vec<i64>,
    /// Behaviour log-probabilities (buttons, camera) per step, (T, 2).
    pub logp: Vec<f32>,
    /// Behaviour value (denormalised) per step.
    pub value: Vec<f32>,
    /// The value of the episode's final observation, on truncated steps (else 0).
    pub trunc_value: Vec<f32>,
    /// The value of the observation after the last step (the chain's bootstrap).
    pub next_value: f32,
    /// The action classes (buttons, camera) taken just before the first step, when that
    /// step continues an episode (the previous-action input of the first step).
    pub prev_action: Option<[i64; 2]>,
    /// The memory at the first step, one entry per block, and its (M, H).
    pub memory: Vec<BlockMemory>,
    /// The frozen reference policy's memory at the first step (the worker runs it alongside,
    /// so the KL term sees π_ref with its true memory); empty without a reference.
    pub ref_memory: Vec<BlockMemory>,
    pub mem_shape: (usize, usize),
}

/// What the index knows of a stored fragment.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FragmentMeta {
    pub key: FragmentKey,
    pub version: u64,
    pub steps: usize,
    pub bytes: u64,
    pub crc32c: u32,
}

#[derive(Debug, thiserror::Error)]
pub enum FragmentError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Format { path: PathBuf, message: String },
    #[error("fragment {0} is not in the store")]
    Missing(String),
    #[error("fragment {id}: {message}")]
    Invalid { id: String, message: String },
}

/// The metadata key of a fragment file's header.
pub const FORMAT: &str = "rocket-fragment-v1";

#[derive(Serialize, Deserialize)]
struct Header {
    key: FragmentKey,
    version: u64,
    next_value: f32,
    prev_action: Option<[i64; 2]>,
    blocks: usize,
    ref_blocks: usize,
}

const CASTAGNOLI: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISCSI);

/// The CRC-32C (Castagnoli) the stores and the index messages carry.
pub fn checksum(bytes: &[u8]) -> u32 {
    CASTAGNOLI.checksum(bytes)
}

impl Fragment {
    pub fn len(&self) -> usize {
        self.buttons.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Checks that every per-step field has `len` entries and the memory its shape.
    pub fn validate(&self) -> Result<(), FragmentError> {
        let t = self.len();
        let s = self.size;
        let bad = |message: String| FragmentError::Invalid {
            id: self.key.id(),
            message,
        };
        let per_step: [(&str, usize, usize); 9] = [
            ("frames", self.frames.len(), t * s * s * 3),
            ("camera", self.camera.len(), t),
            ("reward", self.reward.len(), t),
            ("flags", self.flags.len(), t),
            ("task_id", self.task_id.len(), t),
            ("obj_id", self.obj_id.len(), t),
            ("logp", self.logp.len(), 2 * t),
            ("value", self.value.len(), t),
            ("trunc_value", self.trunc_value.len(), t),
        ];
        for (name, have, want) in per_step {
            if have != want {
                return Err(bad(format!(
                    "`{name}` has {have} values, expected {want} for {t} steps"
                )));
            }
        }
        let (m, h) = self.mem_shape;
        for (what, mem) in [("memory", &self.memory), ("ref_memory", &self.ref_memory)] {
            for (i, b) in mem.iter().enumerate() {
                if b.k.len() != m * h || b.v.len() != m * h || b.valid.len() != m {
                    return Err(bad(format!(
                        "{what} block {i}: expected K, V of {m}×{h} and {m} valid flags"
                    )));
                }
            }
        }
        if !self.ref_memory.is_empty() && self.ref_memory.len() != self.memory.len() {
            return Err(bad(format!(
                "{} reference memory blocks for {} policy blocks",
                self.ref_memory.len(),
                self.memory.len()
            )));
        }
        Ok(())
    }

    /// The fragment as a safetensors file (its metadata in the header).
    pub fn to_bytes(&self) -> Result<Vec<u8>, FragmentError> {
        self.validate()?;
        let (t, s) = (self.len(), self.size);
        let (m, h) = self.mem_shape;
        let mut tensors: Vec<(String, Dtype, Vec<usize>, &[u8])> = vec![
            ("frames".into(), Dtype::U8, vec![t, s, s, 3], &self.frames),
            (
                "buttons".into(),
                Dtype::I64,
                vec![t],
                bytes_of(&self.buttons),
            ),
            ("camera".into(), Dtype::I64, vec![t], bytes_of(&self.camera)),
            ("reward".into(), Dtype::F32, vec![t], bytes_of(&self.reward)),
            ("flags".into(), Dtype::U8, vec![t], &self.flags),
            (
                "task_id".into(),
                Dtype::I64,
                vec![t],
                bytes_of(&self.task_id),
            ),
            ("obj_id".into(), Dtype::I64, vec![t], bytes_of(&self.obj_id)),
            ("logp".into(), Dtype::F32, vec![t, 2], bytes_of(&self.logp)),
            ("value".into(), Dtype::F32, vec![t], bytes_of(&self.value)),
            (
                "trunc_value".into(),
                Dtype::F32,
                vec![t],
                bytes_of(&self.trunc_value),
            ),
        ];
        for (what, mem) in [("memory", &self.memory), ("ref_memory", &self.ref_memory)] {
            for (i, b) in mem.iter().enumerate() {
                tensors.push((
                    format!("{what}.{i}.k"),
                    Dtype::F32,
                    vec![m, h],
                    bytes_of(&b.k),
                ));
                tensors.push((
                    format!("{what}.{i}.v"),
                    Dtype::F32,
                    vec![m, h],
                    bytes_of(&b.v),
                ));
                tensors.push((format!("{what}.{i}.valid"), Dtype::U8, vec![m], &b.valid));
            }
        }
        // One metadata entry (a JSON header), so the file's bytes do not depend on hash order.
        let header = Header {
            key: self.key,
            version: self.version,
            next_value: self.next_value,
            prev_action: self.prev_action,
            blocks: self.memory.len(),
            ref_blocks: self.ref_memory.len(),
        };
        let mut meta = std::collections::HashMap::new();
        meta.insert(
            FORMAT.to_string(),
            serde_json::to_string(&header).expect("a header serializes"),
        );
        let views = tensors
            .iter()
            .map(|(n, d, sh, b)| {
                Ok((
                    n.clone(),
                    TensorView::new(*d, sh.clone(), b).map_err(|e| FragmentError::Invalid {
                        id: self.key.id(),
                        message: format!("{n}: {e}"),
                    })?,
                ))
            })
            .collect::<Result<Vec<_>, FragmentError>>()?;
        safetensors::serialize(views, Some(meta)).map_err(|e| FragmentError::Invalid {
            id: self.key.id(),
            message: e.to_string(),
        })
    }

    /// Parses a fragment file (`path` names it in errors).
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Fragment, FragmentError> {
        let fmt = |message: String| FragmentError::Format {
            path: path.to_path_buf(),
            message,
        };
        let (_, header) = safetensors::SafeTensors::read_metadata(bytes)
            .map_err(|e| fmt(format!("not a safetensors file: {e}")))?;
        let st = safetensors::SafeTensors::deserialize(bytes)
            .map_err(|e| fmt(format!("not a safetensors file: {e}")))?;
        let meta = header.metadata().clone().unwrap_or_default();
        let text = meta.get(FORMAT).ok_or_else(|| {
            fmt(format!(
                "no `{FORMAT}` header in the metadata: not a fragment file"
            ))
        })?;
        let Header {
            key,
            version,
            next_value,
            prev_action,
            blocks,
            ref_blocks,
        } = serde_json::from_str(text).map_err(|e| fmt(format!("`{FORMAT}` header: {e}")))?;
        let tensor = |name: &str, dtype: Dtype| -> Result<(Vec<usize>, &[u8]), FragmentError> {
            let t = st
                .tensor(name)
                .map_err(|e| fmt(format!("tensor `{name}`: {e}")))?;
            if t.dtype() != dtype {
                return Err(fmt(format!(
                    "tensor `{name}`: {:?}, expected {dtype:?}",
                    t.dtype()
                )));
            }
            Ok((t.shape().to_vec(), t.data()))
        };
        let (fshape, frames) = tensor("frames", Dtype::U8)?;
        if fshape.len() != 4 || fshape[1] != fshape[2] || fshape[3] != 3 {
            return Err(fmt(format!(
                "tensor `frames`: shape {fshape:?}, expected [T, S, S, 3]"
            )));
        }
        let mut mem_shape = (0, 0);
        let mut read_memory =
            |what: &str, blocks: usize| -> Result<Vec<BlockMemory>, FragmentError> {
                let mut out = Vec::with_capacity(blocks);
                for i in 0..blocks {
                    let (ks, k) = tensor(&format!("{what}.{i}.k"), Dtype::F32)?;
                    let (_, v) = tensor(&format!("{what}.{i}.v"), Dtype::F32)?;
                    let (_, valid) = tensor(&format!("{what}.{i}.valid"), Dtype::U8)?;
                    if ks.len() != 2 {
                        return Err(fmt(format!(
                            "tensor `{what}.{i}.k`: shape {ks:?}, expected [M, H]"
                        )));
                    }
                    mem_shape = (ks[0], ks[1]);
                    out.push(BlockMemory {
                        k: pod(k),
                        v: pod(v),
                        valid: valid.to_vec(),
                    });
                }
                Ok(out)
            };
        let memory = read_memory("memory", blocks)?;
        let ref_memory = read_memory("ref_memory", ref_blocks)?;
        let f = Fragment {
            key,
            version,
            size: fshape[1],
            frames: frames.to_vec(),
            buttons: pod(tensor("buttons", Dtype::I64)?.1),
            camera: pod(tensor("camera", Dtype::I64)?.1),
            reward: pod(tensor("reward", Dtype::F32)?.1),
            flags: tensor("flags", Dtype::U8)?.1.to_vec(),
            task_id: pod(tensor("task_id", Dtype::I64)?.1),
            obj_id: pod(tensor("obj_id", Dtype::I64)?.1),
            logp: pod(tensor("logp", Dtype::F32)?.1),
            value: pod(tensor("value", Dtype::F32)?.1),
            trunc_value: pod(tensor("trunc_value", Dtype::F32)?.1),
            next_value,
            prev_action,
            memory,
            ref_memory,
            mem_shape,
        };
        f.validate().map_err(|e| fmt(e.to_string()))?;
        Ok(f)
    }
}

/// Where fragments live: the trainer's replay reads them, rollout workers write them.
pub trait FragmentStore: Send + Sync {
    /// Stores a fragment (replacing one with the same key) and returns its index entry.
    fn put(&self, f: &Fragment) -> Result<FragmentMeta, FragmentError>;
    /// Reads a fragment back, checked against its index entry.
    fn get(&self, key: &FragmentKey) -> Result<Fragment, FragmentError>;
    fn remove(&self, key: &FragmentKey) -> Result<(), FragmentError>;
    /// Every stored fragment, in key order.
    fn list(&self) -> Vec<FragmentMeta>;
}

/// The directory store (see the module docs).
pub struct DirStore {
    dir: PathBuf,
    index: Mutex<BTreeMap<FragmentKey, FragmentMeta>>,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> FragmentError + '_ {
    move |source| FragmentError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `bytes` to `tmp` then renames it to `path`: `path` is either absent, the old
/// content or the whole new content.
fn write_then_rename(tmp: &Path, path: &Path, bytes: &[u8]) -> Result<(), FragmentError> {
    std::fs::write(tmp, bytes).map_err(io(tmp))?;
    std::fs::rename(tmp, path).map_err(io(path))
}

impl DirStore {
    /// Opens (or creates) a store in `dir`, reading its index. Fragment files the index does
    /// not list (a writer killed between the rename and the index update) are indexed anew
    /// after their checksum is taken; leftover temp files are removed.
    pub fn open(dir: &Path) -> Result<DirStore, FragmentError> {
        for d in [dir.join("frags"), dir.join("tmp")] {
            std::fs::create_dir_all(&d).map_err(io(&d))?;
        }
        let ipath = dir.join("index.json");
        let mut index = BTreeMap::new();
        if ipath.exists() {
            let text = std::fs::read_to_string(&ipath).map_err(io(&ipath))?;
            let list: Vec<FragmentMeta> =
                serde_json::from_str(&text).map_err(|e| FragmentError::Format {
                    path: ipath.clone(),
                    message: format!("expected a JSON list of fragment entries: {e}"),
                })?;
            index.extend(list.into_iter().map(|m| (m.key, m)));
        }
        let tmp = dir.join("tmp");
        for e in std::fs::read_dir(&tmp).map_err(io(&tmp))? {
            let p = e.map_err(io(&tmp))?.path();
            std::fs::remove_file(&p).map_err(io(&p))?;
        }
        let store = DirStore {
            dir: dir.to_path_buf(),
            index: Mutex::new(index),
        };
        let frags = dir.join("frags");
        let mut dirty = false;
        // Only files the index does not list are read (and checksummed) here.
        let listed: std::collections::HashSet<PathBuf> = store
            .index
            .lock()
            .expect("index lock")
            .keys()
            .map(|k| store.path(k))
            .collect();
        for e in std::fs::read_dir(&frags).map_err(io(&frags))? {
            let p = e.map_err(io(&frags))?.path();
            if listed.contains(&p) {
                continue;
            }
            let bytes = std::fs::read(&p).map_err(io(&p))?;
            let f = Fragment::from_bytes(&bytes, &p)?;
            let mut ix = store.index.lock().expect("index lock");
            if let std::collections::btree_map::Entry::Vacant(e) = ix.entry(f.key) {
                e.insert(meta_of(&f, &bytes));
                dirty = true;
            }
        }
        {
            // Entries whose file is gone (removed before the index was rewritten).
            let mut ix = store.index.lock().expect("index lock");
            let before = ix.len();
            ix.retain(|k, _| store.path(k).exists());
            dirty |= ix.len() != before;
        }
        if dirty {
            store.write_index()?;
        }
        Ok(store)
    }

    fn path(&self, key: &FragmentKey) -> PathBuf {
        self.dir
            .join("frags")
            .join(format!("{}.safetensors", key.id()))
    }

    fn write_index(&self) -> Result<(), FragmentError> {
        let list: Vec<FragmentMeta> = self
            .index
            .lock()
            .expect("index lock")
            .values()
            .cloned()
            .collect();
        let text = serde_json::to_string(&list).expect("entries serialize");
        write_then_rename(
            &self.dir.join("tmp").join("index.json"),
            &self.dir.join("index.json"),
            text.as_bytes(),
        )
    }
}

/// The index entry of a fragment serialised to `bytes`.
pub fn meta_of(f: &Fragment, bytes: &[u8]) -> FragmentMeta {
    FragmentMeta {
        key: f.key,
        version: f.version,
        steps: f.len(),
        bytes: bytes.len() as u64,
        crc32c: CASTAGNOLI.checksum(bytes),
    }
}

impl FragmentStore for DirStore {
    fn put(&self, f: &Fragment) -> Result<FragmentMeta, FragmentError> {
        let bytes = f.to_bytes()?;
        let path = self.path(&f.key);
        let tmp = self.dir.join("tmp").join(format!("{}.tmp", f.key.id()));
        write_then_rename(&tmp, &path, &bytes)?;
        let meta = meta_of(f, &bytes);
        self.index
            .lock()
            .expect("index lock")
            .insert(f.key, meta.clone());
        self.write_index()?;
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
        let path = self.path(key);
        let bytes = std::fs::read(&path).map_err(io(&path))?;
        let crc = CASTAGNOLI.checksum(&bytes);
        if bytes.len() as u64 != meta.bytes || crc != meta.crc32c {
            return Err(FragmentError::Format {
                path,
                message: format!(
                    "{} bytes with CRC-32C {crc:08x}, the index expects {} bytes with {:08x}",
                    bytes.len(),
                    meta.bytes,
                    meta.crc32c
                ),
            });
        }
        Fragment::from_bytes(&bytes, &path)
    }

    fn remove(&self, key: &FragmentKey) -> Result<(), FragmentError> {
        let path = self.path(key);
        if self.index.lock().expect("index lock").remove(key).is_none() {
            return Err(FragmentError::Missing(key.id()));
        }
        self.write_index()?;
        std::fs::remove_file(&path).map_err(io(&path))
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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use rocket_rng::Xoshiro256StarStar;

    /// A fragment of random content.
    pub(crate) fn random_fragment(
        key: FragmentKey,
        version: u64,
        t: usize,
        rng: &mut Xoshiro256StarStar,
    ) -> Fragment {
        let (s, m, h) = (8, 6, 4);
        let mut f32s = |n: usize| (0..n).map(|_| rng.next_f64() as f32).collect::<Vec<_>>();
        let logp = f32s(2 * t);
        let value = f32s(t);
        let reward = f32s(t);
        let trunc_value = f32s(t);
        let ref_memory: Vec<BlockMemory> = (0..2)
            .map(|_| BlockMemory {
                k: f32s(m * h),
                v: f32s(m * h),
                valid: vec![1, 0, 0, 1, 0, 0],
            })
            .collect();
        let memory = (0..2)
            .map(|_| BlockMemory {
                k: f32s(m * h),
                v: f32s(m * h),
                valid: vec![1, 1, 0, 1, 0, 0],
            })
            .collect();
        Fragment {
            key,
            version,
            size: s,
            frames: (0..t * s * s * 3).map(|i| (i * 7 % 251) as u8).collect(),
            buttons: (0..t as i64).map(|i| i * 3).collect(),
            camera: (0..t as i64).map(|i| i % 121).collect(),
            reward,
            flags: (0..t)
                .map(|i| {
                    if i == 0 {
                        FIRST
                    } else if i % 5 == 4 {
                        DONE
                    } else {
                        0
                    }
                })
                .collect(),
            task_id: vec![7; t],
            obj_id: vec![2; t],
            logp,
            value,
            trunc_value,
            next_value: 0.25,
            prev_action: Some([5, 60]),
            memory,
            ref_memory,
            mem_shape: (m, h),
        }
    }

    #[test]
    fn fragments_round_trip_and_corruption_is_caught() {
        let tmp = tempfile::tempdir().unwrap();
        let mut rng = Xoshiro256StarStar::new(1);
        let store = DirStore::open(tmp.path()).unwrap();
        let k = |seq| FragmentKey {
            worker: 1,
            env: 3,
            seq,
        };
        let a = random_fragment(k(0), 4, 12, &mut rng);
        let b = random_fragment(k(1), 5, 12, &mut rng);
        store.put(&a).unwrap();
        let mb = store.put(&b).unwrap();
        assert_eq!(store.get(&k(0)).unwrap(), a);
        assert_eq!(store.get(&k(1)).unwrap(), b);
        assert_eq!(store.list().len(), 2);
        // Reopening reads the index back.
        drop(store);
        let store = DirStore::open(tmp.path()).unwrap();
        assert_eq!(store.list()[1], mb);
        assert_eq!(store.get(&k(1)).unwrap(), b);
        // A flipped byte is a checksum error naming the file.
        let p = tmp
            .path()
            .join("frags")
            .join(format!("{}.safetensors", k(1).id()));
        let mut bytes = std::fs::read(&p).unwrap();
        let last = bytes.len() - 1;
        bytes[last] ^= 1;
        std::fs::write(&p, &bytes).unwrap();
        let e = store.get(&k(1)).unwrap_err().to_string();
        assert!(e.contains(&k(1).id()) && e.contains("CRC-32C"), "{e}");
        // Removal, and a missing key.
        store.remove(&k(0)).unwrap();
        assert!(matches!(store.get(&k(0)), Err(FragmentError::Missing(_))));
        assert_eq!(store.list().len(), 1);
        // A bad fragment is refused before anything is written.
        let mut bad = a.clone();
        bad.reward.pop();
        let e = store.put(&bad).unwrap_err().to_string();
        assert!(e.contains("`reward` has 11 values, expected 12"), "{e}");
        // A file written but never indexed (killed before the index update) is picked up;
        // a stale temp file is cleared.
        let c = random_fragment(k(9), 6, 3, &mut rng);
        std::fs::write(
            tmp.path()
                .join("frags")
                .join(format!("{}.safetensors", k(9).id())),
            c.to_bytes().unwrap(),
        )
        .unwrap();
        std::fs::write(tmp.path().join("tmp").join("junk.tmp"), b"torn").unwrap();
        std::fs::write(&p, b.to_bytes().unwrap()).unwrap(); // repair b
        let store = DirStore::open(tmp.path()).unwrap();
        assert_eq!(store.get(&k(9)).unwrap(), c);
        assert_eq!(store.list().len(), 2);
        assert_eq!(
            std::fs::read_dir(tmp.path().join("tmp")).unwrap().count(),
            0
        );
        // A garbage index names the file.
        drop(store);
        std::fs::write(tmp.path().join("index.json"), b"{").unwrap();
        let e = DirStore::open(tmp.path()).err().unwrap().to_string();
        assert!(e.contains("index.json") && e.contains("JSON list"), "{e}");
    }
}
