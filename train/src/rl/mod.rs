//! RL post-training (ROCKET-3, issue 12): the pieces built so far.
//!
//! * [`gae`]: GAE over chains of consecutive fragments of one env.
//! * [`loss`]: the PPO clipped surrogate, value, KL-to-reference and entropy terms.
//! * [`normalize`]: the value head's EWMA normaliser.
//! * [`fragment`]: fragments (memory stored once per fragment) and the directory store.
//! * [`replay`]: the bounded replay with staleness and reuse limits.
//! * [`memory`]: policy memory between batched states and fragments.
//! * [`rollout`]: a worker's envs, batched inference, fragments.
//! * [`ppo`]: the learner: GAE, normalisers, tBPTT PPO with the KL anchor, guards.
//! * [`run`]: `rocket-train rl`, the one-machine loop with checkpoints and resume.
//! * [`net`]: the networked trainer and workers (NATS JetStream + an object store).
//! * [`replay_forward`]: a fragment's steps as model inputs, run in chunks from its memory.

pub mod fragment;
pub mod gae;
pub mod loss;
pub mod memory;
pub mod net;
pub mod normalize;
pub mod ppo;
pub mod replay;
pub mod replay_forward;
pub mod rollout;
pub mod run;
pub mod worker;
