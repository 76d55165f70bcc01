//! The car's room: layouts, the success rule, exact ids, and the closed-loop optics (yawing
//! the car moves the ball across the view the right way).

use std::f64::consts::PI;
use voxel_sim::render::{entity_id, PixelId, Renderer};
use voxel_sim::room::{car_camera, CarPose, Layout, Role, Room, SUCCESS_DISTANCE};

const W: usize = 320;
const H: usize = 180;

struct Frame {
    rgb: Vec<u8>,
    ids: Vec<u32>,
}

fn render(r: &mut Renderer, room: &Room, pose: CarPose) -> Frame {
    let mut f = Frame {
        rgb: vec![0; 3 * W * H],
        ids: vec![0; W * H],
    };
    r.render_room(room, &pose, &mut f.rgb, &mut f.ids);
    f
}

fn renderer() -> Renderer {
    Renderer::new(car_camera(W, H))
}

/// Centroid (column, row) and count of the ball's pixels.
fn ball_centroid(room: &Room, f: &Frame) -> Option<(f64, f64, usize)> {
    room.ball_centroid(&f.ids, W)
}

fn yaw(deg: f64) -> CarPose {
    CarPose {
        yaw: deg.to_radians(),
        ..CarPose::default()
    }
}

#[test]
fn car_camera_has_the_papers_110_degree_field_at_640x360() {
    let c = car_camera(640, 360);
    let (th, tv) = c.tan_half();
    assert!((th.atan().to_degrees() * 2.0 - 110.0).abs() < 1e-9);
    assert!((tv / th - 360.0 / 640.0).abs() < 1e-12, "square pixels");
    assert!((c.vfov_deg - 77.6).abs() < 0.1, "vfov {}", c.vfov_deg);
}

#[test]
fn layouts_parse_and_name_themselves() {
    for l in Layout::ALL {
        assert_eq!(l.name().parse::<Layout>().unwrap(), l);
    }
    let err = "medium".parse::<Layout>().unwrap_err().to_string();
    assert!(err.contains("medium") && err.contains("easy"), "{err}");
}

#[test]
fn every_pixel_is_a_room_object_and_the_ball_matches_its_projection() {
    let room = Room::new(Layout::Open);
    let mut r = renderer();
    let f = render(&mut r, &room, room.start());
    for &id in &f.ids {
        match PixelId::decode(id) {
            PixelId::Entity(i) => assert!((i as usize) < room.objects.len()),
            other => panic!("a closed room shows only its objects, got {other:?}"),
        }
    }
    // Floor, walls, furniture, box and ball are all in the picture, in many colours.
    let seen: std::collections::BTreeSet<u32> = f.ids.iter().copied().collect();
    for role in [
        Role::Surface,
        Role::Wall,
        Role::Furniture,
        Role::CardboardBox,
        Role::Ball,
    ] {
        assert!(
            room.objects
                .iter()
                .enumerate()
                .any(|(i, o)| o.role == role && seen.contains(&entity_id(i))),
            "nothing of {role:?} in view"
        );
    }
    let mut colours: Vec<&[u8]> = f.rgb.chunks_exact(3).collect();
    colours.sort();
    colours.dedup();
    assert!(colours.len() > 100, "{} colours", colours.len());

    let (cx, cy, n) = ball_centroid(&room, &f).expect("ball in view");
    let [px, py] = room.project(&r.camera, &room.start(), room.ball()).unwrap();
    assert!(
        (cx - px).abs() < 1.0 && (cy - py).abs() < 1.0,
        "{cx},{cy} vs {px},{py}"
    );
    assert!(
        (cx - W as f64 / 2.0).abs() < 1.0,
        "straight ahead is the centre column"
    );
    // A 0.2 m ball at 2 m with a 110° lens at 320 px: about 14 px across.
    let expected = PI * (0.1 / 2.0 * (W as f64 / 2.0) / (55f64.to_radians().tan())).powi(2);
    assert!(
        (n as f64 - expected).abs() < 0.25 * expected,
        "{n} ball pixels, expected about {expected:.0}"
    );
    // Ball pixels are yellow.
    let k = (py as usize) * W + px as usize;
    let p = &f.rgb[3 * k..3 * k + 3];
    assert!(p[0] > 150 && p[1] > 120 && p[2] < 60, "ball pixel {p:?}");
}

#[test]
fn frames_are_bit_identical_for_the_same_pose() {
    let room = Room::new(Layout::Hard);
    let mut a = renderer();
    let mut b = renderer();
    let pose = CarPose {
        x: 0.4,
        y: -0.3,
        yaw: 0.2,
        pitch: -0.1,
    };
    let (fa, fb) = (render(&mut a, &room, pose), render(&mut b, &room, pose));
    assert_eq!(fa.rgb, fb.rgb);
    assert_eq!(fa.ids, fb.ids);
    let _ = render(&mut a, &room, room.start());
    assert_eq!(
        render(&mut a, &room, pose).rgb,
        fa.rgb,
        "no state leaks between frames"
    );
}

/// Easy: the ball is off to the right; yawing right (clockwise, negative yaw) brings it in
/// on the right edge and then sweeps it leftwards across the view; yawing back moves it right.
#[test]
fn easy_a_rightward_yaw_brings_the_ball_into_view_and_sweeps_it_left() {
    let room = Room::new(Layout::Easy);
    let mut r = renderer();
    assert!(ball_centroid(&room, &render(&mut r, &room, room.start())).is_none());
    assert!(!room.ball_in_view(&r.camera, &room.start()));
    // Turning left only takes it further away.
    assert!(ball_centroid(&room, &render(&mut r, &room, yaw(30.0))).is_none());

    let mut last = f64::INFINITY;
    for deg in [-20.0, -35.0, -50.0, -65.0] {
        let (cx, _, n) = ball_centroid(&room, &render(&mut r, &room, yaw(deg)))
            .unwrap_or_else(|| panic!("ball not in view at yaw {deg}°"));
        assert!(n > 10, "{n} pixels at {deg}°");
        assert!(
            cx < last - 10.0,
            "yaw {deg}°: ball at column {cx}, was {last}"
        );
        assert!(room.ball_in_view(&r.camera, &yaw(deg)));
        last = cx;
    }
    // At −65° the ball (bearing −67°) is 2° right of centre: about 3 px at 320 px / 110°.
    let dx = last - W as f64 / 2.0;
    assert!(dx > 0.0 && dx < 8.0, "ball {dx} px from the centre column");
}

#[test]
fn hard_the_box_hides_the_ball_until_the_car_goes_around() {
    let room = Room::new(Layout::Hard);
    let mut r = renderer();
    for deg in [-40.0, -20.0, -5.0, 0.0, 5.0, 20.0, 40.0] {
        let f = render(&mut r, &room, yaw(deg));
        assert_eq!(room.ball_pixels(&f.ids), 0, "ball visible at yaw {deg}°");
        assert!(!room.ball_in_view(&r.camera, &yaw(deg)));
    }
    // Pitching the camera doesn't help either.
    let up = CarPose {
        pitch: 0.3,
        ..room.start()
    };
    assert_eq!(room.ball_pixels(&render(&mut r, &room, up).ids), 0);
    // Around the box on the left, turned toward the ball: in view.
    let b = room.ball();
    let (x, y) = (1.5, 0.9);
    let around = CarPose {
        x,
        y,
        yaw: (b[1] - y).atan2(b[0] - x),
        pitch: 0.0,
    };
    let f = render(&mut r, &room, around);
    assert!(room.ball_pixels(&f.ids) > 30);
    assert!(room.ball_in_view(&r.camera, &around));
    assert!(!room.success(&r.camera, &around), "1.4 m is too far");
}

#[test]
fn success_needs_both_distance_and_view() {
    let room = Room::new(Layout::Hard);
    let cam = car_camera(640, 360);
    let b = room.ball();
    let near = CarPose {
        x: b[0] - 0.4,
        ..CarPose::default()
    };
    assert!(room.ball_distance(&near) <= SUCCESS_DISTANCE);
    assert!(room.success(&cam, &near));
    let turned_away = CarPose { yaw: PI, ..near };
    assert!(!room.success(&cam, &turned_away), "ball behind the camera");
    let just_out = CarPose {
        x: b[0] - 0.51,
        ..CarPose::default()
    };
    assert!(!room.success(&cam, &just_out));
    assert!(!room.success(&cam, &room.start()));
}

#[test]
fn pitching_up_moves_the_ball_down_the_image() {
    let room = Room::new(Layout::Open);
    let mut r = renderer();
    let (_, y0, _) = ball_centroid(&room, &render(&mut r, &room, room.start())).unwrap();
    let up = CarPose {
        pitch: 0.2,
        ..room.start()
    };
    let (_, y1, _) = ball_centroid(&room, &render(&mut r, &room, up)).unwrap();
    assert!(y1 > y0 + 5.0, "row {y1}, was {y0}");
}

#[test]
fn collisions_name_the_obstacle() {
    let room = Room::new(Layout::Hard);
    assert!(
        room.collision(0.0, 0.0, 0.15).is_none(),
        "the start is free"
    );
    assert_eq!(
        room.collision(1.5, 0.0, 0.15).unwrap().name,
        "cardboard box"
    );
    assert_eq!(room.collision(4.45, 1.0, 0.15).unwrap().name, "wall +x");
    assert_eq!(room.collision(1.9, 2.0, 0.15).unwrap().name, "sofa");
    // The rug is flat: driving over it is fine.
    assert!(room.collision(2.0, -0.5, 0.15).is_none());
}

#[test]
fn trial_starts_are_pure_bounded_and_varied() {
    use voxel_sim::room::{trial_start, TRIAL_START_OFFSET_M, TRIAL_START_YAW_DEG};
    assert_eq!(
        trial_start(0),
        CarPose::default(),
        "seed 0 is the layout's own start"
    );
    let poses: Vec<CarPose> = (1..=12).map(trial_start).collect();
    for (i, p) in poses.iter().enumerate() {
        assert_eq!(*p, trial_start(i as u64 + 1), "pure");
        assert!(
            p.x.abs() <= TRIAL_START_OFFSET_M && p.y.abs() <= TRIAL_START_OFFSET_M,
            "{p:?}"
        );
        assert!(
            p.yaw.to_degrees().abs() <= TRIAL_START_YAW_DEG && p.pitch == 0.0,
            "{p:?}"
        );
        for q in &poses[..i] {
            assert_ne!(p, q, "every seed its own pose");
        }
    }
    // They spread over the range, not bunched at one corner.
    let (lo, hi) = poses
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), p| (l.min(p.x), h.max(p.x)));
    assert!(hi - lo > TRIAL_START_OFFSET_M, "{lo}..{hi}");
}

#[test]
fn composing_a_start_with_odometry_moves_in_the_start_frame() {
    let start = CarPose {
        x: 1.0,
        y: -0.5,
        yaw: PI / 2.0,
        pitch: 0.0,
    };
    // 1 m forward and 0.5 m left in the car's odometry, turned 10° left, camera 5° up.
    let odom = CarPose {
        x: 1.0,
        y: 0.5,
        yaw: 10f64.to_radians(),
        pitch: 5f64.to_radians(),
    };
    let p = start.compose(&odom);
    // Facing +y at the start: forward is +y, left is −x.
    assert!(
        (p.x - 0.5).abs() < 1e-12 && (p.y - 0.5).abs() < 1e-12,
        "{p:?}"
    );
    assert!((p.yaw - (PI / 2.0 + 10f64.to_radians())).abs() < 1e-12);
    assert_eq!(p.pitch, odom.pitch);
    assert_eq!(CarPose::default().compose(&odom), odom);
}

#[test]
fn the_box_moves_with_its_tape_and_is_in_the_way_where_it_lands() {
    let mut room = Room::new(Layout::Hard);
    let f = room.box_footprint();
    assert!(room
        .collision(0.5 * (f[0] + f[2]), 0.5 * (f[1] + f[3]), 0.1)
        .is_some());
    room.move_box(-1.0, 1.0);
    let g = room.box_footprint();
    assert_eq!(g, [f[0] - 1.0, f[1] + 1.0, f[2] - 1.0, f[3] + 1.0]);
    let (cx, cy) = (0.5 * (g[0] + g[2]), 0.5 * (g[1] + g[3]));
    assert_eq!(
        room.collision(cx, cy, 0.1).map(|o| o.role),
        Some(Role::CardboardBox)
    );
    assert!(
        room.is_free(0.5 * (f[0] + f[2]), 0.5 * (f[1] + f[3]), 0.1),
        "where it was"
    );
    // Every box part moved: nothing of it is left at the old place.
    assert!(room
        .objects
        .iter()
        .filter(|o| o.role == Role::CardboardBox)
        .all(|o| match o.shape {
            voxel_sim::room::Shape::Box { min, .. } => min[0] < f[0],
            _ => false,
        }));
    assert!(
        !room.is_free(room.min[0] + 0.05, 0.0, 0.1),
        "a wall is not free"
    );
}

#[test]
fn the_goal_photo_looks_at_the_ball_from_above() {
    let mut room = Room::new(Layout::Easy);
    let b = room.ball();
    let (pose, height) = room.goal_photo_pose(0.3, 0.7, 1.2, 55.0);
    assert!(((b[0] - pose.x).hypot(b[1] - pose.y) - 0.7).abs() < 1e-12);
    assert!((pose.yaw - 0.3).abs() < 1e-12 && (pose.pitch + 55f64.to_radians()).abs() < 1e-12);
    room.camera_height = height;
    let mut r = Renderer::new(car_camera(W, H));
    let f = render(&mut r, &room, pose);
    let (cx, _cy, n) = ball_centroid(&room, &f).expect("the ball is in the photo");
    assert!(n > 100, "{n} pixels");
    assert!(
        (cx - W as f64 / 2.0).abs() < 0.1 * W as f64,
        "centred: {cx}"
    );
}
