//! Envs that return pixels: [`PixelEnv`] is an [`Env`] with its own [`Renderer`], whose
//! `reset`/`step` return the observation (RGB of the world, mobs and arrows, and the
//! instance-ID buffer when asked) with the step result; [`PixelVecEnv`] steps and renders many of them across threads and can pack
//! the frames into one `N × H × W × 3` batch for the policy.
//!
//! The camera is [`Camera::minerl`]: the 640×360, 70°-vertical MineRL view drawn directly at
//! the requested size (224×224 equals the resized 640×360 frame). Frames are rendered into
//! buffers owned by the env and handed out as borrows: rendering allocates nothing once the
//! renderer is warm (the step's `Info` still carries owned events and an inventory summary).

use crate::env::{Env, EnvConfig, Info, StepResult};
use crate::render::{Camera, Renderer, View};
use crate::workers::Workers;
use crate::Action;

/// What each observation holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ObsConfig {
    pub width: usize,
    pub height: usize,
    /// Also return the instance-ID buffer (it is drawn in the same pass either way).
    pub ids: bool,
}

impl Default for ObsConfig {
    /// 224×224 RGB, the policy's input size.
    fn default() -> Self {
        ObsConfig {
            width: 224,
            height: 224,
            ids: false,
        }
    }
}

/// One frame: `rgb` is `height × width × 3` (row-major, top row first), `ids` is
/// `height × width` (see [`crate::render::PixelId`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obs<'a> {
    pub width: usize,
    pub height: usize,
    pub rgb: &'a [u8],
    pub ids: Option<&'a [u32]>,
}

/// An [`Env`] that renders the player's view after every reset and step.
#[derive(Debug)]
pub struct PixelEnv {
    pub env: Env,
    pub renderer: Renderer,
    obs: ObsConfig,
    rgb: Vec<u8>,
    ids: Vec<u32>,
}

impl PixelEnv {
    /// Builds the env (which resets it) and renders the first frame.
    pub fn new(seed: u64, config: EnvConfig, obs: ObsConfig) -> Self {
        let n = obs.width * obs.height;
        let mut e = PixelEnv {
            env: Env::new(seed, config),
            renderer: Renderer::new(Camera::minerl(obs.width, obs.height)),
            obs,
            rgb: vec![0; 3 * n],
            ids: vec![0; n],
        };
        e.render();
        e
    }

    fn render(&mut self) {
        let view = View::of_body(&self.env.player.body);
        self.renderer.render_with_arrows(
            &self.env.world,
            &view,
            &self.env.mobs,
            &self.env.projectiles,
            &mut self.rgb,
            &mut self.ids,
        );
    }

    /// The frame of the current state.
    pub fn obs(&self) -> Obs<'_> {
        Obs {
            width: self.obs.width,
            height: self.obs.height,
            rgb: &self.rgb,
            ids: self.obs.ids.then_some(&self.ids[..]),
        }
    }

    pub fn reset(&mut self) -> (Obs<'_>, Info) {
        let info = self.env.reset();
        self.render();
        (self.obs(), info)
    }

    /// [`Env::reset_seed`], then renders.
    pub fn reset_seed(&mut self, seed: u64) -> (Obs<'_>, Info) {
        let info = self.env.reset_seed(seed);
        self.render();
        (self.obs(), info)
    }

    /// [`Env::reset_blank`] with `seed`, then `setup` builds the scene (teleport, setblock,
    /// summon, give…), then the first frame is rendered.
    pub fn reset_with<F: FnOnce(&mut Env) -> R, R>(&mut self, seed: u64, setup: F) -> R {
        self.env.reset_blank(seed);
        let r = setup(&mut self.env);
        self.render();
        r
    }

    pub fn step(&mut self, a: &Action) -> (Obs<'_>, StepResult) {
        let r = self.env.step(a);
        self.render();
        (self.obs(), r)
    }
}

/// Many [`PixelEnv`]s stepped and rendered in parallel on a persistent pool of worker
/// threads ([`crate::workers`]). Results come back in env order; envs are not auto-reset.
#[derive(Debug)]
pub struct PixelVecEnv {
    pub envs: Vec<PixelEnv>,
    workers: Workers,
}

impl PixelVecEnv {
    pub fn new(seeds: &[u64], config: EnvConfig, obs: ObsConfig, threads: usize) -> Self {
        PixelVecEnv {
            envs: seeds
                .iter()
                .map(|&s| PixelEnv::new(s, config, obs))
                .collect(),
            workers: Workers::new(threads),
        }
    }

    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Worker threads stepping and rendering the envs.
    pub fn threads(&self) -> usize {
        self.workers.threads()
    }

    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// Steps env `i` with `actions[i]` and renders it; the frames are then [`Self::obs`].
    ///
    /// Panics if `actions.len()` differs from the number of envs.
    pub fn step(&mut self, actions: &[Action]) -> Vec<StepResult> {
        assert_eq!(
            actions.len(),
            self.envs.len(),
            "PixelVecEnv::step: one action per env"
        );
        self.workers
            .map(&mut self.envs, actions, |e, a| e.step(a).1)
    }

    /// Resets env `i` (e.g. after it terminated) and renders it.
    pub fn reset_one(&mut self, i: usize) -> Info {
        self.envs[i].reset().1
    }

    pub fn obs(&self, i: usize) -> Obs<'_> {
        self.envs[i].obs()
    }

    /// Copies every env's RGB frame into `out` as one `N × H × W × 3` batch.
    ///
    /// Panics if `out.len()` is not `N·H·W·3`.
    pub fn batch_rgb(&self, out: &mut [u8]) {
        let frame = self.envs.first().map_or(0, |e| e.rgb.len());
        assert_eq!(
            out.len(),
            frame * self.envs.len(),
            "PixelVecEnv::batch_rgb: the batch buffer is N·H·W·3"
        );
        for (dst, e) in out.chunks_exact_mut(frame.max(1)).zip(&self.envs) {
            dst.copy_from_slice(&e.rgb);
        }
    }
}
