//! `rocket-train compare A B`: two policies evaluated on the same tasks, compared task by task.
//!
//! Two success rates from the same tasks are not independent samples: most tasks are solved by
//! both policies or by neither, and only the *discordant* tasks (solved by one policy alone)
//! carry information about which is better. Comparing the two Wilson intervals throws that
//! pairing away and needs a much larger difference to separate. This module pairs the
//! per-episode lines of two `eval` reports (`REPORT.episodes.jsonl`) by task and runs the
//! exact McNemar test on the discordant counts: under "neither is better" each discordant
//! task is a fair coin, so the two-sided p-value is
//! `min(1, 2 · P[Binomial(b + c, ½) ≤ min(b, c)])`, with `b` and `c` the tasks only A and only
//! B solved. Per family × difficulty cell, per family and overall.
//!
//! Pairing is by task id, and a paired task must be the same task in both files (family,
//! difficulty, biome, distance, goal mask size): ids restart at 0 in every store, so two
//! reports from different stores are refused rather than silently paired. Tasks in one file
//! only are counted, not dropped in silence.

use crate::eval::{read_episodes, EpisodeLine};
use anyhow::{bail, Result};
use rocket_tasks::Difficulty;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One row of a comparison: a cell, a family, or everything.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairedRow {
    /// `approach/easy`, `approach`, or `overall`.
    pub scope: String,
    /// Tasks in both files.
    pub paired: usize,
    /// Of those, solved by A; by B.
    pub a_success: usize,
    pub b_success: usize,
    /// Solved by A and not B (b), by B and not A (c).
    pub a_only: usize,
    pub b_only: usize,
    /// Exact two-sided McNemar p-value of `a_only` against `b_only`.
    pub p_value: f64,
}

/// A whole comparison, as `compare --report` writes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    pub a: String,
    pub b: String,
    /// Tasks in A's file only, and in B's only (not in any row).
    pub a_unpaired: usize,
    pub b_unpaired: usize,
    pub rows: Vec<PairedRow>,
}

/// `X.json` (an eval report) → `X.episodes.jsonl`; a `.jsonl` path is taken as it is.
pub fn episodes_file(path: &Path) -> PathBuf {
    if path.extension().is_some_and(|e| e == "jsonl") {
        path.to_path_buf()
    } else {
        crate::eval::episodes_path(path)
    }
}

/// `ln P[Binomial(n, ½) = k]` for every k in `0..=n`, by the ratio of successive terms.
fn log_pmf_half(n: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(n + 1);
    let mut lp = n as f64 * 0.5f64.ln();
    for k in 0..=n {
        out.push(lp);
        lp += ((n - k) as f64).ln() - ((k + 1) as f64).ln();
    }
    out
}

/// The exact two-sided McNemar p-value for `b` and `c` discordant pairs.
pub fn mcnemar_exact(b: usize, c: usize) -> f64 {
    let n = b + c;
    if n == 0 {
        return 1.0;
    }
    let lp = log_pmf_half(n);
    let tail: f64 = lp[..=b.min(c)].iter().map(|l| l.exp()).sum();
    (2.0 * tail).min(1.0)
}

fn row(scope: String, pairs: &[(&EpisodeLine, &EpisodeLine)]) -> PairedRow {
    let a_success = pairs.iter().filter(|(a, _)| a.success).count();
    let b_success = pairs.iter().filter(|(_, b)| b.success).count();
    let a_only = pairs
        .iter()
        .filter(|(a, b)| a.success && !b.success)
        .count();
    let b_only = pairs
        .iter()
        .filter(|(a, b)| !a.success && b.success)
        .count();
    PairedRow {
        scope,
        paired: pairs.len(),
        a_success,
        b_success,
        a_only,
        b_only,
        p_value: mcnemar_exact(a_only, b_only),
    }
}

fn by_task<'a>(lines: &'a [EpisodeLine], what: &str) -> Result<BTreeMap<u64, &'a EpisodeLine>> {
    let mut map = BTreeMap::new();
    for l in lines {
        if map.insert(l.task_id, l).is_some() {
            bail!(
                "{what}: task {} appears twice (expected one episode per task)",
                l.task_id
            );
        }
    }
    Ok(map)
}

/// Pairs `a` and `b` by task and tests each cell, family and the whole.
pub fn compare(a: &[EpisodeLine], b: &[EpisodeLine], names: (&str, &str)) -> Result<Comparison> {
    let (ma, mb) = (by_task(a, names.0)?, by_task(b, names.1)?);
    let mut pairs = Vec::new();
    for (id, la) in &ma {
        let Some(lb) = mb.get(id) else { continue };
        let same = la.family == lb.family
            && la.difficulty == lb.difficulty
            && la.biome == lb.biome
            && la.goal_view == lb.goal_view
            && la.goal_pixels == lb.goal_pixels
            && la.distance == lb.distance;
        if !same {
            bail!(
                "task {id} is not the same task in {} ({}/{}, {}, {:.1} blocks) and {} ({}/{}, \
                 {}, {:.1} blocks): were they evaluated on different task stores?",
                names.0,
                la.family,
                la.difficulty,
                la.biome,
                la.distance,
                names.1,
                lb.family,
                lb.difficulty,
                lb.biome,
                lb.distance
            );
        }
        pairs.push((*la, *lb));
    }
    if pairs.is_empty() {
        bail!(
            "{} and {} share no task: nothing to compare",
            names.0,
            names.1
        );
    }
    let mut rows = Vec::new();
    let mut cells: BTreeMap<(String, String), Vec<_>> = BTreeMap::new();
    let mut families: BTreeMap<String, Vec<_>> = BTreeMap::new();
    for p in &pairs {
        cells
            .entry((p.0.family.clone(), p.0.difficulty.clone()))
            .or_default()
            .push(*p);
        families.entry(p.0.family.clone()).or_default().push(*p);
    }
    // easy, medium, hard (`Difficulty::ALL`'s order), then any other name.
    let order = |d: &str| Difficulty::from_name(d).map_or(usize::MAX, |d| d as usize);
    for (family, fp) in &families {
        let mut mine: Vec<_> = cells.iter().filter(|((f, _), _)| f == family).collect();
        mine.sort_by_key(|((_, d), _)| order(d));
        for ((f, d), cp) in mine {
            rows.push(row(format!("{f}/{d}"), cp));
        }
        rows.push(row(family.clone(), fp));
    }
    rows.push(row("overall".into(), &pairs));
    Ok(Comparison {
        a: names.0.into(),
        b: names.1.into(),
        a_unpaired: ma.keys().filter(|k| !mb.contains_key(k)).count(),
        b_unpaired: mb.keys().filter(|k| !ma.contains_key(k)).count(),
        rows,
    })
}

impl Comparison {
    pub fn to_markdown(&self) -> String {
        let mut s = format!("A: {}\nB: {}\n\n", self.a, self.b);
        s.push_str(
            "| scope | paired tasks | A | B | A only | B only | p (exact McNemar) |\n\
             |---|---:|---:|---:|---:|---:|---:|\n",
        );
        for r in &self.rows {
            let pct = |k: usize| 100.0 * k as f64 / r.paired as f64;
            s.push_str(&format!(
                "| {} | {} | {} ({:.1}%) | {} ({:.1}%) | {} | {} | {:.3} |\n",
                r.scope,
                r.paired,
                r.a_success,
                pct(r.a_success),
                r.b_success,
                pct(r.b_success),
                r.a_only,
                r.b_only,
                r.p_value
            ));
        }
        if self.a_unpaired + self.b_unpaired > 0 {
            s.push_str(&format!(
                "\nNot paired: {} tasks in A only, {} in B only.\n",
                self.a_unpaired, self.b_unpaired
            ));
        }
        s
    }

    /// Writes the JSON to a temporary name and renames it into place.
    pub fn write(&self, path: &Path) -> Result<()> {
        crate::il::write_atomic(
            path,
            (serde_json::to_string_pretty(self)? + "\n").as_bytes(),
        )
    }
}

/// `rocket-train compare A B`: reads both per-episode files (or the reports they sit beside).
pub fn compare_files(a: &Path, b: &Path) -> Result<Comparison> {
    let (fa, fb) = (episodes_file(a), episodes_file(b));
    let (la, lb) = (read_episodes(&fa)?, read_episodes(&fb)?);
    compare(
        &la,
        &lb,
        (&fa.display().to_string(), &fb.display().to_string()),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::Sight;
    use rocket_tasks::task::ViewKind;

    fn line(id: u64, family: &str, difficulty: &str, success: bool) -> EpisodeLine {
        EpisodeLine {
            task_id: id,
            family: family.into(),
            difficulty: difficulty.into(),
            biome: "plains".into(),
            goal_view: ViewKind::EyeLevel,
            goal_pixels: 100 + id as u32,
            distance: 10.0 + id as f64,
            time_limit: 600,
            success,
            reached: success,
            steps: if success { 100 } else { 600 },
            sight: Sight::default(),
        }
    }

    #[test]
    fn mcnemar_matches_the_binomial_test() {
        // scipy.stats.binomtest(k, n, 0.5).pvalue, two-sided.
        assert_eq!(mcnemar_exact(0, 0), 1.0);
        assert!((mcnemar_exact(0, 5) - 0.0625).abs() < 1e-12);
        assert!((mcnemar_exact(1, 9) - 0.021484375).abs() < 1e-12);
        assert!((mcnemar_exact(9, 1) - 0.021484375).abs() < 1e-12);
        assert_eq!(mcnemar_exact(4, 4), 1.0);
        // binomtest(10, 40): 0.00222143…
        assert!((mcnemar_exact(10, 30) - 0.002221).abs() < 1e-5);
        // Large n stays finite and symmetric (no 0.5^n underflow).
        let p = mcnemar_exact(1000, 1200);
        assert!(p > 0.0 && p < 1e-4 && (p - mcnemar_exact(1200, 1000)).abs() < 1e-15);
    }

    #[test]
    fn pairs_by_task_and_counts_the_discordant_tasks() {
        let a = vec![
            line(0, "approach", "easy", true),
            line(1, "approach", "easy", true),
            line(2, "approach", "hard", false),
            line(3, "interact", "easy", true),
            line(9, "interact", "easy", true),
        ];
        let b = vec![
            line(3, "interact", "easy", false),
            line(2, "approach", "hard", true),
            line(1, "approach", "easy", true),
            line(0, "approach", "easy", false),
            line(7, "approach", "easy", false),
        ];
        let c = compare(&a, &b, ("a", "b")).unwrap();
        assert_eq!((c.a_unpaired, c.b_unpaired), (1, 1));
        let scopes: Vec<&str> = c.rows.iter().map(|r| r.scope.as_str()).collect();
        assert_eq!(
            scopes,
            [
                "approach/easy",
                "approach/hard",
                "approach",
                "interact/easy",
                "interact",
                "overall"
            ]
        );
        let all = c.rows.last().unwrap();
        assert_eq!(
            (
                all.paired,
                all.a_success,
                all.b_success,
                all.a_only,
                all.b_only
            ),
            (4, 3, 2, 2, 1)
        );
        assert_eq!(all.p_value, 1.0);
        let easy = &c.rows[0];
        assert_eq!((easy.paired, easy.a_only, easy.b_only), (2, 1, 0));
        assert!(c
            .to_markdown()
            .contains("| approach/easy | 2 | 2 (100.0%) | 1 (50.0%) | 1 | 0 |"));
    }

    #[test]
    fn different_stores_and_duplicates_are_refused_by_name() {
        let a = vec![line(0, "approach", "easy", true)];
        let mut other = line(0, "approach", "easy", true);
        other.distance = 33.0;
        let e = compare(&a, &[other], ("A.jsonl", "B.jsonl")).unwrap_err();
        let e = format!("{e:#}");
        assert!(
            e.contains("task 0") && e.contains("different task stores"),
            "{e}"
        );
        let dup = vec![
            line(0, "approach", "easy", true),
            line(0, "approach", "easy", false),
        ];
        let e = format!(
            "{:#}",
            compare(&dup, &a, ("A.jsonl", "B.jsonl")).unwrap_err()
        );
        assert!(
            e.contains("A.jsonl") && e.contains("task 0 appears twice"),
            "{e}"
        );
        let e = format!(
            "{:#}",
            compare(&a, &[line(5, "approach", "easy", true)], ("A", "B")).unwrap_err()
        );
        assert!(e.contains("share no task"), "{e}");
    }

    #[test]
    fn a_torn_line_is_named_with_its_file_and_line() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.episodes.jsonl");
        let good = serde_json::to_string(&line(0, "approach", "easy", true)).unwrap();
        std::fs::write(&p, format!("{good}\n{{\"task_id\": 1, \"fam")).unwrap();
        let e = format!("{:#}", read_episodes(&p).unwrap_err());
        assert!(e.contains("r.episodes.jsonl line 2"), "{e}");
        assert_eq!(episodes_file(&dir.path().join("r.json")), p);
        assert_eq!(episodes_file(&p), p);
    }
}
