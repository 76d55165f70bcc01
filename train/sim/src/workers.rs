//! The worker threads behind [`crate::VecEnv`] and [`crate::pixel_env::PixelVecEnv`]: a
//! dedicated `rayon` pool, started once and reused every step (no thread start per step).
//! Results come back in input order whatever the scheduling, so stepping is as deterministic
//! as stepping the envs one by one.

use rayon::prelude::*;

#[derive(Debug)]
pub struct Workers {
    /// `None` with one thread (or if the OS refused threads): the calling thread does it all.
    pool: Option<rayon::ThreadPool>,
    threads: usize,
}

impl Workers {
    /// `threads` worker threads (at least 1).
    pub fn new(threads: usize) -> Workers {
        let threads = threads.max(1);
        let pool = (threads > 1)
            .then(|| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .thread_name(|i| format!("voxel-sim-{i}"))
                    .build()
                    .ok()
            })
            .flatten();
        Workers { pool, threads }
    }

    /// Worker threads asked for.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// `f(&mut items[i], &inputs[i])` for every `i`, across the pool; results in order.
    ///
    /// Panics if the lengths differ.
    pub fn map<T: Send, I: Sync, R: Send>(
        &self,
        items: &mut [T],
        inputs: &[I],
        f: impl Fn(&mut T, &I) -> R + Sync + Send,
    ) -> Vec<R> {
        assert_eq!(items.len(), inputs.len(), "one input per item");
        match &self.pool {
            Some(pool) => pool.install(|| {
                items
                    .par_iter_mut()
                    .zip(inputs.par_iter())
                    .map(|(t, i)| f(t, i))
                    .collect()
            }),
            None => items.iter_mut().zip(inputs).map(|(t, i)| f(t, i)).collect(),
        }
    }
}
