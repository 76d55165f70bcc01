//! An exported policy driven step by step as `edge-run` drives it: the previous executed action
//! fed back, `vision` then `step` on the `EdgeModel` graphs, seeded Gumbel-max sampling or
//! greedy decoding. One driver for every in-process user of the deployed artefact: `eval` of an
//! exported model, the DAgger learner of `expert --policy`, and the room's `room-demos
//! --policy` and `room-eval`.

use export::vpt::{self, AgentAction, EnvAction};
use runtime::policy::{EdgeModel, EpisodeState, PolicyError};

pub struct EdgePolicy<'m> {
    model: &'m EdgeModel,
    state: EpisodeState,
    sampler: Option<vpt::Sampler>,
    prev: EnvAction,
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
        })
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
        self.prev = EnvAction::noop();
        Ok(())
    }

    /// The policy's action on `frame` (S×S×3). Call [`Self::executed`] with what actually
    /// ran before the next frame.
    pub fn decide(&mut self, frame: &[u8]) -> Result<AgentAction, PolicyError> {
        let (b, c) = (self.prev.binary_values(), self.prev.camera);
        self.state.set_prev_action(&b, c);
        self.model.vision(&mut self.state, frame)?;
        let o = self.model.step(&mut self.state)?;
        Ok(match self.sampler.as_mut() {
            Some(s) => s.sample(o.buttons_logp, o.camera_logp),
            None => vpt::greedy(o.buttons_logp, o.camera_logp),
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
