//! `mock[:LAYOUT][:N]`: the simulator's car room (feature `mock-camera`).

use std::sync::Arc;

use super::{CameraError, Frame, FrameSource, MockLayout};
use crate::clock::{self, Clock};
use firmware_bridge::MockCarServer;
use voxel_sim::render::Renderer;
use voxel_sim::room::{car_camera, CarPose, Layout, Room};

/// Where the mock camera is: car position on the floor (m), yaw (rad, counter-clockwise from
/// +x, i.e. positive turns left) and camera pitch (rad, positive looks up).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    pub x: f32,
    pub y: f32,
    pub yaw: f32,
    pub pitch: f32,
}

impl Pose {
    fn car(&self) -> CarPose {
        CarPose {
            x: f64::from(self.x),
            y: f64::from(self.y),
            yaw: f64::from(self.yaw),
            pitch: f64::from(self.pitch),
        }
    }
}

/// The mock camera: the simulator's car room ([`voxel_sim::room`]: floor, walls, furniture, a
/// cardboard box and a yellow ball, in the car's odometry frame, metres) rendered by the
/// simulator's rasterizer from the car's pose, with its 110° horizontal field of view and
/// square pixels. The image is a pure function of size, layout, camera height and pose;
/// stamps use the wall clock. Each frame also leaves its exact instance-id buffer in
/// [`MockCamera::ids`], so tests know which pixels show the ball.
#[derive(Debug)]
pub struct MockCamera {
    width: u32,
    height: u32,
    room: Room,
    renderer: Renderer,
    ids: Vec<u32>,
    pose: Pose,
    /// Where the car's odometry origin is in the room (see [`MockCamera::set_start`]).
    start: CarPose,
    seq: u64,
    /// End the stream after this many frames (`mock:N`).
    pub frame_limit: Option<u64>,
    clock: Arc<dyn Clock>,
}

impl MockCamera {
    /// The [`Layout::Easy`] room (the paper's first task) at `width × height`.
    pub fn new(width: u32, height: u32) -> Self {
        Self::with_layout(width, height, Layout::Easy)
    }

    pub fn with_layout(width: u32, height: u32, layout: Layout) -> Self {
        Self {
            width,
            height,
            room: Room::new(layout),
            renderer: Renderer::new(car_camera(width as usize, height as usize)),
            ids: vec![0; width as usize * height as usize],
            pose: Pose::default(),
            start: CarPose::default(),
            seq: 0,
            frame_limit: None,
            clock: clock::system(),
        }
    }

    /// Stamp frames with `clock` instead of the system clock.
    pub fn with_clock(mut self, clock: Arc<dyn Clock>) -> Self {
        self.clock = clock;
        self
    }

    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Move the camera: position (m), yaw (rad, CCW positive), pitch (rad, up positive).
    pub fn set_pose(&mut self, x: f32, y: f32, yaw: f32, pitch: f32) {
        self.pose = Pose { x, y, yaw, pitch };
    }

    pub fn pose(&self) -> Pose {
        self.pose
    }

    /// Where the car starts in the room: [`follow_mock_car`] places the camera at this pose
    /// composed with the car's odometry (which starts at zero), so a trial can start anywhere
    /// (`mock:LAYOUT:start=SEED` uses [`voxel_sim::room::trial_start`]). Default: the origin.
    pub fn set_start(&mut self, start: CarPose) {
        self.start = start;
    }

    pub fn start(&self) -> CarPose {
        self.start
    }

    pub fn room(&self) -> &Room {
        &self.room
    }

    /// The scene, to move the ball or set the camera height.
    pub fn room_mut(&mut self) -> &mut Room {
        &mut self.room
    }

    /// Put the ball on the floor at `(x, y)`.
    pub fn set_ball(&mut self, x: f32, y: f32) {
        self.room.set_ball(f64::from(x), f64::from(y));
    }

    /// Where a room point appears, `(column, row)` in pixels (pixel centres at `i + 0.5`), or
    /// `None` behind the camera.
    pub fn project(&self, p: [f32; 3]) -> Option<(f32, f32)> {
        self.room
            .project(&self.renderer.camera, &self.pose.car(), p.map(f64::from))
            .map(|[x, y]| (x as f32, y as f32))
    }

    /// Where the ball centre appears (see [`Self::project`]).
    pub fn ball_pixel(&self) -> Option<(f32, f32)> {
        self.project(self.room.ball().map(|c| c as f32))
    }

    /// The instance ids of the last rendered frame (`height × width`; see
    /// [`voxel_sim::room`]).
    pub fn ids(&self) -> &[u32] {
        &self.ids
    }

    /// How many pixels of the last rendered frame show the ball.
    pub fn ball_pixels(&self) -> usize {
        self.room.ball_pixels(&self.ids)
    }

    /// The room's success rule at the current pose: within 0.5 m of the ball, ball in view.
    pub fn success(&self) -> bool {
        self.room.success(&self.renderer.camera, &self.pose.car())
    }

    /// What the car touches at the current pose (its footprint,
    /// [`voxel_sim::room::CAR_RADIUS_M`]): a wall, furniture, the box or the ball, by name.
    pub fn collision(&self) -> Option<&'static str> {
        let p = self.pose.car();
        self.room
            .collision(p.x, p.y, voxel_sim::room::CAR_RADIUS_M)
            .map(|o| o.name)
    }

    /// Render the demo goal photo into `rgb` (the car held 1.2 m up, 0.6 m behind and 0.2 m
    /// left of the ball, looking down 55° at it: [`Room::demo_goal_photo`]) and return the
    /// ball's exact mask (`height × width`, true on ball pixels). The camera's pose and height
    /// are restored afterwards.
    pub fn render_demo_goal(&mut self, rgb: &mut Vec<u8>) -> Vec<bool> {
        let (saved_pose, saved_height) = (self.pose, self.room.camera_height);
        let (pose, height) = self.room.demo_goal_photo();
        self.room.camera_height = height;
        self.set_pose(
            pose.x as f32,
            pose.y as f32,
            pose.yaw as f32,
            pose.pitch as f32,
        );
        self.render_into(rgb);
        let ball = voxel_sim::render::entity_id(self.room.ball_index());
        let mask = self.ids.iter().map(|&id| id == ball).collect();
        self.pose = saved_pose;
        self.room.camera_height = saved_height;
        mask
    }

    /// Render the current pose into `rgb` (`height × width × 3`, resized as needed).
    pub fn render_into(&mut self, rgb: &mut Vec<u8>) {
        let (w, h) = (self.width as usize, self.height as usize);
        rgb.resize(w * h * 3, 0);
        self.ids.resize(w * h, 0);
        let pose = self.pose.car();
        self.renderer
            .render_room(&self.room, &pose, rgb, &mut self.ids);
    }
}

impl FrameSource for MockCamera {
    fn next_frame_into(&mut self, frame: &mut Frame) -> Result<bool, CameraError> {
        if self.frame_limit.is_some_and(|n| self.seq >= n) {
            return Ok(false);
        }
        self.render_into(&mut frame.rgb);
        frame.width = self.width;
        frame.height = self.height;
        frame.capture_time = self.clock.now();
        frame.stamp_ns = self.clock.unix_ns();
        frame.seq = self.seq;
        self.seq += 1;
        Ok(true)
    }
}

impl From<MockLayout> for Layout {
    fn from(l: MockLayout) -> Layout {
        match l {
            MockLayout::Easy => Layout::Easy,
            MockLayout::Hard => Layout::Hard,
            MockLayout::Open => Layout::Open,
        }
    }
}

/// Points the mock camera where the mock car is: its odometry pose and camera pitch. Called
/// before every capture, this closes the loop: what the policy commands moves the car, which
/// moves the view.
pub fn follow_mock_car(cam: &mut MockCamera, mock: &MockCarServer) {
    let car = mock.car();
    let p = car.pose();
    let odom = CarPose {
        x: p.x,
        y: p.y,
        yaw: p.yaw,
        pitch: 0.0,
    };
    let room = cam.start.compose(&odom);
    cam.set_pose(
        room.x as f32,
        room.y as f32,
        room.yaw as f32,
        (car.camera_pitch_deg() as f32).to_radians(),
    );
}
