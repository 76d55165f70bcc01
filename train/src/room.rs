//! Room tasks: the robot car's room ([`voxel_sim::room`], the scene `edge-run --camera mock`
//! shows) as training episodes, for the "room-tuned" policy, and its scripted expert.
//!
//! A [`RoomTask`] is a room (the shipped furniture, the cardboard box and the ball placed by
//! the task), a start pose and a goal photo: the ball seen from above, as the paper's goal
//! photos are taken and as `configs/demo/goal.png` is (`runtime/examples/mock_goal.rs`).
//!
//! [`RoomEnv`] is the deployed path without the wire: the frame is rendered at the mock
//! camera's 640×360 and resized to the policy's S×S by the runtime's own [`Preprocessor`]; the
//! goal image and mask by [`resize_bilinear`] as `edge-run` loads them; an action goes through
//! the runtime's robot-car action map ([`CarActionMap::car_commands`], the embedded
//! `configs/action_maps/robot_car.toml`) and its commands move the car exactly (a discrete move
//! of the mock car ends within 0.5 mm and 0.1° of its target). One difference: a translation
//! into a wall, furniture, the box or the ball is refused (the car stays), as a real car would
//! be stopped, where the mock room ends the run as a collision (`room: hit …`).
//!
//! [`RoomExpert`]: privileged, ML-free. A distance field over a 5 cm grid of the floor (cells a
//! car of radius [`CAR_RADIUS`] fits in, 8-connected) to the cells near the ball; each step it
//! turns towards a look-ahead point down the field (towards the ball itself once close) with a
//! yaw that is exactly one VPT camera bin, and drives forward when roughly facing it.
//!
//! Kinds: [`RoomKind::Easy`] and [`RoomKind::Hard`] are the shipped layouts from start poses
//! drawn wider than the trials' ([`voxel_sim::room::trial_start`]: ±0.3 m, ±20°) and from a
//! different stream, so a room-tuned policy is evaluated on start poses it never trained on;
//! [`RoomKind::Random`] moves the box and the ball anywhere free and starts anywhere, facing
//! anywhere.

use crate::edge_policy::EdgePolicy;
use anyhow::{bail, Context, Result};
use export::vpt::{self, AgentAction, EnvAction};
use rocket_rng::Xoshiro256StarStar;
use rocket_tasks::demo::{aux_of_mask, DemoConfig, DemoWriter, EpisodeRecord, StepRecord};
use rocket_tasks::scene::mask_stats;
use runtime::action_map::{ActionMap, CarActionMap, CarCommand};
use runtime::policy::EdgeModel;
use runtime::preprocess::{resize_bilinear, Preprocessor};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BinaryHeap};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use voxel_sim::render::{entity_id, Renderer};
use voxel_sim::room::{car_camera, CarPose, Layout, Room};

/// The mock camera's frame, as `edge-run` captures it (`--camera mock`).
pub const FRAME_W: usize = 640;
pub const FRAME_H: usize = 360;
/// The car's footprint radius for collisions and planning, metres (the mock room's).
pub const CAR_RADIUS: f64 = voxel_sim::room::CAR_RADIUS_M;
/// Step cap of a room episode.
pub const MAX_STEPS: usize = 100;
/// ROCKET-2's `obj_id` of approach (`edge-run --interaction approach`).
pub const APPROACH_OBJ_ID: i64 = 6;
/// Planning grid, metres a cell.
const CELL: f64 = 0.05;
/// Cells this close to the ball's centre are the planner's goal.
const GOAL_RADIUS: f64 = 0.38;

/// Which room a task is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RoomKind {
    Easy,
    Hard,
    Random,
}

impl RoomKind {
    pub const ALL: [RoomKind; 3] = [RoomKind::Easy, RoomKind::Hard, RoomKind::Random];
    pub fn name(self) -> &'static str {
        match self {
            RoomKind::Easy => "easy",
            RoomKind::Hard => "hard",
            RoomKind::Random => "random",
        }
    }
}

impl std::str::FromStr for RoomKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        RoomKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown room kind {s:?}; expected easy, hard or random"))
    }
}

/// Parses `easy=1,hard=1,random=2` (weights ≥ 0, at least one above 0).
pub fn parse_kind_mix(text: &str) -> Result<Vec<(RoomKind, f64)>> {
    let mut mix = Vec::new();
    for part in text.split(',') {
        let Some((k, w)) = part.split_once('=') else {
            bail!("--mix {text:?}: {part:?} is not KIND=WEIGHT (e.g. easy=1,hard=1,random=2)");
        };
        let kind: RoomKind = k
            .trim()
            .parse()
            .map_err(|e: String| anyhow::anyhow!("--mix: {e}"))?;
        let w: f64 = w
            .trim()
            .parse()
            .ok()
            .filter(|w: &f64| w.is_finite() && *w >= 0.0)
            .with_context(|| format!("--mix {text:?}: weight {w:?} of {k} is not a number ≥ 0"))?;
        if mix.iter().any(|&(x, _)| x == kind) {
            bail!("--mix {text:?}: {k} is given twice");
        }
        mix.push((kind, w));
    }
    if mix.iter().all(|&(_, w)| w == 0.0) {
        bail!("--mix {text:?}: every weight is 0");
    }
    Ok(mix)
}

/// A goal photo: where it is taken from and at what camera height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoalPhoto {
    pub pose: CarPose,
    pub height: f64,
}

/// One room episode's setting.
#[derive(Clone, Debug)]
pub struct RoomTask {
    pub seed: u64,
    pub kind: RoomKind,
    pub room: Room,
    pub start: CarPose,
    pub photo: GoalPhoto,
}

/// The demo goal's photo ([`Room::demo_goal_photo`], `configs/demo/goal.png`).
pub fn demo_photo(room: &Room) -> GoalPhoto {
    let (pose, height) = room.demo_goal_photo();
    GoalPhoto { pose, height }
}

fn wrap_rad(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    (a + std::f64::consts::PI).rem_euclid(t) - std::f64::consts::PI
}

impl RoomTask {
    /// The task of `kind` drawn from `seed` (a pure function of both).
    pub fn sample(kind: RoomKind, seed: u64) -> Result<RoomTask> {
        let mut rng = Xoshiro256StarStar::new(seed ^ 0x0A00_7A5C);
        let mut u = |lo: f64, hi: f64| lo + (hi - lo) * rng.next_f64();
        for _attempt in 0..200 {
            let mut room = Room::new(match kind {
                RoomKind::Easy | RoomKind::Random => Layout::Easy,
                RoomKind::Hard => Layout::Hard,
            });
            let start = match kind {
                RoomKind::Easy | RoomKind::Hard => CarPose {
                    x: u(-0.5, 0.5),
                    y: u(-0.5, 0.5),
                    yaw: u(-35.0, 35.0).to_radians(),
                    pitch: 0.0,
                },
                RoomKind::Random => {
                    // The box and the ball anywhere on the floor, the car anywhere free.
                    let f = room.box_footprint();
                    let (bx, by) = (u(-1.2, 3.6), u(-2.2, 1.6));
                    room.move_box(bx - f[0], by - f[1]);
                    let f = room.box_footprint();
                    if !(room.min[0] + 0.05..room.max[0] - 0.05).contains(&f[2])
                        || !(room.min[1] + 0.05..room.max[1] - 0.05).contains(&f[3])
                    {
                        continue;
                    }
                    room.set_ball(u(-1.3, 4.3), u(-2.3, 2.3));
                    CarPose {
                        x: u(-1.3, 4.3),
                        y: u(-2.3, 2.3),
                        yaw: u(-180.0, 180.0).to_radians(),
                        pitch: 0.0,
                    }
                }
            };
            let b = room.ball();
            if kind == RoomKind::Random && !ball_placed_well(&room) {
                continue;
            }
            if !room.is_free(start.x, start.y, CAR_RADIUS + 0.02)
                || room.ball_distance(&start) < 1.0
            {
                continue;
            }
            // The goal photo: the demo's for the layouts half the time, else a random one
            // around the ball (any side for random rooms).
            let photo = if kind != RoomKind::Random && u(0.0, 1.0) < 0.5 {
                demo_photo(&room)
            } else {
                let centre = match kind {
                    RoomKind::Random => u(-180.0, 180.0),
                    _ => u(-60.0, 30.0),
                };
                let (pose, height) = room.goal_photo_pose(
                    centre.to_radians(),
                    u(0.45, 0.85),
                    u(0.9, 1.4),
                    u(48.0, 62.0),
                );
                GoalPhoto { pose, height }
            };
            let eye = [photo.pose.x, photo.pose.y, photo.height];
            let inside = (room.min[0] + 0.05..room.max[0] - 0.05).contains(&eye[0])
                && (room.min[1] + 0.05..room.max[1] - 0.05).contains(&eye[1]);
            if !inside || room.segment_blocked(eye, b) {
                continue;
            }
            let task = RoomTask {
                seed,
                kind,
                room,
                start,
                photo,
            };
            // The ball must show in the photo and the planner must reach it.
            if task.goal_full().1.iter().filter(|&&m| m != 0).count() < 50 {
                continue;
            }
            if Planner::new(&task.room)
                .distance(start.x, start.y)
                .is_none()
            {
                continue;
            }
            return Ok(task);
        }
        bail!(
            "room task {} seed {seed}: no valid setting in 200 draws",
            kind.name()
        )
    }

    /// The goal photo at 640×360: RGB and the ball's 0/1 mask (exact, from the id buffer).
    pub fn goal_full(&self) -> (Vec<u8>, Vec<u8>) {
        let mut room = self.room.clone();
        room.camera_height = self.photo.height;
        let mut r = Renderer::new(car_camera(FRAME_W, FRAME_H));
        let (mut rgb, mut ids) = (vec![0; FRAME_W * FRAME_H * 3], vec![0; FRAME_W * FRAME_H]);
        r.render_room(&room, &self.photo.pose, &mut rgb, &mut ids);
        let ball = entity_id(room.ball_index());
        (rgb, ids.iter().map(|&i| u8::from(i == ball)).collect())
    }

    /// The goal image and mask as the policy sees them (`edge-run`'s `load_goal_image` and
    /// `load_goal_mask` on the 640×360 photo: the same bilinear resize for both).
    pub fn goal(&self, size: usize) -> Result<(Vec<u8>, Vec<u8>)> {
        let (rgb, mask) = self.goal_full();
        let mut g = vec![0; size * size * 3];
        let mut m = vec![0; size * size];
        resize_bilinear(&rgb, FRAME_W, FRAME_H, 3, &mut g, size, size)?;
        resize_bilinear(&mask, FRAME_W, FRAME_H, 1, &mut m, size, size)?;
        if m.iter().all(|&v| v == 0) {
            bail!(
                "room task seed {}: the ball vanishes from the goal mask at {size}×{size}",
                self.seed
            );
        }
        Ok((g, m))
    }
}

/// A random room's ball: free of furniture and the box, off the walls.
fn ball_placed_well(room: &Room) -> bool {
    let b = room.ball();
    // The ball is itself an obstacle to `collision`; test the spot around it without it.
    let mut probe = room.clone();
    probe.set_ball(-100.0, -100.0);
    probe.is_free(b[0], b[1], 0.2)
}

/// The car in a room: pose, camera, the deployed action map.
pub struct RoomEnv {
    pub task: RoomTask,
    /// Room frame.
    pub pose: CarPose,
    pub steps: usize,
    /// Translations refused because they would have hit something.
    pub blocked: usize,
    renderer: Renderer,
    pre: Preprocessor,
    map: CarActionMap,
    /// The camera pitch range, degrees (the embedded car config's `[limits]`, as the car
    /// clamps a pitch command).
    pitch_range: (f64, f64),
    rgb: Vec<u8>,
    ids: Vec<u32>,
}

impl RoomEnv {
    pub fn new(task: RoomTask, size: usize) -> RoomEnv {
        let pose = task.start;
        RoomEnv {
            task,
            pose,
            steps: 0,
            blocked: 0,
            renderer: Renderer::new(car_camera(FRAME_W, FRAME_H)),
            pre: Preprocessor::new(size as u32),
            map: ActionMap::robot_car_default(),
            pitch_range: {
                let l = firmware_bridge::CarConfig::embedded_default().limits;
                (l.camera_pitch_min_deg, l.camera_pitch_max_deg)
            },
            rgb: vec![0; FRAME_W * FRAME_H * 3],
            ids: vec![0; FRAME_W * FRAME_H],
        }
    }

    /// Renders the present view: the policy's S×S×3 frame into `out`, and the aux target of
    /// the ball in it (ROCKET-2's layout: exist, point (y, x), box (x0, y0, x1, y1), in [0, 1]).
    pub fn observe(&mut self, out: &mut [u8]) -> Result<[f32; 7]> {
        self.renderer
            .render_room(&self.task.room, &self.pose, &mut self.rgb, &mut self.ids);
        self.pre
            .run(&self.rgb, FRAME_W as u32, FRAME_H as u32, out)?;
        let id = entity_id(self.task.room.ball_index());
        Ok(aux_of_mask(
            mask_stats(&self.ids, FRAME_W, id),
            FRAME_W,
            FRAME_H,
        ))
    }

    /// The ball's 0/1 mask in the last rendered frame, resized to S×S like a goal mask.
    pub fn ball_mask(&self, size: usize) -> Result<Vec<u8>> {
        let id = entity_id(self.task.room.ball_index());
        let full: Vec<u8> = self.ids.iter().map(|&i| u8::from(i == id)).collect();
        let mut m = vec![0; size * size];
        resize_bilinear(&full, FRAME_W, FRAME_H, 1, &mut m, size, size)?;
        Ok(m)
    }

    /// The room's success rule at the present pose.
    pub fn success(&self) -> bool {
        self.task.room.success(&self.renderer.camera, &self.pose)
    }

    /// Runs one env action through the robot-car map; returns whether the episode succeeded.
    pub fn step(&mut self, a: &EnvAction) -> bool {
        let plan = self.map.car_commands(a, self.pose.pitch.to_degrees());
        for cmd in plan.iter() {
            match *cmd {
                CarCommand::Rotate { deg } => {
                    self.pose.yaw = wrap_rad(self.pose.yaw + deg.to_radians())
                }
                CarCommand::CameraPitch { abs_deg } => {
                    let p = abs_deg.clamp(self.pitch_range.0, self.pitch_range.1);
                    self.pose.pitch = p.to_radians();
                }
                CarCommand::Translate { dx_m, dy_m } => {
                    let (s, c) = self.pose.yaw.sin_cos();
                    let (x, y) = (
                        self.pose.x + c * dx_m - s * dy_m,
                        self.pose.y + s * dx_m + c * dy_m,
                    );
                    let mid = (0.5 * (x + self.pose.x), 0.5 * (y + self.pose.y));
                    let room = &self.task.room;
                    if room.is_free(x, y, CAR_RADIUS) && room.is_free(mid.0, mid.1, CAR_RADIUS) {
                        self.pose.x = x;
                        self.pose.y = y;
                    } else {
                        self.blocked += 1;
                    }
                }
                CarCommand::Beep { .. } => {}
            }
        }
        self.steps += 1;
        self.success()
    }
}

/// The in-grid 8-neighbours of cell `k` of an `nx × ny` grid, with whether each is diagonal.
fn neighbours(nx: usize, ny: usize, k: usize) -> impl Iterator<Item = (usize, bool)> {
    const STEPS: [(i64, i64); 8] = [
        (-1, 0),
        (1, 0),
        (0, -1),
        (0, 1),
        (-1, -1),
        (-1, 1),
        (1, -1),
        (1, 1),
    ];
    let (i, j) = ((k % nx) as i64, (k / nx) as i64);
    STEPS.into_iter().filter_map(move |(di, dj)| {
        let (a, c) = (i + di, j + dj);
        (a >= 0 && c >= 0 && a < nx as i64 && c < ny as i64)
            .then(|| (c as usize * nx + a as usize, di != 0 && dj != 0))
    })
}

/// The distance field over the floor grid to the cells near the ball.
pub struct Planner {
    nx: usize,
    ny: usize,
    x0: f64,
    y0: f64,
    free: Vec<bool>,
    dist: Vec<f32>,
}

#[derive(PartialEq)]
struct Node(f32, usize);
impl Eq for Node {}
impl PartialOrd for Node {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Node {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        // A min-heap on distance.
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
    }
}

impl Planner {
    pub fn new(room: &Room) -> Planner {
        let (x0, y0) = (room.min[0], room.min[1]);
        let nx = ((room.max[0] - x0) / CELL).ceil() as usize;
        let ny = ((room.max[1] - y0) / CELL).ceil() as usize;
        let b = room.ball();
        // The ball is an obstacle for driving, not for the goal cells around it.
        let mut free = vec![false; nx * ny];
        for j in 0..ny {
            for i in 0..nx {
                let (x, y) = (x0 + (i as f64 + 0.5) * CELL, y0 + (j as f64 + 0.5) * CELL);
                free[j * nx + i] = room.is_free(x, y, CAR_RADIUS + 0.03);
            }
        }
        let mut dist = vec![f32::INFINITY; nx * ny];
        let mut heap = BinaryHeap::new();
        for j in 0..ny {
            for i in 0..nx {
                let (x, y) = (x0 + (i as f64 + 0.5) * CELL, y0 + (j as f64 + 0.5) * CELL);
                let k = j * nx + i;
                if free[k] && (x - b[0]).hypot(y - b[1]) <= GOAL_RADIUS {
                    dist[k] = 0.0;
                    heap.push(Node(0.0, k));
                }
            }
        }
        while let Some(Node(d, k)) = heap.pop() {
            if d > dist[k] {
                continue;
            }
            for (n, diagonal) in neighbours(nx, ny, k) {
                // Diagonals only where both side cells are free (no corner cutting).
                let (i, j, a, c) = (k % nx, k / nx, n % nx, n / nx);
                if !free[n] || (diagonal && (!free[j * nx + a] || !free[c * nx + i])) {
                    continue;
                }
                let nd = d + if diagonal {
                    std::f32::consts::SQRT_2
                } else {
                    1.0
                };
                if nd < dist[n] {
                    dist[n] = nd;
                    heap.push(Node(nd, n));
                }
            }
        }
        Planner {
            nx,
            ny,
            x0,
            y0,
            free,
            dist,
        }
    }

    fn cell(&self, x: f64, y: f64) -> Option<usize> {
        let (i, j) = ((x - self.x0) / CELL, (y - self.y0) / CELL);
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.nx && (j as usize) < self.ny)
            .then(|| j as usize * self.nx + i as usize)
    }

    /// Path length to the goal cells from `(x, y)`, metres; `None` when unreachable.
    pub fn distance(&self, x: f64, y: f64) -> Option<f64> {
        let k = self.nearest_reachable(x, y)?;
        Some(f64::from(self.dist[k]) * CELL)
    }

    /// The reachable cell at or nearest to `(x, y)` (a car pushed against an obstacle may sit
    /// in a cell the inflated grid calls blocked).
    fn nearest_reachable(&self, x: f64, y: f64) -> Option<usize> {
        let k = self.cell(x, y)?;
        if self.dist[k].is_finite() {
            return Some(k);
        }
        let (i, j) = ((k % self.nx) as i64, (k / self.nx) as i64);
        let mut best: Option<(i64, usize)> = None;
        for dj in -3i64..=3 {
            for di in -3i64..=3 {
                let (a, c) = (i + di, j + dj);
                if a < 0 || c < 0 || a >= self.nx as i64 || c >= self.ny as i64 {
                    continue;
                }
                let n = c as usize * self.nx + a as usize;
                let r = di * di + dj * dj;
                if self.dist[n].is_finite() && best.is_none_or(|(b, _)| r < b) {
                    best = Some((r, n));
                }
            }
        }
        best.map(|(_, n)| n)
    }

    /// A look-ahead point: the farthest of the next `cells` points down the field from
    /// `(x, y)` that the car reaches in a straight line without touching anything (so it
    /// never cuts a corner into an obstacle); the next point when none is clear.
    pub fn lookahead(&self, room: &Room, x: f64, y: f64, cells: usize) -> Option<(f64, f64)> {
        let path = self.descent(x, y, cells)?;
        let clear = |p: &(f64, f64)| {
            let n = ((p.0 - x).hypot(p.1 - y) / 0.04).ceil().max(1.0) as usize;
            (1..=n).all(|i| {
                let t = i as f64 / n as f64;
                room.is_free(x + t * (p.0 - x), y + t * (p.1 - y), CAR_RADIUS + 0.005)
            })
        };
        path.iter()
            .rev()
            .find(|p| clear(p))
            .or(path.first())
            .copied()
    }

    /// The centres of the next `cells` cells of steepest descent of the field from `(x, y)`.
    fn descent(&self, x: f64, y: f64, cells: usize) -> Option<Vec<(f64, f64)>> {
        let mut k = self.nearest_reachable(x, y)?;
        let centre = |k: usize| {
            let (i, j) = (k % self.nx, k / self.nx);
            (
                self.x0 + (i as f64 + 0.5) * CELL,
                self.y0 + (j as f64 + 0.5) * CELL,
            )
        };
        let mut path = vec![centre(k)];
        for _ in 0..cells {
            if self.dist[k] == 0.0 {
                break;
            }
            let mut next = k;
            for (n, _) in neighbours(self.nx, self.ny, k) {
                if self.free[n] && self.dist[n] < self.dist[next] {
                    next = n;
                }
            }
            if next == k {
                break;
            }
            k = next;
            path.push(centre(k));
        }
        Some(path)
    }
}

/// The scripted room expert (see the module docs).
pub struct RoomExpert {
    planner: Planner,
}

/// Turns smaller than this many degrees are left out (the heading error the expert accepts).
const HEADING_DEADBAND_DEG: f64 = 4.0;
/// The expert drives forward when the heading error is below this.
const DRIVE_WITHIN_DEG: f64 = 25.0;

impl RoomExpert {
    pub fn new(room: &Room) -> RoomExpert {
        RoomExpert {
            planner: Planner::new(room),
        }
    }

    /// The expert's action at `pose` in `room`, as VPT classes (exactly representable: the
    /// yaw is one camera bin, and the env action is `agent_to_env` of these classes).
    pub fn act(&self, room: &Room, pose: &CarPose) -> AgentAction {
        let mut env = EnvAction::noop();
        let b = room.ball();
        let d = room.ball_distance(pose);
        let target = if d < 0.55 {
            (b[0], b[1])
        } else {
            self.planner
                .lookahead(room, pose.x, pose.y, 10)
                .unwrap_or((b[0], b[1]))
        };
        let want = (target.1 - pose.y).atan2(target.0 - pose.x);
        let err = wrap_rad(want - pose.yaw).to_degrees();
        // The camera back to level first (perturbations may have tilted it).
        let pitch = pose.pitch.to_degrees();
        let mut camera = [0.0f32, 0.0f32];
        if pitch.abs() > 1.0 {
            // VPT pitch + looks down; the car's camera pitch + looks up.
            camera[0] = pitch.clamp(-10.0, 10.0) as f32;
        }
        if err.abs() > HEADING_DEADBAND_DEG {
            // VPT yaw + turns right; the car's rotate is counter-clockwise positive.
            camera[1] = (-err).clamp(-10.0, 10.0) as f32;
        }
        env.camera = camera;
        env.forward = err.abs() < DRIVE_WITHIN_DEG && d > 0.3;
        vpt::env_to_agent(&env)
    }
}

/// A uniformly random action for perturbations: a turn of any bin, maybe a translation.
fn random_action(rng: &mut Xoshiro256StarStar) -> AgentAction {
    let mut env = EnvAction::noop();
    let bin = (rng.next_u64() % 11) as u8;
    env.camera = [0.0, vpt::bin_to_camera(bin)];
    match rng.next_u64() % 4 {
        0 => env.forward = true,
        1 => env.back = true,
        2 => {
            if rng.next_u64() % 2 == 0 {
                env.left = true
            } else {
                env.right = true
            }
        }
        _ => {}
    }
    vpt::env_to_agent(&env)
}

/// What `rocket-train room-demos` runs.
#[derive(Clone, Debug)]
pub struct RoomDemoArgs {
    pub episodes: usize,
    pub out: PathBuf,
    pub size: usize,
    pub mix: Vec<(RoomKind, f64)>,
    /// Probability per step of starting a burst of random actions (labels stay the expert's).
    pub epsilon: f64,
    pub burst: u32,
    pub seed: u64,
    pub threads: usize,
    pub shard_frames: usize,
    /// DAgger: this exported model drives (sampled, seeded per episode), the expert labels.
    pub policy: Option<PathBuf>,
    /// DAgger: probability per step that the expert's action runs instead.
    pub beta: f64,
    pub quiet: bool,
}

impl Default for RoomDemoArgs {
    fn default() -> Self {
        RoomDemoArgs {
            episodes: 0,
            out: PathBuf::new(),
            size: 96,
            mix: vec![
                (RoomKind::Easy, 1.0),
                (RoomKind::Hard, 1.0),
                (RoomKind::Random, 2.0),
            ],
            epsilon: 0.1,
            burst: 3,
            seed: 0,
            threads: 1,
            shard_frames: 16384,
            policy: None,
            beta: 0.0,
            quiet: false,
        }
    }
}

/// The kind and seed of episode `i`.
pub fn episode_task(a: &RoomDemoArgs, i: usize) -> (RoomKind, u64) {
    let seed = rocket_rng::splitmix64(a.seed ^ (i as u64).wrapping_mul(0x9E37_79B9));
    let total: f64 = a.mix.iter().map(|&(_, w)| w).sum();
    let mut x = rocket_rng::unit_f64(rocket_rng::splitmix64(seed ^ 0x4B1D)) * total;
    for &(k, w) in &a.mix {
        if x < w {
            return (k, seed);
        }
        x -= w;
    }
    (a.mix.last().expect("a mix is never empty").0, seed)
}

/// Records one expert episode (with perturbations) of `task`. With `learner` (DAgger), the
/// learner's action runs except with probability `beta` per step, when the expert's does; the
/// labels are the expert's either way and the learner's steps are marked perturbed.
pub fn record_room_episode(task: RoomTask, a: &RoomDemoArgs) -> Result<EpisodeRecord> {
    let goal = task.goal(a.size)?;
    record_room_episode_with(task, goal, a, None, 0.0)
}

/// [`record_room_episode`] with the task's goal at `a.size` (rendered once by the caller, who
/// also began the learner's episode on it) and an optional DAgger learner (see there).
pub fn record_room_episode_with(
    task: RoomTask,
    goal: (Vec<u8>, Vec<u8>),
    a: &RoomDemoArgs,
    mut learner: Option<&mut EdgePolicy<'_>>,
    beta: f64,
) -> Result<EpisodeRecord> {
    let s = a.size;
    let expert = RoomExpert::new(&task.room);
    let mut rng = Xoshiro256StarStar::new(task.seed ^ 0xE95);
    let seed = task.seed;
    let mut env = RoomEnv::new(task, s);
    let mut rec = EpisodeRecord {
        task_id: seed,
        obj_id: APPROACH_OBJ_ID,
        family: 0,
        goal,
        ..EpisodeRecord::default()
    };
    let mut frame = vec![0; s * s * 3];
    let mut burst_left = 0u32;
    loop {
        let aux = env.observe(&mut frame)?;
        rec.frames.extend_from_slice(&frame);
        let label = expert.act(&env.task.room, &env.pose);
        let (executed, perturbed) = match learner.as_mut() {
            Some(l) => {
                let mine = l.decide(&frame)?;
                let run = if rng.next_f64() < beta { label } else { mine };
                l.executed(&run);
                (run, run != label)
            }
            None => {
                if burst_left == 0 && a.epsilon > 0.0 && rng.next_f64() < a.epsilon {
                    burst_left = a.burst.max(1);
                }
                if burst_left > 0 {
                    burst_left -= 1;
                    (random_action(&mut rng), true)
                } else {
                    (label, false)
                }
            }
        };
        let done = env.step(&vpt::agent_to_env(&executed));
        rec.steps.push(StepRecord {
            label,
            executed,
            perturbed,
            reward: f32::from(u8::from(done)),
            aux,
        });
        if done || env.steps >= MAX_STEPS {
            rec.success = done;
            rec.reached = done;
            break;
        }
    }
    // Backward relabel: the last frame, masked on the ball, when it shows.
    let last = rec.steps.len() - 1;
    let mask = env.ball_mask(s)?;
    if rec.steps[last].aux[0] > 0.0 && mask.iter().any(|&m| m != 0) {
        rec.relabel = Some((last, mask));
    }
    Ok(rec)
}

/// Loads an exported policy for room episodes at `size` pixels (one ORT thread: the callers
/// run one per worker thread).
pub fn load_policy(dir: &std::path::Path, size: usize) -> Result<EdgeModel> {
    let m = EdgeModel::load(dir, 1)
        .with_context(|| format!("--policy {}: loading the exported model", dir.display()))?;
    let s = m.cfg.image_size();
    if s != size {
        bail!(
            "--policy {} takes {s}×{s} frames but --size is {size}: pass --size {s}",
            dir.display()
        );
    }
    Ok(m)
}

/// What `rocket-train room-eval` runs.
#[derive(Clone, Debug)]
pub struct RoomEvalArgs {
    pub policy: PathBuf,
    pub kind: RoomKind,
    pub episodes: usize,
    /// Task seeds start here (training sets draw theirs from `splitmix64`, so a small range
    /// is never among them); with `trial_starts` these are the trial seeds (0 is the
    /// layout's own start, where `scripts/demo.sh` starts).
    pub first_seed: u64,
    /// The layout from `voxel_sim::room::trial_start(first_seed..)` and the demo's goal
    /// photo: the poses `scripts/room_trials.sh` uses, without the wire (a quick proxy).
    pub trial_starts: bool,
    /// Sampled decoding with this seed (per episode: seed ^ task seed); greedy if `None`.
    pub sample: Option<u64>,
    pub threads: usize,
    /// Keep episode strips (for [`write_room_strips`]).
    pub strips: bool,
}

/// One evaluated room episode.
#[derive(Clone, Debug, Serialize)]
pub struct RoomEpisode {
    pub seed: u64,
    pub success: bool,
    pub steps: usize,
    /// The episode ended at a move into an obstacle (the trials' collision rule).
    pub collided: bool,
    pub final_distance_m: f64,
    /// With [`RoomEvalArgs::strips`]: the goal (mask tinted) and every 4th frame, S×S×3.
    #[serde(skip)]
    pub strip: Vec<Vec<u8>>,
}

/// The task of room-eval episode `i`.
fn eval_task(a: &RoomEvalArgs, i: usize) -> Result<RoomTask> {
    if a.trial_starts {
        let layout = match a.kind {
            RoomKind::Easy => Layout::Easy,
            RoomKind::Hard => Layout::Hard,
            RoomKind::Random => bail!("--trial-starts needs --kind easy or hard"),
        };
        let room = Room::new(layout);
        let seed = a.first_seed + i as u64;
        let photo = demo_photo(&room);
        Ok(RoomTask {
            seed,
            kind: a.kind,
            room,
            start: voxel_sim::room::trial_start(seed),
            photo,
        })
    } else {
        RoomTask::sample(a.kind, a.first_seed + i as u64)
    }
}

/// Runs an exported policy on room episodes in process (the robot-car map, exact moves);
/// returns every episode. As in the trials, an episode ends at success, at the first move into
/// an obstacle (a collision, failed) or at [`MAX_STEPS`].
pub fn room_eval(a: &RoomEvalArgs) -> Result<Vec<RoomEpisode>> {
    if a.episodes == 0 || a.threads == 0 {
        bail!("--episodes and --threads must be at least 1");
    }
    let probe = EdgeModel::load(&a.policy, 1)
        .with_context(|| format!("--policy {}", a.policy.display()))?;
    let size = probe.cfg.image_size();
    drop(probe);
    let next = AtomicUsize::new(0);
    let results = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| -> Result<()> {
        let mut handles = Vec::new();
        for _ in 0..a.threads {
            let (next, results) = (&next, &results);
            handles.push(s.spawn(move || -> Result<()> {
                let model = load_policy(&a.policy, size)?;
                let mut p = EdgePolicy::new(&model, None)?;
                let mut frame = vec![0; size * size * 3];
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= a.episodes {
                        return Ok(());
                    }
                    let task = eval_task(a, i)?;
                    let (seed, goal) = (task.seed, task.goal(size)?);
                    p.set_sampler(
                        a.sample
                            .map(|s| vpt::Sampler::with_temperature(s ^ seed, 1.0)),
                    );
                    p.begin(&goal.0, &goal.1, APPROACH_OBJ_ID)?;
                    let mut env = RoomEnv::new(task, size);
                    let mut success = false;
                    let mut strip = Vec::new();
                    if a.strips {
                        let mut g = goal.0.clone();
                        for (p, &m) in g.chunks_exact_mut(3).zip(&goal.1) {
                            if m > 0 {
                                p[0] = p[0] / 2 + 127;
                            }
                        }
                        strip.push(g);
                    }
                    // A refused move is where the mock room ends a trial as a collision.
                    while env.steps < MAX_STEPS && !success && env.blocked == 0 {
                        env.observe(&mut frame)?;
                        if a.strips && env.steps % 4 == 0 {
                            strip.push(frame.clone());
                        }
                        success = env.step(&p.act(&frame)?);
                    }
                    let ep = RoomEpisode {
                        seed,
                        success,
                        steps: env.steps,
                        collided: env.blocked > 0,
                        final_distance_m: env.task.room.ball_distance(&env.pose),
                        strip,
                    };
                    results.lock().expect("no panics hold it").push((i, ep));
                }
            }));
        }
        for h in handles {
            h.join().expect("room-eval worker panicked")?;
        }
        Ok(())
    })?;
    let mut r = results.into_inner().expect("no panics hold it");
    r.sort_by_key(|&(i, _)| i);
    Ok(r.into_iter().map(|(_, e)| e).collect())
}

/// A contact sheet of room episodes, one row each (the goal with its mask tinted, then every
/// 4th frame), labelled with the seed, outcome and steps; PNG, temp + rename.
pub fn write_room_strips(path: &std::path::Path, eps: &[RoomEpisode], size: usize) -> Result<()> {
    let rows: Vec<&RoomEpisode> = eps.iter().filter(|e| !e.strip.is_empty()).collect();
    if rows.is_empty() {
        bail!("no episode kept a strip");
    }
    let cols = rows.iter().map(|e| e.strip.len()).max().unwrap_or(1);
    let (cell, label) = (size as u32 + 4, 14u32);
    let mut img = image::RgbImage::from_pixel(
        cols as u32 * cell,
        rows.len() as u32 * (cell + label),
        image::Rgb([30, 30, 30]),
    );
    for (r, e) in rows.iter().enumerate() {
        let y0 = r as u32 * (cell + label);
        let text = format!(
            "SEED {} {} {} STEPS",
            e.seed,
            if e.success { "SUCCESS" } else { "FAILURE" },
            e.steps
        );
        rocket_tasks::font::draw_text(&mut img, 2, y0 as i64 + 3, &text, 1, [255, 255, 255]);
        for (c, f) in e.strip.iter().enumerate() {
            rocket_tasks::gallery::blit_frame(
                &mut img,
                f,
                size,
                c as u32 * cell + 2,
                y0 + label + 2,
            );
        }
    }
    let tmp = path.with_extension("png.tmp");
    img.save_with_format(&tmp, image::ImageFormat::Png)
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming into {}", path.display()))
}

/// Per kind: (episodes, successes, steps summed over successes).
pub type RoomTally = BTreeMap<&'static str, (usize, usize, usize)>;

/// Writes a set of expert room episodes; returns the tally per kind.
pub fn room_demos(a: &RoomDemoArgs) -> Result<RoomTally> {
    crate::expert_cmd::check_recording(a.episodes, a.size, a.epsilon, a.threads)?;
    if !(0.0..=1.0).contains(&a.beta) {
        bail!("--beta {}: expected a probability in [0, 1]", a.beta);
    }
    if a.policy.is_none() && a.beta != 0.0 {
        bail!("--beta steers the DAgger learner: add --policy ONNX_DIR");
    }
    let model = a
        .policy
        .as_deref()
        .map(|p| load_policy(p, a.size))
        .transpose()?;
    let mut source = BTreeMap::new();
    if let Some(p) = &a.policy {
        source.insert("dagger_policy".into(), p.display().to_string());
        source.insert("dagger_beta".into(), a.beta.to_string());
    }
    source.insert("room".into(), "voxel_sim::room via train::room".into());
    source.insert("mix".into(), format!("{:?}", a.mix));
    source.insert("epsilon".into(), a.epsilon.to_string());
    source.insert("burst".into(), a.burst.to_string());
    source.insert("seed".into(), a.seed.to_string());
    source.insert(
        "argv".into(),
        std::env::args().collect::<Vec<_>>().join(" "),
    );
    let config = DemoConfig {
        image_size: a.size,
        shard_frames: a.shard_frames,
        ..DemoConfig::default()
    };
    let writer = DemoWriter::create(&a.out, config, source)?;
    let mut tally = RoomTally::new();
    let recorder = || -> Result<_> {
        let mut learner = model
            .as_ref()
            .map(|m| EdgePolicy::new(m, None))
            .transpose()?;
        Ok(move |i: usize| -> Result<EpisodeRecord> {
            let (kind, seed) = episode_task(a, i);
            (|| -> Result<EpisodeRecord> {
                let task = RoomTask::sample(kind, seed)?;
                match learner.as_mut() {
                    Some(l) => {
                        let goal = task.goal(a.size)?;
                        l.set_sampler(Some(vpt::Sampler::with_temperature(seed ^ 0x5A3F, 1.0)));
                        l.begin(&goal.0, &goal.1, APPROACH_OBJ_ID)?;
                        record_room_episode_with(task, goal, a, Some(l), a.beta)
                    }
                    None => record_room_episode(task, a),
                }
            })()
            .with_context(|| format!("room episode {i} ({} seed {seed})", kind.name()))
        })
    };
    crate::expert_cmd::record_in_order(
        "room expert",
        a.quiet,
        a.threads,
        a.episodes,
        writer,
        &recorder,
        |i, rec| {
            let t = tally.entry(episode_task(a, i).0.name()).or_default();
            t.0 += 1;
            if rec.success {
                t.1 += 1;
                t.2 += rec.steps.len();
            }
        },
    )?;
    println!("| kind | episodes | expert success | mean steps to success |");
    println!("|---|---|---|---|");
    for (k, (n, ok, steps)) in &tally {
        println!(
            "| {k} | {n} | {:.1}% | {:.1} |",
            100.0 * *ok as f64 / *n as f64,
            if *ok > 0 {
                *steps as f64 / *ok as f64
            } else {
                0.0
            }
        );
    }
    Ok(tally)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tasks_are_pure_functions_of_kind_and_seed_and_valid() {
        for kind in RoomKind::ALL {
            for seed in 0..6 {
                let t = RoomTask::sample(kind, seed).unwrap();
                let u = RoomTask::sample(kind, seed).unwrap();
                assert_eq!(
                    (t.start, t.photo, t.room.ball()),
                    (u.start, u.photo, u.room.ball())
                );
                assert!(t.room.is_free(t.start.x, t.start.y, CAR_RADIUS));
                assert!(t.room.ball_distance(&t.start) >= 1.0);
                let (g, m) = t.goal(96).unwrap();
                assert_eq!((g.len(), m.len()), (96 * 96 * 3, 96 * 96));
                assert!(m.contains(&1) && m.iter().all(|&v| v <= 1));
            }
        }
        assert!(
            RoomTask::sample(RoomKind::Random, 1).unwrap().room.ball()
                != RoomTask::sample(RoomKind::Random, 2).unwrap().room.ball()
        );
    }

    #[test]
    fn the_env_applies_the_deployed_car_map() {
        let task = RoomTask::sample(RoomKind::Easy, 3).unwrap();
        let start = task.start;
        let mut env = RoomEnv::new(task, 64);
        // Yaw bin 10 is +10° (turn right): the car rotates by −10°; then 0.1 m forward.
        let mut a = EnvAction::noop();
        a.camera = [0.0, 10.0];
        a.forward = true;
        env.step(&a);
        let yaw = start.yaw - 10f64.to_radians();
        assert!((env.pose.yaw - yaw).abs() < 1e-9, "{:?}", env.pose);
        assert!((env.pose.x - (start.x + 0.1 * yaw.cos())).abs() < 1e-9);
        assert!((env.pose.y - (start.y + 0.1 * yaw.sin())).abs() < 1e-9);
        // Pitch: VPT pitch +5.x looks down, the car's pitch goes negative, clamped at −30°.
        let mut p = EnvAction::noop();
        p.camera = [10.0, 0.0];
        for _ in 0..5 {
            env.step(&p);
        }
        assert!(
            (env.pose.pitch.to_degrees() + 30.0).abs() < 1e-9,
            "{:?}",
            env.pose
        );
    }

    #[test]
    fn driving_into_a_wall_is_refused() {
        let task = RoomTask::sample(RoomKind::Easy, 0).unwrap();
        let mut env = RoomEnv::new(task, 32);
        env.pose = CarPose {
            x: env.task.room.min[0] + CAR_RADIUS + 0.01,
            y: 0.0,
            yaw: std::f64::consts::PI,
            pitch: 0.0,
        };
        let before = env.pose;
        let mut a = EnvAction::noop();
        a.forward = true;
        env.step(&a);
        assert_eq!(env.pose, before);
        assert_eq!(env.blocked, 1);
    }

    #[test]
    fn the_expert_reaches_the_ball_in_every_kind() {
        let a = RoomDemoArgs {
            epsilon: 0.0,
            size: 32,
            ..RoomDemoArgs::default()
        };
        for kind in RoomKind::ALL {
            let mut ok = 0;
            for seed in 0..8 {
                let rec =
                    record_room_episode(RoomTask::sample(kind, 100 + seed).unwrap(), &a).unwrap();
                ok += usize::from(rec.success);
                // Labels are exact classes: what the env ran reads back as the same classes.
                for st in &rec.steps {
                    assert_eq!(vpt::env_to_agent(&vpt::agent_to_env(&st.label)), st.label);
                }
            }
            assert!(ok >= 7, "{}: {ok}/8", kind.name());
        }
    }

    #[test]
    fn the_hard_layout_needs_a_detour_and_the_expert_takes_it() {
        let mut task = RoomTask::sample(RoomKind::Hard, 5).unwrap();
        task.start = CarPose::default();
        let p = Planner::new(&task.room);
        let straight = task.room.ball_distance(&task.start);
        let path = p.distance(0.0, 0.0).unwrap();
        assert!(path > straight, "path {path} vs straight {straight}");
        let a = RoomDemoArgs {
            epsilon: 0.0,
            size: 32,
            ..RoomDemoArgs::default()
        };
        let rec = record_room_episode(task, &a).unwrap();
        assert!(rec.success, "{} steps", rec.steps.len());
    }

    #[test]
    fn mixes_parse_and_bad_ones_are_named() {
        assert_eq!(
            parse_kind_mix("easy=1,random=3").unwrap(),
            vec![(RoomKind::Easy, 1.0), (RoomKind::Random, 3.0)]
        );
        for (bad, want) in [
            ("easy", "not KIND=WEIGHT"),
            ("medium=1", "unknown room kind"),
            ("easy=-1", "not a number"),
            ("easy=0", "every weight is 0"),
            ("easy=1,easy=2", "twice"),
        ] {
            let e = parse_kind_mix(bad).unwrap_err().to_string();
            assert!(e.contains(want), "{bad}: {e}");
        }
    }
}
