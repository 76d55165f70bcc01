//! Success tables: per family × difficulty, with 95% Wilson score intervals and the mean steps
//! to success. The expert's report and `rocket-train eval` both write them, as JSON:
//!
//! ```json
//! {"overall": {"success": 0.8, "episodes": 300},
//!  "cells": [{"family": "approach", "difficulty": "easy", "episodes": 20, "success": 0.95,
//!             "ci_low": 0.76, "ci_high": 0.99, "mean_steps_to_success": 72.0,
//!             "reached": 0.95}, …]}
//! ```
//!
//! and as the same table in Markdown. `reached` is the share of episodes in which the agent
//! got to the target (the approach rule held at some step, [`crate::TaskStep::reached`]):
//! for approach it is the success; for the other families the gap between the two is the
//! last metre (attack, use, hit) failing after a successful approach. Reports written before
//! it lack it. `rocket-train eval` adds `"run"`: what produced the
//! figures (policy, tasks, selection, decoding) as strings, also listed under the Markdown table.

use crate::task::{Difficulty, Family};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The 95% Wilson score interval of `k` successes in `n` trials (z = 1.96); `(0, 1)` for
/// `n = 0`.
pub fn wilson(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let z = 1.959_963_984_540_054f64;
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let z2 = z * z;
    let den = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / den;
    let half = z * ((p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt()) / den;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Overall {
    pub success: f64,
    pub episodes: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    pub family: String,
    pub difficulty: String,
    pub episodes: usize,
    pub success: f64,
    pub ci_low: f64,
    pub ci_high: f64,
    /// `null` when no episode succeeded.
    pub mean_steps_to_success: Option<f64>,
    /// The share of episodes that reached the target (see the module docs); absent in older
    /// reports.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reached: Option<f64>,
    /// The share of episodes in which the target was in the agent's own frame at some step
    /// (privileged, from the id buffer; `eval` measures it, the expert's report does not).
    /// With `reached` and `success` it is the funnel seen → got there → did it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seen: Option<f64>,
}

/// The report file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SuccessReport {
    pub overall: Overall,
    pub cells: Vec<Cell>,
    /// What produced the figures (`rocket-train eval`: the policy, the task store, the
    /// selection, the decoding), so two reports of one policy at two temperatures cannot be
    /// told apart only by their file names. Absent in reports that predate it; not written
    /// when empty.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub run: BTreeMap<String, String>,
}

/// Counts episodes as they finish.
#[derive(Clone, Debug, Default)]
pub struct Tally {
    /// (episodes, successes, steps summed over successes, episodes that reached the target)
    /// per [family][difficulty].
    counts: [[(usize, usize, u64, usize); 3]; 5],
    /// (episodes whose sight was measured, of them those that saw the target).
    sight: [[(usize, usize); 3]; 5],
}

impl Tally {
    /// One finished episode: whether it succeeded, whether it reached the target
    /// ([`crate::TaskStep::reached`] at some step), its length, and whether the target was
    /// ever in the agent's frame (`None`: not measured).
    pub fn add(
        &mut self,
        family: Family,
        difficulty: Difficulty,
        success: bool,
        reached: bool,
        steps: u32,
        seen: Option<bool>,
    ) {
        let f = crate::demo::family_index(family);
        let d = Difficulty::ALL
            .iter()
            .position(|&x| x == difficulty)
            .unwrap_or(0);
        if let Some(seen) = seen {
            let v = &mut self.sight[f][d];
            v.0 += 1;
            v.1 += usize::from(seen);
        }
        let c = &mut self.counts[f][d];
        c.0 += 1;
        c.3 += usize::from(reached);
        if success {
            c.1 += 1;
            c.2 += u64::from(steps);
        }
    }

    /// The table: every cell with at least one episode, in family then difficulty order.
    pub fn report(&self) -> SuccessReport {
        let mut cells = Vec::new();
        let (mut n, mut k) = (0, 0);
        for (fi, f) in Family::ALL.iter().enumerate() {
            for (di, d) in Difficulty::ALL.iter().enumerate() {
                let (e, s, steps, r) = self.counts[fi][di];
                if e == 0 {
                    continue;
                }
                n += e;
                k += s;
                let (lo, hi) = wilson(s, e);
                cells.push(Cell {
                    family: f.name().into(),
                    difficulty: d.name().into(),
                    episodes: e,
                    success: s as f64 / e as f64,
                    ci_low: lo,
                    ci_high: hi,
                    mean_steps_to_success: (s > 0).then(|| steps as f64 / s as f64),
                    reached: Some(r as f64 / e as f64),
                    seen: match self.sight[fi][di] {
                        (m, v) if m == e => Some(v as f64 / e as f64),
                        _ => None,
                    },
                });
            }
        }
        SuccessReport {
            overall: Overall {
                success: if n > 0 { k as f64 / n as f64 } else { 0.0 },
                episodes: n,
            },
            cells,
            run: BTreeMap::new(),
        }
    }
}

impl SuccessReport {
    /// The table in Markdown, one row a cell, then the overall line.
    pub fn to_markdown(&self) -> String {
        let mut s = String::from(
            "| family | difficulty | episodes | success | 95% CI | mean steps to success | reached | seen |\n|---|---|---:|---:|---|---:|---:|---:|\n",
        );
        let share = |x: Option<f64>| x.map_or("–".into(), |r| format!("{:.1}%", 100.0 * r));
        for c in &self.cells {
            s.push_str(&format!(
                "| {} | {} | {} | {:.1}% | {:.1}–{:.1}% | {} | {} | {} |\n",
                c.family,
                c.difficulty,
                c.episodes,
                100.0 * c.success,
                100.0 * c.ci_low,
                100.0 * c.ci_high,
                c.mean_steps_to_success
                    .map_or("–".into(), |m| format!("{m:.0}")),
                share(c.reached),
                share(c.seen),
            ));
        }
        s.push_str(&format!(
            "\nOverall: {:.1}% of {} episodes.\n",
            100.0 * self.overall.success,
            self.overall.episodes
        ));
        if !self.run.is_empty() {
            s.push('\n');
            for (k, v) in &self.run {
                s.push_str(&format!("- {k}: {v}\n"));
            }
        }
        s
    }

    /// Writes `FILE.json` and `FILE.md` next to it (each to a temp file, then renamed).
    pub fn write(&self, json_path: &std::path::Path) -> std::io::Result<()> {
        let write = |path: &std::path::Path, text: String| -> std::io::Result<()> {
            let tmp = path.with_extension("tmp");
            std::fs::write(&tmp, text)?;
            std::fs::rename(&tmp, path)
        };
        write(
            json_path,
            serde_json::to_string_pretty(self).expect("a report serializes") + "\n",
        )?;
        write(&json_path.with_extension("md"), self.to_markdown())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_known_values() {
        // Reference values (statsmodels proportion_confint(method="wilson")).
        let (lo, hi) = wilson(8, 10);
        assert!(
            (lo - 0.4901625).abs() < 1e-6 && (hi - 0.9433178).abs() < 1e-6,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson(0, 20);
        assert!(lo == 0.0 && (hi - 0.1611252).abs() < 1e-6, "{hi}");
        let (lo, hi) = wilson(200, 200);
        assert!((lo - 0.9811551).abs() < 1e-6 && hi == 1.0, "{lo}");
        assert_eq!(wilson(0, 0), (0.0, 1.0));
    }

    #[test]
    fn the_tally_reports_cells_in_order_with_their_intervals() {
        let mut t = Tally::default();
        for i in 0..10 {
            // Nine of ten break episodes got to the block; seven of them broke it.
            t.add(
                Family::Break,
                Difficulty::Hard,
                i < 7,
                i < 9,
                100 + i,
                Some(true),
            );
            t.add(Family::Approach, Difficulty::Easy, true, true, 50, None);
        }
        let r = t.report();
        assert_eq!(r.overall.episodes, 20);
        assert!((r.overall.success - 0.85).abs() < 1e-12);
        assert_eq!(r.cells.len(), 2);
        assert_eq!(
            (r.cells[0].family.as_str(), r.cells[0].difficulty.as_str()),
            ("approach", "easy")
        );
        let b = &r.cells[1];
        assert_eq!((b.episodes, b.success), (10, 0.7));
        assert_eq!(b.mean_steps_to_success, Some(103.0));
        assert!(b.ci_low < 0.7 && b.ci_high > 0.7);
        assert_eq!(b.reached, Some(0.9));
        assert_eq!(r.cells[0].reached, Some(1.0));
        // Sight was measured for every break episode and none of the approach ones.
        assert_eq!((b.seen, r.cells[0].seen), (Some(1.0), None));
        let md = r.to_markdown();
        assert!(
            md.contains("| break | hard | 10 | 70.0% | 39.7–89.2% | 103 | 90.0% | 100.0% |"),
            "{md}"
        );
        assert!(md.contains("| approach | easy | 10 | 100.0% |"), "{md}");
        assert!(md.contains("| 50 | 100.0% | – |"), "{md}");
        // A cell with sight measured for only some of its episodes says unknown; one
        // measured throughout in which nothing was seen says 0.
        let seen_of = |sights: &[Option<bool>]| {
            let mut t = Tally::default();
            for &v in sights {
                t.add(Family::Break, Difficulty::Easy, false, false, 600, v);
            }
            t.report().cells[0].seen
        };
        assert_eq!(seen_of(&[Some(false), None]), None);
        assert_eq!(seen_of(&[Some(false), Some(false)]), Some(0.0));
        assert_eq!(seen_of(&[Some(true), Some(false)]), Some(0.5));
        let json: serde_json::Value = serde_json::to_value(&r).unwrap();
        for key in [
            "family",
            "difficulty",
            "episodes",
            "success",
            "ci_low",
            "ci_high",
            "reached",
        ] {
            assert!(json["cells"][0].get(key).is_some(), "{key}");
        }
        assert!(json["overall"]["success"].is_number());
        // Without a `run` the shape is the issue's exactly: no extra key.
        assert!(json.get("run").is_none(), "{json}");
    }

    #[test]
    fn the_run_description_round_trips_and_older_reports_still_read() {
        let mut t = Tally::default();
        t.add(Family::Approach, Difficulty::Medium, true, true, 40, None);
        let mut r = t.report();
        r.run
            .insert("decoding".into(), "sampled, seed 1, temperature 0.5".into());
        r.run.insert("policy".into(), "runs/il14/onnx".into());
        let text = serde_json::to_string(&r).unwrap();
        let back: SuccessReport = serde_json::from_str(&text).unwrap();
        assert_eq!(back, r);
        assert_eq!(back.run["decoding"], "sampled, seed 1, temperature 0.5");
        let md = r.to_markdown();
        assert!(
            md.contains("- decoding: sampled, seed 1, temperature 0.5\n- policy: runs/il14/onnx\n"),
            "{md}"
        );
        // A report written before `run` existed reads with an empty one.
        let old = r#"{"overall":{"success":1.0,"episodes":1},"cells":[{"family":"approach",
            "difficulty":"medium","episodes":1,"success":1.0,"ci_low":0.2,"ci_high":1.0,
            "mean_steps_to_success":40.0}]}"#;
        let o: SuccessReport = serde_json::from_str(old).unwrap();
        assert!(o.run.is_empty());
        assert_eq!(o.cells.len(), 1);
        assert_eq!(o.cells[0].mean_steps_to_success, Some(40.0));
        // ... and without `reached`, which its Markdown shows as unknown.
        assert_eq!(o.cells[0].reached, None);
        assert!(
            o.to_markdown()
                .contains("| approach | medium | 1 | 100.0% | 20.0–100.0% | 40 | – | – |"),
            "{}",
            o.to_markdown()
        );
    }
}
