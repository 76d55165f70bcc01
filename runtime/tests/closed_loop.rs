//! Closed loop without hardware: the mock car on a real PTY, driven through the host link
//! (the real protocol code), and the mock camera rendering the simulator's room from the mock
//! car's odometry pose each frame, exactly as `edge-run --camera mock --bridge mock` does
//! ([`runtime::edge::follow_mock_car`]).

use firmware_bridge::{open_endpoint, CarConfig, CarLink, Endpoint, MockCarServer};
use runtime::camera::{FrameSource, MockCamera};
use runtime::edge::follow_mock_car;
use voxel_sim::room::Layout;

const W: u32 = 320;
const H: u32 = 180;

struct Rig {
    server: MockCarServer,
    link: CarLink,
    cam: MockCamera,
    frame: runtime::camera::Frame,
}

impl Rig {
    fn new(layout: Layout) -> Rig {
        let cfg = CarConfig::embedded_default();
        let server = MockCarServer::spawn_pty(cfg.clone()).expect("mock car on a PTY");
        let endpoint = Endpoint::Serial {
            path: server.tty_path().expect("a PTY path").to_string(),
            baud: 115_200,
        };
        let (transport, none) = open_endpoint(&endpoint, &cfg).expect("open the PTY");
        assert!(none.is_none());
        let link = CarLink::connect(transport, cfg.clone()).expect("handshake");
        let mut cam = MockCamera::with_layout(W, H, layout);
        cam.room_mut().camera_height = cfg.geometry.camera_height_m;
        Rig {
            server,
            link,
            cam,
            frame: runtime::camera::Frame::new(),
        }
    }

    /// Capture as the edge loop does: follow the car, then take the next frame. Returns the
    /// ball's centroid column and pixel count.
    fn look(&mut self) -> Option<(f32, usize)> {
        follow_mock_car(&mut self.cam, &self.server);
        assert!(self.cam.next_frame_into(&mut self.frame).unwrap());
        let (x, _, n) = self.cam.room().ball_centroid(self.cam.ids(), W as usize)?;
        Some((x as f32, n))
    }
}

/// The acceptance test: yawing the car moves the ball across the rendered view the right way.
/// Easy room: the ball starts off to the right; yawing right brings it in at the right and
/// sweeps it leftwards; yawing back left moves it right again. Then drive to it: success.
#[test]
fn yawing_the_mock_car_moves_the_ball_across_the_view_the_right_way() {
    let mut rig = Rig::new(Layout::Easy);
    assert!(
        rig.look().is_none(),
        "the easy room starts with the ball out of view"
    );
    assert!(!rig.cam.success());

    rig.link.rotate(-25.0).unwrap(); // clockwise: to the right
    let (x1, n1) = rig
        .look()
        .expect("a rightward yaw brings the ball into view");
    assert!(x1 > W as f32 / 2.0, "it enters on the right: column {x1}");
    assert!(n1 > 10);
    let yaw = rig.server.car().pose().yaw.to_degrees();
    assert!((yaw + 25.0).abs() < 0.5, "the car turned: yaw {yaw}°");

    rig.link.rotate(-20.0).unwrap();
    let (x2, _) = rig.look().unwrap();
    assert!(
        x2 < x1 - 20.0,
        "yawing further right moves it left: {x1} → {x2}"
    );

    rig.link.rotate(10.0).unwrap();
    let (x3, _) = rig.look().unwrap();
    assert!(
        x3 > x2 + 10.0,
        "yawing back left moves it right: {x2} → {x3}"
    );

    // Face the ball and drive up to it; the room's success rule holds at the end.
    let ball = rig.cam.room().ball();
    let p = rig.server.car().pose();
    let bearing = (ball[1] - p.y).atan2(ball[0] - p.x);
    rig.link.rotate((bearing - p.yaw).to_degrees()).unwrap();
    let (xc, _) = rig.look().unwrap();
    assert!(
        (xc - W as f32 / 2.0).abs() < 3.0,
        "facing the ball: column {xc}"
    );
    let dist = (ball[0] - p.x).hypot(ball[1] - p.y);
    rig.link.translate(dist - 0.35, 0.0).unwrap();
    let (_, near) = rig.look().unwrap();
    assert!(near > 8 * n1, "close up the ball is big: {near} px vs {n1}");
    assert!(rig.cam.success(), "within 0.5 m with the ball in view");
}

/// Hard room: the box hides the ball from the start whichever way the car yaws; strafing left
/// past the box and turning toward the ball reveals it.
#[test]
fn hard_room_needs_a_detour() {
    let mut rig = Rig::new(Layout::Hard);
    for turn in [0.0, 15.0, -30.0] {
        if turn != 0.0 {
            rig.link.rotate(turn).unwrap();
        }
        assert!(rig.look().is_none(), "ball visible after turning {turn}°");
    }
    rig.link.rotate(15.0).unwrap(); // back to facing +x
    rig.link.translate(0.0, 0.8).unwrap(); // strafe left (Mecanum)
    let ball = rig.cam.room().ball();
    let p = rig.server.car().pose();
    let bearing = (ball[1] - p.y).atan2(ball[0] - p.x);
    rig.link.rotate((bearing - p.yaw).to_degrees()).unwrap();
    let (_, n) = rig.look().expect("past the box, the ball is in view");
    assert!(n > 10, "{n} ball pixels");
}
