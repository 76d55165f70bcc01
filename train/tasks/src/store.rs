//! The task store: a directory with `tasks.jsonl` (one [`Task`] record a line, in id order,
//! the only thing a consumer needs) and `manifest.json` (format, the synthesis config,
//! counts per family and difficulty, the rejection counts). Both are written to a
//! temporary name and renamed, so a store is never half written. Nothing rendered is
//! stored: a record is under 1 KB, 100k tasks are a few tens of MB of text.

use crate::synth::{Rejections, SynthConfig};
use crate::task::Task;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

pub const FORMAT: &str = "rocket-tasks/1";
pub const TASKS_FILE: &str = "tasks.jsonl";
pub const MANIFEST_FILE: &str = "manifest.json";

/// What a store holds besides the records. Deterministic (no timings), like the records.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub count: u64,
    pub config: SynthConfig,
    pub families: BTreeMap<String, u64>,
    pub difficulties: BTreeMap<String, u64>,
    pub rejections: Rejections,
    /// What made the tasks when it was not the synthesizer (`toy_approach`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generator: Option<String>,
}

impl Manifest {
    pub fn new(config: &SynthConfig, tasks: &[Task], rejections: Rejections) -> Self {
        let mut families = BTreeMap::new();
        let mut difficulties = BTreeMap::new();
        for t in tasks {
            *families.entry(t.family.name().to_string()).or_insert(0) += 1;
            *difficulties
                .entry(t.difficulty.name().to_string())
                .or_insert(0) += 1;
        }
        Manifest {
            format: FORMAT.into(),
            count: tasks.len() as u64,
            config: config.clone(),
            families,
            difficulties,
            rejections,
            generator: None,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}:{line}: not a task record: {message}", path.display())]
    Parse {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("{}:{line}: task {id}: `{field}` must be {expected}", path.display())]
    Invalid {
        path: PathBuf,
        line: usize,
        id: u64,
        field: &'static str,
        expected: String,
    },
    #[error("{}:{line}: task id {id} {problem}", path.display())]
    Order {
        path: PathBuf,
        line: usize,
        id: u64,
        problem: &'static str,
    },
    #[error("{}: {message}", path.display())]
    Manifest { path: PathBuf, message: String },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> StoreError + '_ {
    move |source| StoreError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), StoreError> {
    let tmp = path.with_extension("tmp");
    let mut f = std::fs::File::create(&tmp).map_err(io(&tmp))?;
    f.write_all(bytes).map_err(io(&tmp))?;
    f.sync_all().map_err(io(&tmp))?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(io(path))
}

/// The store's records and manifest.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskStore {
    pub dir: PathBuf,
    pub manifest: Option<Manifest>,
    pub tasks: Vec<Task>,
}

/// The `tasks.jsonl` text of `tasks` (one compact record a line).
pub fn to_jsonl(tasks: &[Task]) -> String {
    let mut s = String::with_capacity(tasks.len() * 800);
    for t in tasks {
        s.push_str(&serde_json::to_string(t).expect("a task serializes"));
        s.push('\n');
    }
    s
}

impl TaskStore {
    /// Writes `tasks.jsonl` and `manifest.json` into `dir` (created if needed).
    pub fn write(dir: &Path, tasks: &[Task], manifest: &Manifest) -> Result<(), StoreError> {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        write_atomic(&dir.join(TASKS_FILE), to_jsonl(tasks).as_bytes())?;
        let m = serde_json::to_string_pretty(manifest).expect("a manifest serializes");
        write_atomic(&dir.join(MANIFEST_FILE), (m + "\n").as_bytes())
    }

    /// Reads and checks a store: every line parses, validates ([`Task::validate`]) and ids
    /// increase; the manifest, when present, has this format and the right count.
    pub fn open(dir: &Path) -> Result<TaskStore, StoreError> {
        let path = dir.join(TASKS_FILE);
        let f = std::fs::File::open(&path).map_err(io(&path))?;
        let mut tasks: Vec<Task> = Vec::new();
        for (i, line) in BufReader::new(f).lines().enumerate() {
            let line_no = i + 1;
            let line = line.map_err(io(&path))?;
            if line.trim().is_empty() {
                continue;
            }
            let task: Task = serde_json::from_str(&line).map_err(|e| StoreError::Parse {
                path: path.clone(),
                line: line_no,
                message: e.to_string(),
            })?;
            task.validate()
                .map_err(|(field, expected)| StoreError::Invalid {
                    path: path.clone(),
                    line: line_no,
                    id: task.id,
                    field,
                    expected,
                })?;
            if let Some(prev) = tasks.last() {
                if task.id <= prev.id {
                    return Err(StoreError::Order {
                        path,
                        line: line_no,
                        id: task.id,
                        problem: "is not greater than the previous line's (ids increase)",
                    });
                }
            }
            tasks.push(task);
        }
        let mpath = dir.join(MANIFEST_FILE);
        let manifest = match std::fs::read_to_string(&mpath) {
            Ok(text) => {
                let m: Manifest =
                    serde_json::from_str(&text).map_err(|e| StoreError::Manifest {
                        path: mpath.clone(),
                        message: e.to_string(),
                    })?;
                if m.format != FORMAT {
                    return Err(StoreError::Manifest {
                        path: mpath,
                        message: format!("`format` must be \"{FORMAT}\" (got \"{}\")", m.format),
                    });
                }
                if m.count != tasks.len() as u64 {
                    return Err(StoreError::Manifest {
                        path: mpath,
                        message: format!(
                            "`count` is {} but {TASKS_FILE} has {} records",
                            m.count,
                            tasks.len()
                        ),
                    });
                }
                Some(m)
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => return Err(io(&mpath)(e)),
        };
        Ok(TaskStore {
            dir: dir.to_path_buf(),
            manifest,
            tasks,
        })
    }

    /// The task with this id.
    pub fn get(&self, id: u64) -> Option<&Task> {
        self.tasks
            .binary_search_by_key(&id, |t| t.id)
            .ok()
            .map(|i| &self.tasks[i])
    }
}
