//! Mob models: every kind drawn as textured parts with exact ids, turned continuously by its
//! yaw, hidden by blocks in front of it.
use voxel_sim::block::Block;
use voxel_sim::mob::{Mob, MobKind};
use voxel_sim::model::body_centre;
use voxel_sim::render::{entity_id, Camera, Renderer, View};
use voxel_sim::{World, WorldGen};

const W: usize = 160;
const H: usize = 160;

fn frame(r: &mut Renderer, world: &World, view: &View, mobs: &[Mob]) -> (Vec<u8>, Vec<u32>) {
    let n = r.camera.width * r.camera.height;
    let (mut rgb, mut ids) = (vec![0u8; 3 * n], vec![0u32; n]);
    r.render(world, view, mobs, &mut rgb, &mut ids);
    (rgb, ids)
}

/// A still mob standing on the superflat ground (top at y = 4).
fn mob(kind: MobKind, x: f64, z: f64, yaw: f64) -> Mob {
    let mut m = Mob::new(kind, [x, 4.0, z]);
    m.wander = false;
    m.body.yaw = yaw;
    m
}

/// Looking +z from `dist` blocks in front of `target`, straight at it.
fn view_at(target: [f64; 3], dist: f64, rise: f64) -> View {
    View {
        eye: [target[0], target[1] + rise, target[2] - dist],
        yaw: 0.0,
        pitch: rise.atan2(dist).to_degrees(),
    }
}

/// Horizontal extent in pixels of the pixels with id `id`.
fn width_of(ids: &[u32], id: u32) -> usize {
    let cols: Vec<usize> = (0..ids.len())
        .filter(|&p| ids[p] == id)
        .map(|p| p % W)
        .collect();
    match (cols.iter().min(), cols.iter().max()) {
        (Some(a), Some(b)) => b - a + 1,
        _ => 0,
    }
}

#[test]
fn every_kind_is_drawn_with_its_id_and_a_texture() {
    let world = World::new(WorldGen::flat());
    let mut r = Renderer::new(Camera::new(W, H));
    let id = entity_id(0);
    for kind in MobKind::ALL {
        // Three-quarter view from the front-left, from a little above.
        let m = mob(kind, 0.5, 0.5, 150.0);
        let (bw, bh) = kind.size();
        let centre = body_centre(kind, &m.body);
        let dist = 1.5 + 2.5 * bh;
        let view = view_at(centre, dist, 0.4 * bh);
        let (rgb0, ids0) = frame(&mut r, &world, &view, &[]);
        let (rgb, ids) = frame(&mut r, &world, &view, std::slice::from_ref(&m));

        // Exact ids: a pixel changed (colour or id) exactly where the mob's id is.
        for p in 0..W * H {
            let changed = ids[p] != ids0[p] || rgb[3 * p..3 * p + 3] != rgb0[3 * p..3 * p + 3];
            assert_eq!(
                changed,
                ids[p] == id,
                "{kind:?}: pixel {p} changed without the id"
            );
        }
        // Plausible coverage against the box's projected area at that distance.
        let count = ids.iter().filter(|&&i| i == id).count();
        let ppb = H as f64 / (2.0 * 35f64.to_radians().tan() * dist);
        let area = bw * bh * ppb * ppb;
        assert!(
            count as f64 > 0.15 * area && (count as f64) < 4.0 * area,
            "{kind:?}: {count} pixels, box area {area:.0}"
        );
        // The body part's centre shows the mob.
        let [px, py] = r.camera.project(&view, centre).expect("in front");
        assert_eq!(
            ids[py as usize * W + px as usize],
            id,
            "{kind:?}: body centre"
        );
        // Textured: many colours (not one colour under a few shades).
        let colours: std::collections::BTreeSet<[u8; 3]> = (0..W * H)
            .filter(|&p| ids[p] == id)
            .map(|p| [rgb[3 * p] >> 5, rgb[3 * p + 1] >> 5, rgb[3 * p + 2] >> 5])
            .collect();
        assert!(colours.len() >= 5, "{kind:?}: {} colours", colours.len());
    }
}

/// The colours of `kind`'s pixels seen from the front (it faces +z, the eye looks −z), from a
/// little above.
fn front_pixels(r: &mut Renderer, kind: MobKind) -> Vec<[u8; 3]> {
    let world = World::new(WorldGen::flat());
    let m = mob(kind, 0.5, 0.5, 0.0);
    let centre = body_centre(kind, &m.body);
    let bh = kind.size().1;
    let view = View {
        eye: [0.5, centre[1] + 0.3 * bh, 0.5 + 1.0 + 1.5 * bh],
        yaw: 180.0,
        pitch: 10.0,
    };
    let (rgb, ids) = frame(r, &world, &view, &[m]);
    (0..W * H)
        .filter(|&p| ids[p] == entity_id(0))
        .map(|p| [rgb[3 * p], rgb[3 * p + 1], rgb[3 * p + 2]])
        .collect()
}

#[test]
fn textures_make_the_kinds_recognisable() {
    let mut r = Renderer::new(Camera::new(W, H));
    let has = |px: &[[u8; 3]], f: &dyn Fn([i32; 3]) -> bool| {
        px.iter().filter(|c| f(c.map(|x| x as i32))).count() >= 4
    };
    let dark = |c: [i32; 3]| c.iter().all(|&x| x < 70);
    let pale = |c: [i32; 3]| c.iter().all(|&x| x > 150);

    let cow = front_pixels(&mut r, MobKind::Cow);
    assert!(
        has(&cow, &dark) && has(&cow, &pale),
        "cow: black and white patches"
    );
    let sheep = front_pixels(&mut r, MobKind::Sheep);
    assert!(
        has(&sheep, &pale) && has(&sheep, &dark),
        "sheep: wool and eyes"
    );
    let pig = front_pixels(&mut r, MobKind::Pig);
    assert!(has(&pig, &|c| c[0] > c[1] + 40), "pig: pink");
    assert!(has(&pig, &dark), "pig: eyes or nostrils");
    let zombie = front_pixels(&mut r, MobKind::Zombie);
    assert!(
        has(&zombie, &|c| c[1] > c[0] + 30 && c[1] > c[2] + 30),
        "zombie: green skin"
    );
    assert!(
        has(&zombie, &|c| c[1] > c[0] + 60 && c[2] > c[0] + 60),
        "zombie: cyan shirt"
    );
    assert!(
        has(&zombie, &|c| c[2] > c[0] + 40 && c[2] > c[1] + 40),
        "zombie: blue legs"
    );
    let skeleton = front_pixels(&mut r, MobKind::Skeleton);
    assert!(
        has(&skeleton, &pale) && has(&skeleton, &dark),
        "skeleton: bones and gaps"
    );
    let spider = front_pixels(&mut r, MobKind::Spider);
    assert!(has(&spider, &|c| c[0] > c[1] + 80), "spider: red eyes");
    assert!(
        spider.iter().filter(|c| dark(c.map(|x| x as i32))).count() * 2 > spider.len(),
        "spider: mostly dark"
    );
    let chicken = front_pixels(&mut r, MobKind::Chicken);
    assert!(
        has(&chicken, &|c| c[0] > 150 && c[2] < 80),
        "chicken: yellow beak"
    );
}

#[test]
fn the_model_turns_with_the_body_yaw() {
    let world = World::new(WorldGen::flat());
    let mut r = Renderer::new(Camera::new(W, H));
    let id = entity_id(0);
    let centre = body_centre(MobKind::Cow, &mob(MobKind::Cow, 0.5, 4.5, 0.0).body);
    let view = view_at(centre, 4.0, 0.8);
    let ids_at =
        |r: &mut Renderer, yaw: f64| frame(r, &world, &view, &[mob(MobKind::Cow, 0.5, 4.5, yaw)]).1;
    let (a, b) = (ids_at(&mut r, 0.0), ids_at(&mut r, 37.0));
    let union = (0..W * H).filter(|&p| a[p] == id || b[p] == id).count();
    let differ = (0..W * H).filter(|&p| (a[p] == id) != (b[p] == id)).count();
    assert!(
        differ * 10 > union,
        "yaw 0 and 37 silhouettes barely differ: {differ} of {union}"
    );
    // Seen end-on (yaw 0, facing away) a cow is narrow; side-on (yaw 90) it is long, and in
    // between (not snapped to 90°) in between.
    let (end_on, side_on, slanted) = (
        width_of(&a, id),
        width_of(&ids_at(&mut r, 90.0), id),
        width_of(&b, id),
    );
    assert!(
        side_on as f64 > 1.5 * end_on as f64,
        "side-on {side_on} px vs end-on {end_on} px"
    );
    assert!(
        end_on < slanted && slanted < side_on,
        "{end_on} < {slanted} < {side_on}"
    );
}

#[test]
fn a_wall_hides_the_mob() {
    let mut world = World::new(WorldGen::flat());
    let mut r = Renderer::new(Camera::new(W, H));
    let m = mob(MobKind::Cow, 0.5, 4.5, 30.0);
    let view = view_at([0.5, 4.8, 4.5], 5.0, 0.0);
    let seen = |r: &mut Renderer, world: &World| {
        let (_, ids) = frame(r, world, &view, std::slice::from_ref(&m));
        ids.iter().filter(|&&i| i == entity_id(0)).count()
    };
    assert!(seen(&mut r, &world) > 200, "cow not drawn without the wall");
    // A 5×4 stone wall at z = 1, between the eye (z = −0.5) and the cow (z = 4.5).
    for x in -2..=2 {
        for y in 4..8 {
            world.set(x, y, 1, Block::Stone);
        }
    }
    assert_eq!(seen(&mut r, &world), 0, "cow drawn through the wall");
}

#[test]
fn a_mob_outside_the_view_or_beyond_the_view_distance_is_not_drawn() {
    let world = World::new(WorldGen::flat());
    let mut r = Renderer::new(Camera::new(W, H));
    let far = r.far() as f64;
    let view = View {
        eye: [0.5, 5.0, 0.5],
        yaw: 0.0,
        pitch: 0.0,
    };
    let mobs = [
        mob(MobKind::Horse, 0.5, far + 3.0, 90.0),
        mob(MobKind::Horse, 0.5, -5.0, 90.0),
        mob(MobKind::Horse, 0.5, far - 8.0, 90.0),
    ];
    let (_, ids) = frame(&mut r, &world, &view, &mobs);
    assert!(!ids.contains(&entity_id(0)), "beyond the view distance");
    assert!(!ids.contains(&entity_id(1)), "behind the camera");
    assert!(ids.contains(&entity_id(2)), "the one in range");

    // The culling box is the model's, not the hitbox: a cow just outside the left edge,
    // facing into the view, 0.65 blocks out along the edge plane's normal n (its hitbox
    // reaches 0.63 towards the plane), pokes its head (0.84 ahead of its centre) in.
    let n = [0.819, -0.573]; // outward normal of the left plane in (x, z), eye at the origin
    let c = [3.5 + 0.65 * n[0], 5.0 + 0.65 * n[1]];
    let cow = mob(MobKind::Cow, 0.5 + c[0], 0.5 + c[1], 55.0);
    let side = View {
        eye: [0.5, 5.05, 0.5],
        ..view
    };
    let b = cow.body.aabb();
    for k in 0..8 {
        let p = [0, 1, 2].map(|a| if k >> a & 1 == 0 { b.min[a] } else { b.max[a] });
        let [px, _] = r.camera.project(&side, p).expect("in front");
        assert!(px < 0.0, "hitbox corner {p:?} in view at x {px:.1}");
    }
    let (_, ids) = frame(&mut r, &world, &side, &[cow]);
    assert!(
        ids.contains(&entity_id(0)),
        "cow's head culled with its hitbox"
    );
}

#[test]
fn a_walking_mob_swings_its_legs_deterministically() {
    let world = World::new(WorldGen::flat());
    let mut r = Renderer::new(Camera::new(W, H));
    let still = mob(MobKind::Zombie, 0.5, 4.5, 90.0);
    let centre = body_centre(MobKind::Zombie, &still.body);
    let view = view_at(centre, 4.0, 0.0);
    let mut walking = still.clone();
    walking.body.vel = [-0.1, 0.0, 0.0];
    walking.body.pos[0] -= 0.6;
    let mut reference = walking.clone();
    reference.body.vel = [0.0; 3];
    let a = frame(&mut r, &world, &view, std::slice::from_ref(&walking));
    let b = frame(&mut r, &world, &view, std::slice::from_ref(&walking));
    assert_eq!(a, b, "same body, same frame");
    let c = frame(&mut r, &world, &view, std::slice::from_ref(&reference));
    assert_ne!(a.1, c.1, "a walking zombie's legs are not straight");
}
