//! The robot car's room: an indoor scene in metres (floor, walls, ceiling, furniture, a
//! cardboard box and a yellow ball) seen from the car's camera, for closed-loop runs of the
//! edge runtime without hardware (the paper's real-world "find the yellow ball" task).
//!
//! # Frames
//!
//! The room is described in the car's odometry frame (REP-103): `x` forward from where the car
//! starts, `y` to its left, `z` up, metres; yaw counter-clockwise, camera pitch positive up.
//! The car starts at the origin facing `+x`. The renderer works in the simulator's frame
//! (see [`crate::render`]: `y` up, yaw 0 faces `+z`, yaw 90 faces `−x`, pitch positive looks
//! down), so a room point `(x, y, z)` is drawn at simulator `(y, z, x)`, a car yaw `θ` is a
//! view yaw `−θ` and a camera pitch `φ` a view pitch `−φ` ([`to_sim`], [`Room::view`]).
//!
//! # Layouts
//!
//! The paper's two (Fig. "level comparison"): [`Layout::Easy`], the ball on the floor to the
//! car's front right, just outside the 110° view, so a rightward yaw brings it into view; and
//! [`Layout::Hard`], the ball straight ahead but hidden behind the cardboard box, so the car
//! must drive around the box. [`Layout::Open`] puts the ball in plain view straight ahead (for
//! demos and camera tests).
//!
//! # Success
//!
//! [`Room::success`]: the camera is within [`SUCCESS_DISTANCE`] (0.5 m, horizontal) of the
//! ball's centre and the ball is in view (its centre projects inside the frame and the line of
//! sight to it is clear of every box).
//!
//! # Pixel ids
//!
//! Every object is a [`PixelId::Entity`](crate::render::PixelId::Entity) whose index is its
//! position in [`Room::objects`]; nothing is sky (the room is closed).

use crate::physics::{ray_aabb, Aabb};
use crate::render::{entity_id, mix32, Camera, DrawFace, Renderer, View, NEAR};
use std::fmt;
use std::str::FromStr;

/// The car's horizontal field of view (the paper: "640 × 360 pixels from a 110-degree camera").
pub const CAR_HFOV_DEG: f64 = 110.0;
/// Camera height above the floor when none is given (the car config's `camera_height_m`).
pub const DEFAULT_CAMERA_HEIGHT: f64 = 0.25;
/// The car's footprint radius for collisions, metres (the kit is about 0.25 × 0.22 m): the
/// mock room ends a run whose car touches an obstacle ([`Room::collision`]), and the room
/// training env refuses such a move.
pub const CAR_RADIUS_M: f64 = 0.15;
/// Success radius around the ball, metres.
pub const SUCCESS_DISTANCE: f64 = 0.5;
/// The ball's radius, metres (a toy ball, 20 cm across).
pub const BALL_RADIUS: f64 = 0.1;
const BALL_YELLOW: [f32; 3] = [238.0, 204.0, 36.0];

/// The car camera at `width × height` with square pixels and a 110° horizontal field of view
/// (at 640×360 the vertical field is about 77.6°).
pub fn car_camera(width: usize, height: usize) -> Camera {
    let aspect = width as f64 / height as f64;
    let tan_v = (CAR_HFOV_DEG.to_radians() / 2.0).tan() / aspect;
    Camera {
        width,
        height,
        vfov_deg: 2.0 * tan_v.atan().to_degrees(),
        aspect,
    }
}

/// A room point `(x forward, y left, z up)` in simulator coordinates.
pub fn to_sim(p: [f64; 3]) -> [f64; 3] {
    [p[1], p[2], p[0]]
}

/// Where the car is: odometry position (m), yaw (rad, counter-clockwise from `+x`) and camera
/// pitch (rad, positive up).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CarPose {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
    pub pitch: f64,
}

impl CarPose {
    /// The pose `local` (given in the frame of `self`) in the frame `self` is given in: the
    /// room pose of a car whose odometry reads `local` after starting at `self`. The pitch is
    /// `local`'s (the camera servo is not part of the start).
    pub fn compose(&self, local: &CarPose) -> CarPose {
        let (s, c) = self.yaw.sin_cos();
        CarPose {
            x: self.x + c * local.x - s * local.y,
            y: self.y + s * local.x + c * local.y,
            yaw: self.yaw + local.yaw,
            pitch: local.pitch,
        }
    }
}

/// The start pose of room trial `seed` (the "start poses varied by seed"): seed 0 is
/// the layout's own start (the origin, facing `+x`); any other seed draws `x` and `y`
/// uniformly in ±[`TRIAL_START_OFFSET_M`] and the yaw in ±[`TRIAL_START_YAW_DEG`], so every
/// trial keeps its layout's character (easy: the ball outside the view to the right; hard:
/// behind the box). A pure function of the seed.
pub fn trial_start(seed: u64) -> CarPose {
    if seed == 0 {
        return CarPose::default();
    }
    let mut h = crate::rng::splitmix64(seed ^ 0x7A11_5EED_0000_0000);
    let mut u = || {
        h = crate::rng::splitmix64(h);
        2.0 * crate::rng::unit_f64(h) - 1.0
    };
    CarPose {
        x: TRIAL_START_OFFSET_M * u(),
        y: TRIAL_START_OFFSET_M * u(),
        yaw: (TRIAL_START_YAW_DEG * u()).to_radians(),
        pitch: 0.0,
    }
}

/// Largest start offset of a room trial along `x` and `y`, metres ([`trial_start`]).
pub const TRIAL_START_OFFSET_M: f64 = 0.3;
/// Largest start yaw of a room trial either way, degrees ([`trial_start`]).
pub const TRIAL_START_YAW_DEG: f64 = 20.0;

/// Which of the shipped scenes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Layout {
    /// Ball to the front right, outside the initial view: a rightward yaw finds it.
    Easy,
    /// Ball straight ahead behind the cardboard box: the car must go around.
    Hard,
    /// Ball straight ahead in plain view, 2 m away.
    Open,
}

impl Layout {
    pub const ALL: [Layout; 3] = [Layout::Easy, Layout::Hard, Layout::Open];
    pub fn name(self) -> &'static str {
        match self {
            Layout::Easy => "easy",
            Layout::Hard => "hard",
            Layout::Open => "open",
        }
    }
}

impl fmt::Display for Layout {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown layout name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownLayout(pub String);

impl fmt::Display for UnknownLayout {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "unknown room layout {:?}; expected easy, hard or open",
            self.0
        )
    }
}

impl std::error::Error for UnknownLayout {}

impl FromStr for Layout {
    type Err = UnknownLayout;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Layout::ALL
            .into_iter()
            .find(|l| l.name() == s)
            .ok_or_else(|| UnknownLayout(s.to_string()))
    }
}

/// The geometry of one object, room frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// Axis-aligned box, min and max corners.
    Box {
        min: [f64; 3],
        max: [f64; 3],
    },
    Sphere {
        centre: [f64; 3],
        radius: f64,
    },
}

/// What an object is, for collision and success checks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Role {
    /// Floor, rug, ceiling: never an obstacle.
    Surface,
    Wall,
    Furniture,
    /// The cardboard box.
    CardboardBox,
    Ball,
}

/// One thing in the room.
#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    pub name: &'static str,
    pub role: Role,
    pub shape: Shape,
    /// Base colour (faces are flat-shaded and textured with per-texel noise).
    pub colour: [u8; 3],
}

/// The scene: objects (their index is their pixel id), the layout and the room's extent.
#[derive(Clone, Debug, PartialEq)]
pub struct Room {
    pub layout: Layout,
    pub objects: Vec<Object>,
    /// Camera height above the floor, metres.
    pub camera_height: f64,
    /// Inner wall faces: `x ∈ [min[0], max[0]]`, `y ∈ [min[1], max[1]]`, height `max[2]`.
    pub min: [f64; 3],
    pub max: [f64; 3],
    ball: usize,
}

/// The room's inner extent: x ∈ [X0, X1], y ∈ [Y0, Y1], height H (metres, room frame).
const X0: f64 = -1.5;
const X1: f64 = 4.5;
const Y0: f64 = -2.5;
const Y1: f64 = 2.5;
const H: f64 = 2.5;
/// Wall thickness (outside the inner faces), skirting depth and height.
const T: f64 = 0.1;
const S: f64 = 0.02;
const SH: f64 = 0.1;
const WHITE: [u8; 3] = [240, 240, 236];
const TEAL: [u8; 3] = [40, 95, 105];
const WOOD: [u8; 3] = [110, 70, 40];

/// One fixed box: name, role, min and max corners, colour.
type Furnishing = (&'static str, Role, [f64; 3], [f64; 3], [u8; 3]);

/// Ceiling, walls (each its own colour), skirting boards, door, window, the rug and the sofa.
#[rustfmt::skip]
const ROOM: &[Furnishing] = &[
    ("ceiling", Role::Surface, [X0, Y0, H], [X1, Y1, H + 0.1], [235, 235, 230]),
    ("wall +x", Role::Wall, [X1, Y0 - T, 0.0], [X1 + T, Y1 + T, H], [170, 190, 215]),
    ("wall -x", Role::Wall, [X0 - T, Y0 - T, 0.0], [X0, Y1 + T, H], [225, 210, 180]),
    ("wall +y", Role::Wall, [X0, Y1, 0.0], [X1, Y1 + T, H], [185, 215, 180]),
    ("wall -y", Role::Wall, [X0, Y0 - T, 0.0], [X1, Y0, H], [225, 190, 195]),
    ("skirting", Role::Wall, [X1 - S, Y0, 0.0], [X1, Y1, SH], WHITE),
    ("skirting", Role::Wall, [X0, Y0, 0.0], [X0 + S, Y1, SH], WHITE),
    ("skirting", Role::Wall, [X0, Y1 - S, 0.0], [X1, Y1, SH], WHITE),
    ("skirting", Role::Wall, [X0, Y0, 0.0], [X1, Y0 + S, SH], WHITE),
    ("door", Role::Wall, [X0, -1.9, 0.0], [X0 + 0.04, -1.0, 2.0], [120, 80, 50]),
    ("window", Role::Wall, [0.5, Y1 - 0.03, 1.0], [2.0, Y1, 2.0], [150, 200, 240]),
    ("window frame", Role::Wall, [0.45, Y1 - 0.04, 0.95], [2.05, Y1 - 0.03, 1.0], WHITE),
    ("rug", Role::Surface, [0.8, -0.8, 0.0], [3.0, 0.8, 0.01], [150, 40, 45]),
    ("rug border", Role::Surface, [0.9, -0.7, 0.01], [2.9, 0.7, 0.012], [185, 150, 70]),
    ("rug", Role::Surface, [1.0, -0.6, 0.012], [2.8, 0.6, 0.014], [150, 40, 45]),
    ("sofa", Role::Furniture, [1.0, 1.7, 0.0], [2.8, 2.5, 0.42], TEAL),
    ("sofa", Role::Furniture, [1.0, 2.25, 0.42], [2.8, 2.5, 0.85], [35, 85, 95]),
    ("sofa", Role::Furniture, [1.0, 1.7, 0.42], [1.2, 2.25, 0.6], TEAL),
    ("sofa", Role::Furniture, [2.6, 1.7, 0.42], [2.8, 2.25, 0.6], TEAL),
];

/// The coffee table's top (its legs follow).
const TABLE_TOP: &[Furnishing] = &[(
    "table",
    Role::Furniture,
    [1.4, 0.9, 0.40],
    [2.4, 1.4, 0.45],
    WOOD,
)];

/// A low cabinet against the −y wall and a plant in the far corner.
#[rustfmt::skip]
const CORNERS: &[Furnishing] = &[
    ("cabinet", Role::Furniture, [2.5, -2.5, 0.0], [3.7, -2.05, 0.8], [205, 205, 200]),
    ("cabinet handle", Role::Furniture, [2.9, -2.07, 0.6], [3.3, -2.04, 0.63], [60, 60, 60]),
    ("plant pot", Role::Furniture, [3.9, 1.9, 0.0], [4.3, 2.3, 0.35], [175, 90, 55]),
    ("plant", Role::Furniture, [3.95, 1.95, 0.35], [4.25, 2.25, 1.1], [55, 125, 50]),
    ("plant", Role::Furniture, [3.85, 1.85, 0.7], [4.35, 2.35, 0.95], [70, 145, 60]),
];

impl Room {
    /// The room with `layout`, camera at [`DEFAULT_CAMERA_HEIGHT`].
    pub fn new(layout: Layout) -> Room {
        let (min, max) = ([X0, Y0, 0.0], [X1, Y1, H]);
        let mut o = Vec::new();
        let mut add = |(name, role, min, max, colour): Furnishing| {
            o.push(Object {
                name,
                role,
                shape: Shape::Box { min, max },
                colour,
            })
        };
        // Floor: oak planks 0.25 m wide running along x, three shades.
        const PLANKS: [[u8; 3]; 3] = [[168, 124, 80], [150, 108, 68], [181, 138, 92]];
        let mut y = min[1];
        let mut k = 0;
        while y < max[1] - 1e-9 {
            let (lo, hi) = ([min[0], y, -0.02], [max[0], y + 0.25, 0.0]);
            add(("floor", Role::Surface, lo, hi, PLANKS[k % 3]));
            y += 0.25;
            k += 1;
        }
        ROOM.iter().chain(TABLE_TOP).copied().for_each(&mut add);
        for (lx, ly) in [(1.42, 0.92), (2.33, 0.92), (1.42, 1.33), (2.33, 1.33)] {
            let (lo, hi) = ([lx, ly, 0.0], [lx + 0.05, ly + 0.05, 0.40]);
            add(("table", Role::Furniture, lo, hi, WOOD));
        }
        // Bookshelf against the +x wall, with four rows of seven books.
        add((
            "bookshelf",
            Role::Furniture,
            [4.15, -1.2, 0.0],
            [4.5, 0.2, 1.8],
            [95, 65, 40],
        ));
        const BOOKS: [[u8; 3]; 6] = [
            [160, 40, 40],
            [40, 70, 150],
            [220, 200, 170],
            [50, 120, 60],
            [200, 140, 40],
            [90, 50, 110],
        ];
        for row in 0..4 {
            let z0 = 0.1 + 0.43 * row as f64;
            for b in 0..7 {
                let y0 = -1.15 + 0.19 * b as f64;
                let tall = 0.26 + 0.03 * ((row * 7 + b) % 3) as f64;
                let (lo, hi) = ([4.12, y0, z0], [4.15, y0 + 0.17, z0 + tall]);
                add(("books", Role::Furniture, lo, hi, BOOKS[(row * 5 + b) % 6]));
            }
        }
        CORNERS.iter().copied().for_each(&mut add);

        // The cardboard box (with a tape stripe) and the ball, by layout.
        let (box_min, box_max, ball) = match layout {
            Layout::Easy => ([2.8, 0.3, 0.0], [3.2, 0.9, 0.4], [0.8, -1.9]),
            Layout::Hard => ([1.3, -0.3, 0.0], [1.7, 0.3, 0.4], [2.6, 0.0]),
            Layout::Open => ([2.8, 0.6, 0.0], [3.2, 1.2, 0.4], [2.0, 0.0]),
        };
        let cardboard = ("cardboard box", Role::CardboardBox);
        add((cardboard.0, cardboard.1, box_min, box_max, [176, 136, 88]));
        let cx = 0.5 * (box_min[0] + box_max[0]);
        let tape = (
            [cx - 0.03, box_min[1], box_max[2]],
            [cx + 0.03, box_max[1], box_max[2] + 0.004],
        );
        add((cardboard.0, cardboard.1, tape.0, tape.1, [205, 180, 135]));
        let ball_index = o.len();
        o.push(Object {
            name: "yellow ball",
            role: Role::Ball,
            shape: Shape::Sphere {
                centre: [ball[0], ball[1], BALL_RADIUS],
                radius: BALL_RADIUS,
            },
            colour: BALL_YELLOW.map(|c| c as u8),
        });
        Room {
            layout,
            objects: o,
            camera_height: DEFAULT_CAMERA_HEIGHT,
            min,
            max,
            ball: ball_index,
        }
    }

    /// Index of the ball in [`Room::objects`] (its pixel id is `entity_id(index)`).
    pub fn ball_index(&self) -> usize {
        self.ball
    }

    /// The ball's centre, room frame.
    pub fn ball(&self) -> [f64; 3] {
        match self.objects[self.ball].shape {
            Shape::Sphere { centre, .. } => centre,
            Shape::Box { .. } => unreachable!("the ball is a sphere"),
        }
    }

    /// Puts the ball on the floor at `(x, y)`.
    pub fn set_ball(&mut self, x: f64, y: f64) {
        self.objects[self.ball].shape = Shape::Sphere {
            centre: [x, y, BALL_RADIUS],
            radius: BALL_RADIUS,
        };
    }

    /// Where the car starts: the origin, facing `+x`, camera level.
    pub fn start(&self) -> CarPose {
        CarPose::default()
    }

    /// Moves the cardboard box (and its tape) by `(dx, dy)` metres on the floor.
    pub fn move_box(&mut self, dx: f64, dy: f64) {
        for o in self
            .objects
            .iter_mut()
            .filter(|o| o.role == Role::CardboardBox)
        {
            if let Shape::Box { min, max } = &mut o.shape {
                min[0] += dx;
                max[0] += dx;
                min[1] += dy;
                max[1] += dy;
            }
        }
    }

    /// The cardboard box's footprint `[x0, y0, x1, y1]` (the box itself, not its tape).
    pub fn box_footprint(&self) -> [f64; 4] {
        self.objects
            .iter()
            .find_map(|o| match (o.role, o.shape) {
                (Role::CardboardBox, Shape::Box { min, max }) => {
                    Some([min[0], min[1], max[0], max[1]])
                }
                _ => None,
            })
            .expect("every layout has a cardboard box")
    }

    /// A car of footprint `radius` fits at `(x, y)`: inside the walls, touching nothing.
    pub fn is_free(&self, x: f64, y: f64, radius: f64) -> bool {
        x - radius >= self.min[0]
            && x + radius <= self.max[0]
            && y - radius >= self.min[1]
            && y + radius <= self.max[1]
            && self.collision(x, y, radius).is_none()
    }

    /// The demo goal's photo (`configs/demo/goal.png`, `runtime/examples/mock_goal.rs`): the
    /// camera 1.2 m up, 0.6 m behind (−x) and 0.2 m left (+y) of the ball, looking at it from
    /// there and down 55°. Returns the pose and the camera height, as [`Room::goal_photo_pose`].
    pub fn demo_goal_photo(&self) -> (CarPose, f64) {
        let (back_x, left_y) = (0.6f64, 0.2f64);
        self.goal_photo_pose((-left_y).atan2(back_x), back_x.hypot(left_y), 1.2, 55.0)
    }

    /// Where a goal photo of the ball is taken from, as the paper's goal views are (the car
    /// held up in the air looking down at the target): `back` metres behind the ball along
    /// `azimuth` (radians, room frame: the direction the photographer looks), `height` metres
    /// up, looking down `down_deg`. Returns the pose and the camera height to render it at.
    pub fn goal_photo_pose(
        &self,
        azimuth: f64,
        back: f64,
        height: f64,
        down_deg: f64,
    ) -> (CarPose, f64) {
        let b = self.ball();
        let pose = CarPose {
            x: b[0] - back * azimuth.cos(),
            y: b[1] - back * azimuth.sin(),
            yaw: azimuth,
            pitch: -down_deg.to_radians(),
        };
        (pose, height)
    }

    /// The camera position of a car pose, room frame.
    pub fn camera_position(&self, pose: &CarPose) -> [f64; 3] {
        [pose.x, pose.y, self.camera_height]
    }

    /// The renderer's view for a car pose (see the module docs for the frames).
    pub fn view(&self, pose: &CarPose) -> View {
        View {
            eye: to_sim(self.camera_position(pose)),
            yaw: -pose.yaw.to_degrees(),
            pitch: -pose.pitch.to_degrees(),
        }
    }

    /// Continuous pixel coordinates of a room point seen from `pose`, or `None` behind the
    /// camera.
    pub fn project(&self, camera: &Camera, pose: &CarPose, p: [f64; 3]) -> Option<[f64; 2]> {
        camera.project(&self.view(pose), to_sim(p))
    }

    /// Whether the segment `a → b` (room frame) passes through any object but the ball.
    pub fn segment_blocked(&self, a: [f64; 3], b: [f64; 3]) -> bool {
        let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        self.objects.iter().enumerate().any(|(i, o)| {
            i != self.ball
                && match o.shape {
                    Shape::Box { min, max } => ray_aabb(a, d, &Aabb { min, max }, 1.0).is_some(),
                    Shape::Sphere { .. } => false,
                }
        })
    }

    /// The ball's centre is inside the frame of `camera` at `pose` and the line of sight to
    /// it is clear.
    pub fn ball_in_view(&self, camera: &Camera, pose: &CarPose) -> bool {
        let c = self.ball();
        let Some([px, py]) = self.project(camera, pose, c) else {
            return false;
        };
        let inside =
            (0.0..camera.width as f64).contains(&px) && (0.0..camera.height as f64).contains(&py);
        inside && !self.segment_blocked(self.camera_position(pose), c)
    }

    /// Horizontal distance from the camera to the ball's centre.
    pub fn ball_distance(&self, pose: &CarPose) -> f64 {
        let c = self.ball();
        (c[0] - pose.x).hypot(c[1] - pose.y)
    }

    /// The success rule: within [`SUCCESS_DISTANCE`] of the ball with the ball in view.
    pub fn success(&self, camera: &Camera, pose: &CarPose) -> bool {
        self.ball_distance(pose) <= SUCCESS_DISTANCE && self.ball_in_view(camera, pose)
    }

    /// Pixels of an id buffer rendered from this room that show the ball.
    pub fn ball_pixels(&self, ids: &[u32]) -> usize {
        let id = entity_id(self.ball);
        ids.iter().filter(|&&i| i == id).count()
    }

    /// Centroid `(column, row)` of the ball's pixels (pixel centres at `i + ½`) in an id
    /// buffer `width` pixels wide, and their count; `None` when the ball is not in it.
    pub fn ball_centroid(&self, ids: &[u32], width: usize) -> Option<(f64, f64, usize)> {
        let id = entity_id(self.ball);
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0usize);
        for (k, _) in ids.iter().enumerate().filter(|&(_, &i)| i == id) {
            sx += (k % width) as f64 + 0.5;
            sy += (k / width) as f64 + 0.5;
            n += 1;
        }
        (n > 0).then(|| (sx / n as f64, sy / n as f64, n))
    }

    /// The obstacle a car of footprint radius `radius` at `(x, y)` touches (walls, furniture,
    /// the cardboard box and the ball), if any.
    pub fn collision(&self, x: f64, y: f64, radius: f64) -> Option<&Object> {
        self.objects.iter().find(|o| match (o.role, o.shape) {
            (Role::Surface, _) => false,
            (_, Shape::Box { min, max }) => {
                // Only what stands on the floor below the car's top (0.3 m) is in the way.
                let dx = (min[0] - x).max(x - max[0]).max(0.0);
                let dy = (min[1] - y).max(y - max[1]).max(0.0);
                min[2] < 0.3 && dx * dx + dy * dy < radius * radius
            }
            (_, Shape::Sphere { centre, radius: r }) => {
                (centre[0] - x).hypot(centre[1] - y) < r + radius
            }
        })
    }
}

impl Renderer {
    /// Renders `room` from the car pose into `rgb` (`W·H·3`) and `ids` (`W·H`, each pixel the
    /// [`entity_id`] of the object it shows). Uses the same face rasterizer and shading as the
    /// voxel world; the ball is ray-traced per pixel inside its screen rectangle and
    /// depth-tested against the faces. Set [`Renderer::camera`] to [`car_camera`] for the
    /// car's view.
    pub fn render_room(&mut self, room: &Room, pose: &CarPose, rgb: &mut [u8], ids: &mut [u32]) {
        let view = room.view(pose);
        assert_eq!(rgb.len(), 3 * ids.len(), "rgb buffer is W·H·3");
        let (basis, th, tv) = self.begin_frame(&view, ids);
        let eye = view.eye;
        // At most six faces per box: after the first frame the face list never grows.
        self.faces.reserve(6 * room.objects.len());
        for (i, o) in room.objects.iter().enumerate() {
            let Shape::Box { min, max } = o.shape else {
                continue;
            };
            let (bmin, bmax) = (to_sim(min), to_sim(max));
            for dir in 0..6u8 {
                if let Some(origin) = self.draw_face(eye, bmin, bmax, dir, &basis, th, tv) {
                    let seed = mix32(i as u32 ^ 0x0100_0000 ^ (dir as u32) << 20);
                    self.faces
                        .push(DrawFace::new(dir, origin, o.colour, seed, entity_id(i)));
                }
            }
        }
        self.shade(rgb, ids);
        for (i, o) in room.objects.iter().enumerate() {
            if let Shape::Sphere { centre, radius } = o.shape {
                self.draw_sphere(&view, to_sim(centre), radius, i, rgb, ids);
            }
        }
    }

    /// Ray-traces a yellow sphere over the finished frame, depth-tested against it.
    fn draw_sphere(
        &mut self,
        view: &View,
        c: [f64; 3],
        r: f64,
        index: usize,
        rgb: &mut [u8],
        ids: &mut [u32],
    ) {
        let cam = self.camera;
        let (w, h) = (cam.width, cam.height);
        // Screen rectangle: the projections of the bounding cube's corners, or the whole frame
        // when the cube reaches behind the near plane.
        let (mut x0, mut x1, mut y0, mut y1) =
            (f64::INFINITY, -f64::INFINITY, f64::INFINITY, -f64::INFINITY);
        let mut whole = false;
        for k in 0..8 {
            let p = [0, 1, 2].map(|a| c[a] + if k >> a & 1 == 0 { -r } else { r });
            match cam.project(view, p) {
                Some([px, py]) => {
                    x0 = x0.min(px);
                    x1 = x1.max(px);
                    y0 = y0.min(py);
                    y1 = y1.max(py);
                }
                None => whole = true,
            }
        }
        let clamp = |v: f64, hi: usize| v.clamp(0.0, hi as f64) as usize;
        let (px0, px1, py0, py1) = if whole {
            (0, w, 0, h)
        } else {
            (
                clamp(x0.floor(), w),
                clamp(x1.ceil() + 1.0, w),
                clamp(y0.floor(), h),
                clamp(y1.ceil() + 1.0, h),
            )
        };
        let oc = [0, 1, 2].map(|a| (view.eye[a] - c[a]) as f32);
        let cc = oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2] - (r * r) as f32;
        let (inv_r, id) = (1.0 / r as f32, entity_id(index));
        // Light from above and from the room's −x side (where the car starts).
        let light = {
            let l = [0.2f32, 1.0, -0.6];
            let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
            l.map(|x| x / n)
        };
        for py in py0..py1 {
            for px in px0..px1 {
                let k = py * w + px;
                let d = self.ray(py, px);
                let a = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                let b = d[0] * oc[0] + d[1] * oc[1] + d[2] * oc[2];
                let disc = b * b - a * cc;
                if disc < 0.0 {
                    continue;
                }
                let t = (-b - disc.sqrt()) / a;
                if t <= NEAR || t >= self.depth[k] {
                    continue;
                }
                self.depth[k] = t;
                let n = [0, 1, 2].map(|i| (oc[i] + t * d[i]) * inv_r);
                let lambert = (n[0] * light[0] + n[1] * light[1] + n[2] * light[2]).max(0.0);
                let s = 0.6 + 0.4 * lambert;
                ids[k] = id;
                for ch in 0..3 {
                    rgb[3 * k + ch] = (BALL_YELLOW[ch] * s).min(255.0) as u8;
                }
            }
        }
    }
}
