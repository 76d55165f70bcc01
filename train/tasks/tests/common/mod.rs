//! Shared helpers: small task stores synthesized once per test binary.
#![allow(dead_code)]
use rocket_tasks::{synthesize, Difficulty, Family, SynthConfig, Task};
use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

/// `count` tasks of one family (all difficulties) with seed `seed`, memoised.
pub fn family_tasks(family: Family, count: u64, seed: u64) -> Vec<Task> {
    tasks(&[(family, 1.0)], &Difficulty::ALL, count, seed)
}

pub fn tasks(
    mix: &[(Family, f64)],
    difficulties: &[Difficulty],
    count: u64,
    seed: u64,
) -> Vec<Task> {
    type Key = (String, u64, u64);
    static CACHE: OnceLock<Mutex<HashMap<Key, Vec<Task>>>> = OnceLock::new();
    let key = (format!("{mix:?}{difficulties:?}"), count, seed);
    let cache = CACHE.get_or_init(Default::default);
    if let Some(t) = cache.lock().unwrap().get(&key) {
        return t.clone();
    }
    let config = SynthConfig {
        seed,
        mix: mix.to_vec(),
        difficulties: difficulties.to_vec(),
        ..SynthConfig::default()
    };
    let (t, _) = synthesize(&config, count, 2, &()).expect("synthesis");
    cache.lock().unwrap().insert(key, t.clone());
    t
}
