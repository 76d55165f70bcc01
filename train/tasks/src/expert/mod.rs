//! The scripted expert: a privileged controller that *walks*. It reads the simulator's state
//! (the world's blocks, the target's position, the player's pose and bow draw) and emits
//! ordinary VPT actions. Its demonstrations are what imitation learning learns from.
//!
//! * **Moving:** A* over the voxel grid ([`path`]): walking, diagonal steps, 1-block jumps,
//!   drops of up to 3 blocks, never into water, lava or cactus. The follower turns towards
//!   the next waypoints, walks (sprints on long straight runs), jumps onto higher cells and when
//!   stuck, and replans when stuck or off the path, and every few ticks for a moving target.
//! * **Looking:** camera turns towards the waypoint and, once there, onto the target. With
//!   [`ExpertConfig::gaze`] the camera instead stays on the target whenever it shows (or did
//!   within [`GAZE_MEMORY`] steps): the expert walks straight at it with the forward key where
//!   a straight walk reaches it ([`walkable_line`]), and otherwise walks the path with forward,
//!   strafe and back keys relative to the gaze, towards the farthest waypoint a straight line
//!   reaches.
//! * **Acting**, per family:
//!   * `approach`: stand near it, looking at it;
//!   * `break`: hold attack on the block, digging through terrain in the way;
//!   * `interact`: press use on the block;
//!   * `melee_hunt`: chase the mob and hit it at full charge;
//!   * `archery`: keep 4–8 blocks off, draw fully, aim with the arrow's ballistic drop and
//!     the mob's velocity as lead, release.
//! * **Exact targets:** every action goes through the VPT action space and back
//!   ([`canonical`]). Camera moves land on the 11×11 mu-law bin centres, and the buttons on
//!   one of the 8641 button classes. A behaviour-cloning target is then an exact class, and
//!   the simulator executes exactly what the label says.
//! * **Perturbations:** with probability ε per step the expert starts a burst of random VPT
//!   actions. The demonstration then visits states off the expert's own path, and the
//!   expert's recovery from them. Perturbed steps carry the expert's own action as their label
//!   ([`ExpertAction::label`]) and are marked.

pub mod path;

use crate::env::TaskEnv;
use crate::synth::look_at;
use crate::task::{Family, Target};
use crate::vpt::{from_env, to_env};
use export::vpt::{agent_to_env, env_to_agent, AgentAction, BUTTON_CLASSES, CAMERA_CLASSES};
use path::{feet_cell, find_path, Path, PathQuery};
use rocket_rng::Xoshiro256StarStar;
use voxel_sim::physics::{ray_aabb, raycast};
use voxel_sim::projectile::{ARROW_DRAG, ARROW_GRAVITY, BOW_SPEED};
use voxel_sim::{Action, Block};

/// Target pixels in the agent's frame that count as a sighting for [`ExpertConfig::search`]
/// by default ([`ExpertConfig::search_pixels`]).
pub const SEEN_PIXELS: usize = 2;

/// The yaw per search step (degrees): the largest camera bin, so a full turn takes 36 steps.
pub const SEARCH_YAW: f32 = 10.0;

/// Bow draw ticks the expert waits for (full power).
pub const FULL_DRAW: u32 = 20;

/// The expert's knobs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExpertConfig {
    /// Probability per step of starting a burst of random actions.
    pub epsilon: f64,
    /// Steps per burst.
    pub burst: u32,
    /// Seeds the perturbations.
    pub seed: u64,
    /// Observable search: until the target has shown in the agent's own frame (at least
    /// [`SEEN_PIXELS`] pixels of the id buffer), turn in place rather than walk the privileged
    /// path; after a full turn without a sighting, walk anyway. The demonstrations then only
    /// head for the target once the frames show it, which a policy without the simulator's
    /// state can imitate.
    pub search: bool,
    /// Target pixels (of the agent's id buffer, at the frame size) that end the search; a
    /// larger value makes the demonstrations head off only once the target is big enough for
    /// a low-resolution policy to see. Default [`SEEN_PIXELS`].
    pub search_pixels: usize,
    /// Gaze-locked walking: while the target shows in the agent's frame (or did within
    /// [`GAZE_MEMORY`] steps), the camera stays on the target and the path is walked with the
    /// movement keys relative to the gaze (forward, strafe, back and their diagonals) instead
    /// of turning the view towards each waypoint; where a straight walk reaches the target it
    /// is just the forward key. The camera label is then a function of where the target sits
    /// in the frame, which a policy sees, and the target stays in view while the expert walks
    /// to it.
    pub gaze: bool,
}

/// Steps after the target was last in the agent's frame that a gaze-locked expert
/// ([`ExpertConfig::gaze`]) keeps looking at it (it may hide behind a trunk for a moment).
pub const GAZE_MEMORY: u64 = 20;

impl Default for ExpertConfig {
    fn default() -> Self {
        ExpertConfig {
            epsilon: 0.0,
            burst: 4,
            seed: 0,
            search: false,
            search_pixels: SEEN_PIXELS,
            gaze: false,
        }
    }
}

/// One step of the expert.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExpertAction {
    /// What to execute: the expert's action, or a random one during a perturbation burst.
    pub executed: Action,
    /// The expert's own action in this state (the behaviour-cloning target).
    pub label: Action,
    pub perturbed: bool,
}

/// An action through the VPT action space and back: the camera on bin centres, the buttons
/// on a button class. Idempotent.
pub fn canonical(a: &Action) -> Action {
    from_env(&agent_to_env(&env_to_agent(&to_env(a))))
}

/// The VPT classes of an action: (button class, camera class).
pub fn classes(a: &Action) -> AgentAction {
    env_to_agent(&to_env(a))
}

/// The walking, aiming controller (see the module docs). One per episode; `reset` between.
#[derive(Debug, Clone)]
pub struct Expert {
    cfg: ExpertConfig,
    rng: Xoshiro256StarStar,
    path: Option<Path>,
    /// Index of the next waypoint.
    next: usize,
    /// Ticks until a planned replan (moving targets).
    replan_in: u32,
    stuck: u32,
    last_pos: [f64; 3],
    burst_left: u32,
    burst_action: Action,
    t: u64,
    /// The archery ring was tried and gave no clear shot: walk in closer.
    close_in: bool,
    /// The search is over: the target was seen (or a full turn did not show it).
    seen: bool,
    /// Degrees turned searching so far.
    searched: f32,
    /// The step at which the target last showed in the agent's frame (gaze mode).
    last_seen: Option<u64>,
}

/// What [`Expert::follow`] found of the waypoint it walks to: whether the path runs level for
/// the next six cells (sprint), and whether the waypoint is a step up within reach (jump).
#[derive(Clone, Copy, Debug)]
struct Waypoint {
    straight: bool,
    up_close: bool,
}

/// Whether a body walks from `a` to `b` in a straight line starting on level `y`: sampled
/// every 0.2 blocks, the cell under the line is standable at most one level up or
/// [`path::MAX_DROP`] down from the last sample's (a step or a drop the walk takes), with the
/// cells of the body's footprint (half-width 0.3) free at head height there (no trunk or
/// wall brushed; a corner over a step of the ground is walked past).
fn walkable_line(w: &mut voxel_sim::World, a: [f64; 3], b: [f64; 3], y: i32) -> bool {
    let (dx, dz) = (b[0] - a[0], b[2] - a[2]);
    let n = ((dx * dx + dz * dz).sqrt() / 0.2).ceil().max(1.0) as usize;
    let mut level = y;
    for i in 0..=n {
        let t = i as f64 / n as f64;
        let (x, z) = (a[0] + t * dx, a[2] + t * dz);
        let (cx, cz) = (x.floor() as i32, z.floor() as i32);
        let Some(l) = [0, 1]
            .into_iter()
            .chain((1..=path::MAX_DROP).map(|d| -d))
            .map(|d| level + d)
            .find(|&l| path::standable(w, cx, l, cz))
        else {
            return false;
        };
        level = l;
        let free = [(-0.3, -0.3), (-0.3, 0.3), (0.3, -0.3), (0.3, 0.3)]
            .iter()
            .all(|(ox, oz)| {
                let (fx, fz) = ((x + ox).floor() as i32, (z + oz).floor() as i32);
                path::passable(w.get(fx, l + 1, fz))
            });
        if !free {
            return false;
        }
    }
    true
}

/// Whether the ground 0.9 blocks along `heading` (degrees) from `pos` is a step up from
/// level `y`: standable one level higher and not at `y`.
fn step_up_ahead(w: &mut voxel_sim::World, pos: [f64; 3], heading: f64, y: i32) -> bool {
    let (x, z) = cell_ahead(pos, heading);
    !path::standable(w, x, y, z) && path::standable(w, x, y + 1, z)
}

/// The (x, z) cell 0.9 blocks from `pos` along `heading` (degrees, the body's yaw convention):
/// where the next step lands.
fn cell_ahead(pos: [f64; 3], heading: f64) -> (i32, i32) {
    let h = heading.to_radians();
    (
        (pos[0] - h.sin() * 0.9).floor() as i32,
        (pos[2] + h.cos() * 0.9).floor() as i32,
    )
}

/// The movement keys that walk towards `rel` degrees off the gaze (positive: to the right),
/// in eight 45° sectors: forward, forward+right, right, back+right, back, and to the left.
fn gaze_keys(rel: f64, a: &mut Action) {
    let r = rel.abs();
    a.forward = r <= 67.5;
    a.back = r > 112.5;
    let side = r > 22.5 && r <= 157.5;
    a.right = side && rel > 0.0;
    a.left = side && rel < 0.0;
}

/// The direction (degrees off the body's yaw, positive to the right) the movement keys of
/// `a` push in, if any.
fn move_heading(a: &Action) -> Option<f64> {
    let f = a.forward as i32 - a.back as i32;
    let r = a.right as i32 - a.left as i32;
    if f == 0 && r == 0 {
        return None;
    }
    Some((r as f64).atan2(f as f64).to_degrees())
}

/// Where the target is now: a block's centre, or a mob's body at 60% of its height (arrows
/// and hits land on the body); its cell for block targets.
fn target_now(env: &TaskEnv) -> Option<([f64; 3], Option<[i32; 3]>)> {
    crate::cheat::target_at(env, 0.6)
}

fn wrap180(d: f64) -> f64 {
    (d + 180.0).rem_euclid(360.0) - 180.0
}

fn horizontal(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

impl Expert {
    pub fn new(cfg: ExpertConfig) -> Self {
        Expert {
            cfg,
            rng: Xoshiro256StarStar::new(cfg.seed),
            path: None,
            next: 0,
            replan_in: 0,
            stuck: 0,
            last_pos: [0.0; 3],
            burst_left: 0,
            burst_action: Action::noop(),
            t: 0,
            close_in: false,
            seen: !cfg.search,
            searched: 0.0,
            last_seen: None,
        }
    }

    /// Forget the episode (call after `TaskEnv::reset`); the perturbation stream goes on.
    pub fn reset(&mut self) {
        let (cfg, rng) = (self.cfg, self.rng.clone());
        *self = Expert::new(cfg);
        self.rng = rng;
    }

    /// The path being followed, if any.
    pub fn path(&self) -> Option<&Path> {
        self.path.as_ref()
    }

    /// The next action for the env's current state.
    pub fn act(&mut self, env: &mut TaskEnv) -> ExpertAction {
        let label = canonical(&self.expert_action(env));
        self.t += 1;
        if self.burst_left == 0 && self.cfg.epsilon > 0.0 && self.rng.next_f64() < self.cfg.epsilon
        {
            self.burst_left = self.cfg.burst.max(1);
            self.burst_action = self.random_action();
        }
        if self.burst_left > 0 {
            self.burst_left -= 1;
            if self.burst_left == 0 {
                // Recover from wherever the burst left us.
                self.path = None;
            }
            return ExpertAction {
                executed: self.burst_action,
                label,
                perturbed: true,
            };
        }
        ExpertAction {
            executed: label,
            label,
            perturbed: false,
        }
    }

    /// A uniformly random VPT action (button class and camera class), as executed.
    fn random_action(&mut self) -> Action {
        let a = AgentAction {
            buttons: self.rng.below(BUTTON_CLASSES as u64 - 1) as u16,
            camera: self.rng.below(CAMERA_CLASSES as u64) as u8,
        };
        let mut act = from_env(&agent_to_env(&a));
        // Inventory and dropping are not what a perturbation should explore.
        act.inventory = false;
        act.drop = false;
        act.hotbar = [false; 9];
        canonical(&act)
    }

    fn expert_action(&mut self, env: &mut TaskEnv) -> Action {
        let Some(task) = env.task() else {
            return Action::noop();
        };
        let family = task.family;
        let Some((mut aim, mut cell)) = target_now(env) else {
            return Action::noop(); // a mob target that died another way
        };
        // With a bow, a hostile that closes in is shot first: wolves and rabbits cannot be
        // hunted with a spider at one's heels.
        let mut aim_vel = None;
        if family == Family::Archery {
            let eye = env.env().player.eye();
            if let Some((feet, height, v)) = threat(env, THREAT_RADIUS) {
                if let Some(p) = clear_point(env, eye, feet, height) {
                    (aim, cell, aim_vel) = (p, None, Some(v));
                    self.seen = true;
                }
            }
            if aim_vel.is_none() {
                // The body's centre hidden by a bump or a fence: its top or bottom may show.
                if let Some(Target::Mob { uid, .. }) = env.task().map(|t| t.target) {
                    if let Some((feet, height)) =
                        env.env().mob(uid).map(|m| (m.body.pos, m.body.height))
                    {
                        if let Some(p) = clear_point(env, eye, feet, height) {
                            aim = p;
                        }
                    }
                }
            }
        }
        // The target's pixels in the frame, counted only where something reads them.
        let pixels = if self.cfg.gaze || !self.seen {
            env.target_pixels()
        } else {
            0
        };
        if self.cfg.gaze && pixels > 0 {
            self.last_seen = Some(self.t);
        }
        if !self.seen {
            if pixels >= self.cfg.search_pixels.max(1) || self.searched >= 360.0 {
                self.seen = true;
            } else {
                let pitch = env.env().player.body.pitch;
                let mut a = Action::noop();
                a.camera = [(-pitch).clamp(-10.0, 10.0) as f32, SEARCH_YAW];
                let a = canonical(&a);
                self.searched += a.camera[1].abs();
                return a;
            }
        }
        let body = env.env().player.body;
        let eye = env.env().player.eye();
        let dist = horizontal(eye, aim);
        let moving_target = cell.is_none();

        // Goal region of the path: within reach of the target, measured from the eye (the
        // approach rule is 2.5 blocks to the box, block reach 4.5, entity reach 3), or for a
        // bow a ring 4–8 blocks out.
        let (radius, min_radius, from_eye) = match family {
            Family::Approach => (2.4, 0.0, true),
            Family::Break | Family::Interact => (3.8, 0.0, true),
            Family::MeleeHunt => (2.4, 0.0, true),
            Family::Archery if self.close_in => (3.5, 0.0, false),
            Family::Archery => (8.0, 4.0, false),
        };
        let feet = feet_cell(&mut env.env_mut().world, body.pos);
        let mut q = PathQuery::new(aim, radius);
        q.min_radius = min_radius;
        q.from_eye = from_eye;
        q.max_dy = 5.0;
        q.line_of_sight = family == Family::Archery;
        let mut arrived = q.is_goal(&mut env.env_mut().world, feet);
        if family == Family::Archery
            && !arrived
            && (dist <= SHOOT_RANGE || aim_vel.is_some())
            && clear_shot(env, eye, aim)
        {
            // In range with a clear line: shoot from here (backing off a near mob) rather than
            // walk to the ring with a hostile chasing.
            arrived = true;
        }

        // Replanning.
        let moved = horizontal(body.pos, self.last_pos);
        self.stuck = if moved < 0.02 { self.stuck + 1 } else { 0 };
        self.last_pos = body.pos;
        if self.replan_in > 0 {
            self.replan_in -= 1;
        }
        let off_path = self.path.as_ref().is_some_and(|p| {
            let lo = self.next.saturating_sub(2);
            let hi = (self.next + 2).min(p.cells.len());
            !p.cells[lo..hi]
                .iter()
                .any(|c| (c[0] - feet[0]).abs() <= 1 && (c[2] - feet[2]).abs() <= 1)
        });
        let target_moved = moving_target
            && self.path.as_ref().is_some_and(|p| {
                let end = p.cells[p.cells.len() - 1];
                let end = [end[0] as f64 + 0.5, end[1] as f64, end[2] as f64 + 0.5];
                horizontal(end, aim) > radius + 1.5
            });
        if !arrived
            && (self.path.is_none()
                || off_path
                || self.stuck > 20
                || (moving_target && self.replan_in == 0 && target_moved))
        {
            let path = find_path(&mut env.env_mut().world, feet, &q);
            if family == Family::Archery && !path.reaches_goal && !self.close_in {
                // No spot in the ring sees the target: try closer in next tick.
                self.close_in = true;
                self.path = None;
                return Action::noop();
            }
            self.path = Some(path);
            self.next = 1;
            self.replan_in = 10;
            if self.stuck > 20 {
                self.stuck = 0;
            }
        }

        // Engage once in the goal region (or when the path has nothing left to give).
        let path_done = self
            .path
            .as_ref()
            .is_none_or(|p| self.next >= p.cells.len());
        let engage = arrived || path_done;
        let mut a = Action::noop();
        let look = turn_towards(&body, eye, self.aim_point(env, family, aim, aim_vel, eye));
        if engage {
            // Look at the target (for a bow, where the arrow must go).
            a.camera = look;
        } else {
            // Yaw where we walk (`follow`); pitch at the target when it is near, else level.
            let way = self.follow(env, feet, &mut a);
            a.camera[0] = if dist < 8.0 {
                look[0]
            } else {
                (-body.pitch).clamp(-10.0, 10.0) as f32
            };
            let gazing = self.cfg.gaze
                && self
                    .last_seen
                    .is_some_and(|s| self.t.saturating_sub(s) <= GAZE_MEMORY);
            if let (true, Some(way)) = (gazing, way) {
                // Keep the camera on the target. Where a straight walk reaches it, walk
                // straight at it (forward, the view on the target: visual servoing); else walk
                // the path with keys relative to the gaze.
                a.camera = look;
                let (target_yaw, _) = look_at(body.pos, aim);
                let short = (dist - 1.5).max(0.0) / dist.max(1e-6);
                let stop = [
                    body.pos[0] + (aim[0] - body.pos[0]) * short,
                    body.pos[1],
                    body.pos[2] + (aim[2] - body.pos[2]) * short,
                ];
                let w = &mut env.env_mut().world;
                let direct = walkable_line(w, body.pos, stop, feet[1]);
                let heading = if direct {
                    target_yaw
                } else {
                    self.ahead_yaw(w, body.pos, feet[1]).unwrap_or(target_yaw)
                };
                let rel = wrap180(heading - body.yaw);
                gaze_keys(rel, &mut a);
                let straight = if direct { dist > 6.0 } else { way.straight };
                a.sprint = a.forward && !a.left && !a.right && straight && rel.abs() < 8.0;
                let moving = a.forward || a.back || a.left || a.right;
                let up = if direct {
                    step_up_ahead(w, body.pos, heading, feet[1])
                } else {
                    way.up_close
                };
                a.jump = body.on_ground && (up || (moving && self.stuck > 4));
            }
        }
        if engage && !arrived {
            // The path ends short of the goal (the target is buried, or walled off): push
            // straight at it, digging through what the crosshair meets, and replan now and
            // then as the terrain opens up.
            self.push_through(env, &mut a);
        } else if engage {
            self.engage(env, family, aim, cell, eye, dist, &mut a);
        }
        if self.cfg.gaze {
            // Any key may move a gaze-locked expert: check where they push.
            if let Some(h) = move_heading(&a) {
                if !engage_path_safe(env, body.yaw + h) {
                    (a.forward, a.back, a.left, a.right) = (false, false, false, false);
                    (a.sprint, a.jump) = (false, false);
                }
            }
        } else if (a.forward || a.sprint) && !engage_path_safe(env, body.yaw) {
            // Off the path, walking straight: never into lava, water or a deep drop.
            a.forward = false;
            a.sprint = false;
            a.jump = false;
        }
        a
    }

    fn push_through(&mut self, env: &mut TaskEnv, a: &mut Action) {
        let player = env.env().player.clone();
        let blocked = player.target(&mut env.env_mut().world).is_some();
        a.attack = blocked;
        a.forward = a.camera[1].abs() < 10.0;
        a.jump = player.body.on_ground && self.stuck > 4 && !blocked;
        if self.t % 20 == 0 {
            self.path = None;
        }
    }

    /// Walk the path: turn towards a waypoint a little ahead, walk when facing it, jump onto
    /// higher cells and when stuck.
    fn follow(&mut self, env: &mut TaskEnv, feet: [i32; 3], a: &mut Action) -> Option<Waypoint> {
        let p = self.path.as_ref()?;
        let body = &env.env().player.body;
        let centre = |c: [i32; 3]| [c[0] as f64 + 0.5, c[1] as f64, c[2] as f64 + 0.5];
        // Waypoints reached: the feet are on one of the next few cells.
        for j in self.next..(self.next + 4).min(p.cells.len()) {
            if p.cells[j] == feet {
                self.next = j + 1;
            }
        }
        // Or passed: nearer to the following waypoint than the current one is (a diagonal
        // cut through a neighbouring cell, a jump landing past it).
        while self.next + 1 < p.cells.len() {
            let (c, n) = (centre(p.cells[self.next]), centre(p.cells[self.next + 1]));
            let level = p.cells[self.next][1] == feet[1];
            if level
                && (horizontal(body.pos, c) < 0.45 || horizontal(body.pos, n) < horizontal(c, n))
            {
                self.next += 1;
            } else {
                break;
            }
        }
        if self.next >= p.cells.len() {
            return None;
        }
        let wp = p.cells[self.next];
        let centre = centre(wp);
        let (yaw, _) = look_at(body.pos, centre);
        let err = wrap180(yaw - body.yaw);
        a.camera[1] = err.clamp(-10.0, 10.0) as f32;
        a.forward = err.abs() < 35.0;
        let straight_ahead = p.cells[self.next..].iter().take(6).all(|c| c[1] == feet[1])
            && p.cells.len() - self.next > 5;
        a.sprint = a.forward && err.abs() < 8.0 && straight_ahead;
        let up = wp[1] > feet[1];
        let close = horizontal(body.pos, centre) < 1.5;
        a.jump = body.on_ground && ((up && close) || (a.forward && self.stuck > 4));
        Some(Waypoint {
            straight: straight_ahead,
            up_close: up && close,
        })
    }

    /// A steadier heading along the path for keys that do not turn the view: the yaw from
    /// `pos` to the farthest of the next dozen waypoints that a straight walk from level
    /// `level` reaches ([`walkable_line`]), which pulls the 8-connected grid's zigzag and
    /// diagonal detours straight. `None` past the path's end.
    fn ahead_yaw(&self, w: &mut voxel_sim::World, pos: [f64; 3], level: i32) -> Option<f64> {
        let p = self.path.as_ref()?;
        if self.next >= p.cells.len() {
            return None;
        }
        let centre = |c: [i32; 3]| [c[0] as f64 + 0.5, c[1] as f64, c[2] as f64 + 0.5];
        let far = (self.next + 1..(self.next + 12).min(p.cells.len()))
            .filter(|&k| walkable_line(w, pos, centre(p.cells[k]), level))
            .last()
            .unwrap_or(self.next);
        Some(look_at(pos, centre(p.cells[far])).0)
    }

    /// Where to point the crosshair: the target, or for a bow the elevation that lands the
    /// arrow on the target's predicted position.
    /// Where to point: the target itself, or for a bow the launch direction that lands on
    /// it, led by `vel` (default: the task target's velocity).
    fn aim_point(
        &self,
        env: &TaskEnv,
        family: Family,
        aim: [f64; 3],
        vel: Option<[f64; 3]>,
        eye: [f64; 3],
    ) -> [f64; 3] {
        if family != Family::Archery {
            return aim;
        }
        let vel = vel
            .or_else(|| match env.task().map(|t| t.target) {
                Some(Target::Mob { uid, .. }) => env.env().mob(uid).map(|m| m.body.vel),
                _ => None,
            })
            .unwrap_or([0.0; 3]);
        let d = horizontal(eye, aim);
        let ticks = (d / BOW_SPEED).ceil();
        let lead = [aim[0] + vel[0] * ticks, aim[1], aim[2] + vel[2] * ticks];
        let pitch = ballistic_pitch(eye, lead);
        // A point along the launch direction at the target's distance.
        let dx = lead[0] - eye[0];
        let dz = lead[2] - eye[2];
        let h = (dx * dx + dz * dz).sqrt().max(1e-6);
        [lead[0], eye[1] + h * (-pitch).to_radians().tan(), lead[2]]
    }

    #[allow(clippy::too_many_arguments)]
    fn engage(
        &mut self,
        env: &mut TaskEnv,
        family: Family,
        aim: [f64; 3],
        cell: Option<[i32; 3]>,
        eye: [f64; 3],
        dist: f64,
        a: &mut Action,
    ) {
        let player = env.env().player.clone();
        let look = player.body.look_dir();
        match family {
            Family::Approach => {
                // Close the last bit while facing it.
                a.forward = dist > 1.6 && a.camera[1].abs() < 10.0;
            }
            Family::Break => {
                // Hold attack on whatever the crosshair meets on the way: the target, or the
                // terrain in front of it.
                a.attack = crosshair_near(env, cell) || dist < 4.0;
                a.forward = dist > 3.5 && a.camera[1].abs() < 10.0;
            }
            Family::Interact => {
                let on_target = player
                    .target(&mut env.env_mut().world)
                    .is_some_and(|h| Some(h.pos) == cell);
                if on_target {
                    a.use_ = self.t % 2 == 0;
                } else {
                    // Something is in the way: dig it out.
                    a.attack = true;
                }
                a.forward = dist > 3.5 && a.camera[1].abs() < 10.0;
            }
            Family::MeleeHunt => {
                let hit = mob_under_crosshair(env, eye, look, 3.0);
                a.attack = hit && self.t % 2 == 0;
                a.forward = dist > 2.0 && a.camera[1].abs() < 10.0;
                a.sprint = a.forward && dist > 4.0;
                a.jump = a.forward && env.env().player.body.on_ground && self.stuck > 4;
            }
            Family::Archery => {
                let clear = clear_shot(env, eye, aim);
                if !clear {
                    // The cell saw it, the eye does not quite: step towards it.
                    a.forward = a.camera[1].abs() < 10.0;
                }
                let drawn = env.env().player.bow_draw;
                // On target when the aim error is within 0.12 blocks at the mob (well inside
                // its 0.3-block half-width): near mobs forgive more, so a close one that dodges
                // about is still shot rather than tracked until it strikes.
                let tol = (0.12 / dist.max(0.5)).atan().to_degrees().clamp(0.7, 3.0) as f32;
                let aimed = a.camera[0].abs() < tol && a.camera[1].abs() < tol;
                // Hold use until fully drawn and aimed, then release for a tick.
                a.use_ = !(drawn >= FULL_DRAW && aimed && clear);
                if dist < 4.0 {
                    a.back = true;
                }
            }
        }
    }
}

/// The farthest (horizontal blocks) the archer shoots from when it has a clear line; beyond,
/// it walks to the 4–8-block ring.
pub const SHOOT_RANGE: f64 = 20.0;

/// How near (horizontal blocks) a hostile that is not the target must come before an archer
/// shoots it first.
pub const THREAT_RADIUS: f64 = 7.0;

/// The first point of a mob's body (60%, 85%, 35% of its height above `feet`) the eye has
/// a clear line to.
fn clear_point(env: &mut TaskEnv, eye: [f64; 3], feet: [f64; 3], height: f64) -> Option<[f64; 3]> {
    [0.6, 0.85, 0.35]
        .into_iter()
        .map(|f| [feet[0], feet[1] + height * f, feet[2]])
        .find(|&p| clear_shot(env, eye, p))
}

/// The nearest hostile mob other than the task's target within `r` blocks: its feet, height
/// and velocity.
fn threat(env: &TaskEnv, r: f64) -> Option<([f64; 3], f64, [f64; 3])> {
    let target = match env.task()?.target {
        Target::Mob { uid, .. } => Some(uid),
        Target::Block { .. } => None,
    };
    let e = env.env();
    let me = e.player.body.pos;
    e.mobs
        .iter()
        .filter(|m| m.kind.is_hostile() && Some(m.uid) != target && m.health > 0.0)
        .map(|m| (horizontal(m.body.pos, me), m))
        .filter(|(d, _)| *d <= r)
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, m)| (m.body.pos, m.body.height, m.body.vel))
}

/// Whether a step along `heading` (degrees, the body's yaw convention) lands on safe ground:
/// a standable cell at the feet's level, one up, or at most [`path::MAX_DROP`] down, with no
/// liquid on the way.
fn engage_path_safe(env: &mut TaskEnv, heading: f64) -> bool {
    let b = env.env().player.body;
    let (x, z) = cell_ahead(b.pos, heading);
    let y = (b.pos[1] + 1e-3).floor() as i32;
    let w = &mut env.env_mut().world;
    if [x, z] == [b.pos[0].floor() as i32, b.pos[2].floor() as i32] {
        return true;
    }
    for dy in [0, 1] {
        if path::standable(w, x, y + dy, z) {
            return true;
        }
    }
    if !path::passable(w.get(x, y + 1, z)) {
        return true; // a wall: walking into it is harmless
    }
    for drop in 0..=path::MAX_DROP {
        let b = w.get(x, y - drop, z);
        if b.is_liquid() || b == Block::Cactus {
            return false;
        }
        if drop > 0 && path::standable(w, x, y - drop, z) {
            return true;
        }
        if !path::passable(b) {
            return drop == 0; // solid at feet level ahead: a step up or a wall
        }
    }
    false
}

/// The camera action (quantized later) that turns from the body's pose towards `p`, each
/// axis capped at the VPT range of ±10°.
fn turn_towards(body: &voxel_sim::physics::Body, eye: [f64; 3], p: [f64; 3]) -> [f32; 2] {
    let (yaw, pitch) = look_at(eye, p);
    let dyaw = wrap180(yaw - body.yaw);
    let dpitch = pitch - body.pitch;
    [
        dpitch.clamp(-10.0, 10.0) as f32,
        dyaw.clamp(-10.0, 10.0) as f32,
    ]
}

/// Whether the crosshair's block is the target or a block within a cell of the line to it.
fn crosshair_near(env: &mut TaskEnv, cell: Option<[i32; 3]>) -> bool {
    let hit = {
        let player = env.env().player.clone();
        player.target(&mut env.env_mut().world)
    };
    match (hit, cell) {
        (Some(h), Some(c)) => h.pos == c || (0..3).all(|i| (h.pos[i] - c[i]).abs() <= 3),
        _ => false,
    }
}

/// Whether a ray from `eye` along `look` meets the target mob within `reach`, before any block.
fn mob_under_crosshair(env: &mut TaskEnv, eye: [f64; 3], look: [f64; 3], reach: f64) -> bool {
    let Some(Target::Mob { uid, .. }) = env.task().map(|t| t.target) else {
        return false;
    };
    let Some(m) = env.env().mob(uid) else {
        return false;
    };
    let Some(t) = ray_aabb(eye, look, &m.body.aabb(), reach) else {
        return false;
    };
    let block = raycast(&mut env.env_mut().world, eye, look, t, Block::is_solid);
    block.is_none()
}

/// Whether the straight line from `eye` to `p` is free of solid blocks.
fn clear_shot(env: &mut TaskEnv, eye: [f64; 3], p: [f64; 3]) -> bool {
    path::sees(&mut env.env_mut().world, eye, p)
}

/// The launch pitch (degrees, + = down, as the player's) at which a full-power arrow from
/// `eye` passes through `p`: bisection on the simulated flight (the simulator's own drag and
/// gravity per tick; no inaccuracy).
pub fn ballistic_pitch(eye: [f64; 3], p: [f64; 3]) -> f64 {
    let dx = p[0] - eye[0];
    let dz = p[2] - eye[2];
    let d = (dx * dx + dz * dz).sqrt();
    let dy = p[1] - (eye[1] - 0.1);
    // Height of the arrow when it has flown d horizontally, for elevation `e` (rad, + = up).
    let height_at = |e: f64| -> f64 {
        let (mut x, mut y) = (0.0, 0.0);
        let (mut vx, mut vy) = (BOW_SPEED * e.cos(), BOW_SPEED * e.sin());
        for _ in 0..200 {
            if x + vx >= d {
                let f = (d - x) / vx.max(1e-9);
                return y + vy * f;
            }
            x += vx;
            y += vy;
            vx *= ARROW_DRAG;
            vy = vy * ARROW_DRAG - ARROW_GRAVITY;
        }
        f64::NEG_INFINITY
    };
    let (mut lo, mut hi) = ((-45f64).to_radians(), 45f64.to_radians());
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if height_at(mid) < dy {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    -(0.5 * (lo + hi)).to_degrees()
}

/// How one expert episode went.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Episode {
    pub success: bool,
    /// Steps taken (to success, death or the time limit).
    pub steps: u32,
    /// Steps that executed a perturbation.
    pub perturbed: u32,
}

/// Runs `expert` on `task` in `env` until the episode ends; `on_step` sees every step's
/// action and outcome (after the env stepped).
pub fn run_episode(
    env: &mut TaskEnv,
    task: &crate::Task,
    expert: &mut Expert,
    mut on_step: impl FnMut(&TaskEnv, &ExpertAction, &crate::TaskStep),
) -> Result<Episode, crate::TaskError> {
    env.reset(task)?;
    expert.reset();
    let mut ep = Episode {
        success: false,
        steps: 0,
        perturbed: 0,
    };
    while !env.done() {
        let a = expert.act(env);
        let step = env.step(&a.executed).1;
        ep.steps += 1;
        ep.perturbed += u32::from(a.perturbed);
        ep.success |= step.success;
        on_step(env, &a, &step);
    }
    Ok(ep)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_actions_are_exact_vpt_classes() {
        let mut rng = Xoshiro256StarStar::new(5);
        for _ in 0..2000 {
            let a = Action {
                forward: rng.below(2) == 1,
                back: rng.below(3) == 1,
                left: rng.below(2) == 1,
                jump: rng.below(2) == 1,
                sprint: rng.below(2) == 1,
                attack: rng.below(2) == 1,
                use_: rng.below(4) == 1,
                camera: [
                    rng.range_f64(-12.0, 12.0) as f32,
                    rng.range_f64(-12.0, 12.0) as f32,
                ],
                ..Action::noop()
            };
            let c = canonical(&a);
            assert_eq!(canonical(&c), c, "idempotent");
            // The label's classes give back exactly the executed action.
            assert_eq!(from_env(&agent_to_env(&classes(&c))), c);
            for v in c.camera {
                assert!(
                    export::vpt::CAMERA_BIN_CENTRES
                        .iter()
                        .any(|&b| (b as f32 - v).abs() < 1e-5),
                    "{v} is a bin centre"
                );
            }
        }
    }

    #[test]
    fn ballistic_pitch_lands_on_the_target() {
        let eye = [0.0, 10.0, 0.0];
        for (d, h) in [(5.0, 0.0), (8.0, -1.0), (12.0, 1.5)] {
            let p = [d, 10.0 + h, 0.0];
            let pitch = ballistic_pitch(eye, p);
            // Simulate the flight at that pitch like the simulator does.
            let e = (-pitch).to_radians();
            let (mut x, mut y) = (0.0, eye[1] - 0.1);
            let (mut vx, mut vy) = (BOW_SPEED * e.cos(), BOW_SPEED * e.sin());
            while x + vx < d {
                x += vx;
                y += vy;
                vx *= ARROW_DRAG;
                vy = vy * ARROW_DRAG - ARROW_GRAVITY;
            }
            let y_at = y + vy * (d - x) / vx;
            assert!((y_at - p[1]).abs() < 1e-3, "d {d}: {y_at} vs {}", p[1]);
            // A longer shot needs more elevation than a straight line.
            let straight = look_at(eye, [p[0], p[1] + 0.1, p[2]]).1;
            assert!(pitch < straight + 1e-9, "{pitch} vs {straight}");
        }
    }
}
