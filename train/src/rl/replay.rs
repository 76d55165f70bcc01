//! The bounded replay of fragments (MineStudio's replay buffer, with its limits): at most
//! `capacity` fragments (the oldest go first), none more than `max_staleness` policy
//! versions behind the trainer, and none used more than `max_reuse` times. Sampling is
//! uniform without replacement. The replay holds index entries only; the keys it retires
//! are returned so the caller removes them from the [`FragmentStore`](super::fragment::FragmentStore).

use super::fragment::{FragmentKey, FragmentMeta};
use rocket_rng::Xoshiro256StarStar;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReplayConfig {
    pub capacity: usize,
    /// Policy versions a fragment may lag the trainer by (MineStudio: 2).
    pub max_staleness: u64,
    /// Times a fragment may be sampled (MineStudio: 2).
    pub max_reuse: u32,
}

impl Default for ReplayConfig {
    fn default() -> Self {
        ReplayConfig {
            capacity: 4800,
            max_staleness: 2,
            max_reuse: 2,
        }
    }
}

/// What left the replay, and why.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ReplayCounts {
    pub added: u64,
    /// Pushed out by newer fragments at capacity.
    pub evicted: u64,
    /// Dropped for staleness (on arrival or on a version update).
    pub stale: u64,
    /// Retired after `max_reuse` samples.
    pub used_up: u64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct Entry {
    meta: FragmentMeta,
    uses: u32,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Replay {
    cfg: ReplayConfig,
    version: u64,
    entries: VecDeque<Entry>,
    pub counts: ReplayCounts,
}

impl Replay {
    pub fn new(cfg: ReplayConfig) -> Self {
        Replay {
            cfg,
            version: 0,
            entries: VecDeque::new(),
            counts: ReplayCounts::default(),
        }
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Keeps the entries whose key passes `keep`; returns the keys let go.
    pub fn retain(&mut self, keep: impl Fn(&FragmentKey) -> bool) -> Vec<FragmentKey> {
        let mut gone = Vec::new();
        self.entries.retain(|e| {
            let k = keep(&e.meta.key);
            if !k {
                gone.push(e.meta.key);
            }
            k
        });
        gone
    }

    /// The keys held, oldest first.
    pub fn keys(&self) -> Vec<FragmentKey> {
        self.entries.iter().map(|e| e.meta.key).collect()
    }

    /// The entries held, oldest first.
    pub fn metas(&self) -> Vec<FragmentMeta> {
        self.entries.iter().map(|e| e.meta.clone()).collect()
    }

    fn stale(&self, m: &FragmentMeta) -> bool {
        self.version.saturating_sub(m.version) > self.cfg.max_staleness
    }

    /// Adds a fragment; returns the keys retired (the fragment itself if already stale, and
    /// the oldest ones over capacity).
    pub fn add(&mut self, meta: FragmentMeta) -> Vec<FragmentKey> {
        self.counts.added += 1;
        if self.stale(&meta) {
            self.counts.stale += 1;
            return vec![meta.key];
        }
        self.entries.push_back(Entry { meta, uses: 0 });
        let mut out = Vec::new();
        while self.entries.len() > self.cfg.capacity.max(1) {
            let e = self.entries.pop_front().expect("non-empty");
            self.counts.evicted += 1;
            out.push(e.meta.key);
        }
        out
    }

    /// The trainer's policy version moved to `version`: drops what is now too stale.
    pub fn set_version(&mut self, version: u64) -> Vec<FragmentKey> {
        self.version = self.version.max(version);
        let mut out = Vec::new();
        let mut keep = VecDeque::with_capacity(self.entries.len());
        for e in self.entries.drain(..) {
            if self.version.saturating_sub(e.meta.version) > self.cfg.max_staleness {
                self.counts.stale += 1;
                out.push(e.meta.key);
            } else {
                keep.push_back(e);
            }
        }
        self.entries = keep;
        out
    }

    /// Up to `n` distinct fragments, uniformly; each use counts, and fragments that reach
    /// `max_reuse` are retired (their keys in the second list).
    pub fn sample(
        &mut self,
        n: usize,
        rng: &mut Xoshiro256StarStar,
    ) -> (Vec<FragmentMeta>, Vec<FragmentKey>) {
        let len = self.entries.len();
        let mut idx: Vec<usize> = (0..len).collect();
        let k = n.min(len);
        for i in 0..k {
            let j = i + rng.below((len - i) as u64) as usize;
            idx.swap(i, j);
        }
        let mut picked: Vec<usize> = idx[..k].to_vec();
        let metas = picked
            .iter()
            .map(|&i| self.entries[i].meta.clone())
            .collect();
        for &i in &picked {
            self.entries[i].uses += 1;
        }
        picked.sort_unstable();
        let mut retired = Vec::new();
        for &i in picked.iter().rev() {
            if self.entries[i].uses >= self.cfg.max_reuse {
                let e = self.entries.remove(i).expect("in range");
                self.counts.used_up += 1;
                retired.push(e.meta.key);
            }
        }
        (metas, retired)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meta(seq: u64, version: u64) -> FragmentMeta {
        FragmentMeta {
            key: FragmentKey {
                worker: 0,
                env: (seq % 3) as u32,
                seq,
            },
            version,
            steps: 128,
            bytes: 1,
            crc32c: 0,
        }
    }

    #[test]
    fn retain_keeps_the_named_entries_in_order() {
        let mut r = Replay::new(ReplayConfig {
            capacity: 8,
            max_staleness: 2,
            max_reuse: 2,
        });
        for s in 0..5 {
            assert!(r.add(meta(s, 0)).is_empty());
        }
        let gone = r.retain(|k| k.seq % 2 == 0);
        assert_eq!(gone.iter().map(|k| k.seq).collect::<Vec<_>>(), [1, 3]);
        assert_eq!(
            r.keys().iter().map(|k| k.seq).collect::<Vec<_>>(),
            [0, 2, 4]
        );
        assert!(r.retain(|_| true).is_empty());
        assert_eq!(r.len(), 3);
    }

    #[test]
    fn staleness_reuse_and_capacity_limits_hold() {
        let mut r = Replay::new(ReplayConfig {
            capacity: 5,
            max_staleness: 2,
            max_reuse: 2,
        });
        let mut rng = Xoshiro256StarStar::new(3);
        for s in 0..4 {
            assert!(r.add(meta(s, 0)).is_empty());
        }
        // Capacity: the sixth and seventh push out the two oldest.
        assert!(r.add(meta(4, 1)).is_empty());
        assert_eq!(r.add(meta(5, 1)), vec![meta(0, 0).key]);
        assert_eq!(r.add(meta(6, 1)), vec![meta(1, 0).key]);
        assert_eq!(r.len(), 5);
        // Staleness: at version 3, version-0 fragments lag by 3 > 2 and go; version 1 stays.
        let gone = r.set_version(3);
        assert_eq!(gone, vec![meta(2, 0).key, meta(3, 0).key]);
        assert_eq!(r.len(), 3);
        // A fragment already too stale on arrival is refused.
        assert_eq!(r.add(meta(7, 0)), vec![meta(7, 0).key]);
        // Reuse: every fragment is sampled at most twice, never twice in one batch.
        let mut uses = std::collections::HashMap::new();
        let mut retired = Vec::new();
        for _ in 0..10 {
            let (got, ret) = r.sample(2, &mut rng);
            let keys: std::collections::HashSet<_> = got.iter().map(|m| m.key).collect();
            assert_eq!(keys.len(), got.len(), "distinct within a batch");
            for m in got {
                *uses.entry(m.key).or_insert(0) += 1;
            }
            retired.extend(ret);
        }
        assert!(r.is_empty());
        assert_eq!(uses.len(), 3);
        assert!(uses.values().all(|&u| u == 2), "{uses:?}");
        assert_eq!(retired.len(), 3);
        assert_eq!(
            r.counts,
            ReplayCounts {
                added: 8,
                evicted: 2,
                stale: 3,
                used_up: 3
            }
        );
    }
}
