//! An exported policy driven step by step as `edge-run` drives it: the previous executed action
//! fed back, `vision` then `step` on the `EdgeModel` graphs, seeded Gumbel-max sampling or
//! greedy decoding. One driver for every in-process user of the deployed artefact: `eval` of an
//! exported model, the DAgger learner of `expert --policy`, and the room's `room-demos
//! --policy` and `room-eval`.

use export::vpt::{self, AgentAction, EnvAction};
use runtime::policy::{EdgeModel, EpisodeState, Guidance, PolicyError};

pub struct EdgePolicy<'m> {
    model: &'m EdgeModel,
    state: EpisodeState,
    sampler: Option<vpt::Sampler>,
    prev: EnvAction,
    guidance: Option<Guidance>,
}

impl<'m> EdgePolicy<'m> {
    /// A driver with its own episode state (reused across episodes); greedy when `sampler`
    /// is `None`.
    pub fn new(model: &'m EdgeModel, sampler: Option<vpt::Sampler>) -> Result<Self, PolicyError> {
        Ok(EdgePolicy {
            model,
            state: model.new_state()?,
            sampler,
            prev: EnvAction::noop(),
            guidance: None,
        })
    }

    /// Adds classifier-free guidance at scale `k` (`None`: none, one step pass an action).
    pub fn with_guidance(mut self, k: Option<f32>) -> Result<Self, PolicyError> {
        self.guidance = k.map(|k| Guidance::new(self.model, k)).transpose()?;
        Ok(self)
    }

    /// Replaces the decoding (a sampler reseeded per episode, or greedy).
    pub fn set_sampler(&mut self, sampler: Option<vpt::Sampler>) {
        self.sampler = sampler;
    }

    /// Starts an episode: encodes the goal (`rgb`, `mask` at the model's size) and clears the
    /// memory and the previous action.
    pub fn begin(&mut self, rgb: &[u8], mask: &[u8], obj_id: i64) -> Result<(), PolicyError> {
        self.model
            .begin_episode(&mut self.state, rgb, mask, obj_id)?;
        if let Some(g) = self.guidance.as_mut() {
            g.begin(self.model)?;
        }
        self.prev = EnvAction::noop();
        Ok(())
    }

    /// The policy's action on `frame` (S×S×3). Call [`Self::executed`] with what actually
    /// ran before the next frame.
    pub fn decide(&mut self, frame: &[u8]) -> Result<AgentAction, PolicyError> {
        let (b, c) = (self.prev.binary_values(), self.prev.camera);
        self.state.set_prev_action(&b, c);
        self.model.vision(&mut self.state, frame)?;
        if let Some(g) = self.guidance.as_mut() {
            g.follow(&self.state, &b, c)?;
        }
        let o = self.model.step(&mut self.state)?;
        let (bl, cl) = match self.guidance.as_mut() {
            Some(g) => g.mix(self.model, &o)?,
            None => (o.buttons_logp, o.camera_logp),
        };
        Ok(match self.sampler.as_mut() {
            Some(s) => s.sample(bl, cl),
            None => vpt::greedy(bl, cl),
        })
    }

    /// Records the action that ran (the next step's previous action) and returns it as an env
    /// action.
    pub fn executed(&mut self, a: &AgentAction) -> EnvAction {
        self.prev = vpt::agent_to_env(a);
        self.prev
    }

    /// [`Self::decide`], then that action runs: it becomes the previous action.
    pub fn act(&mut self, frame: &[u8]) -> Result<EnvAction, PolicyError> {
        let a = self.decide(frame)?;
        Ok(self.executed(&a))
    }
}
