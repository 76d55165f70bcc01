//! Renderer checks: projection and ids against the reference formula, determinism with a cold
//! and a warm mesh cache, sky ids, mob ids.
use voxel_sim::block::Block;
use voxel_sim::mob::{Mob, MobKind};
use voxel_sim::physics::Body;
use voxel_sim::render::{block_id, entity_id, Camera, PixelId, Renderer, View};
use voxel_sim::rng::Rng;
use voxel_sim::{Action, Env, EnvConfig, World, WorldGen};

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The reference projection, written independently of the renderer: forward from the physics
/// look vector, right = forward × world-up, up = right × forward; 70° vertical perspective
/// with the horizontal extent of a 16:9 frame; NDC → pixels with y flipped.
fn reference_xy(
    eye: [f64; 3],
    yaw: f64,
    pitch: f64,
    p: [f64; 3],
    w: usize,
    h: usize,
) -> Option<(f64, f64)> {
    let body = Body {
        yaw,
        pitch,
        ..Body::player([0.0; 3])
    };
    let f = body.look_dir();
    let r = cross(f, [0.0, 1.0, 0.0]);
    let rn = dot(r, r).sqrt();
    let r = r.map(|x| x / rn);
    let u = cross(r, f);
    let d = [p[0] - eye[0], p[1] - eye[1], p[2] - eye[2]];
    let (vx, vy, vz) = (dot(d, r), dot(d, u), dot(d, f));
    if vz <= 0.1 {
        return None;
    }
    let tv = 35f64.to_radians().tan();
    let th = tv * 16.0 / 9.0;
    let (nx, ny) = (vx / (vz * th), vy / (vz * tv));
    let px = (nx + 1.0) / 2.0 * w as f64;
    let py = (1.0 - ny) / 2.0 * h as f64;
    Some((px, py))
}

/// The pixel containing the projection of `p`, if it is in the frame.
fn reference_pixel(
    eye: [f64; 3],
    yaw: f64,
    pitch: f64,
    p: [f64; 3],
    w: usize,
    h: usize,
) -> Option<(usize, usize)> {
    let (px, py) = reference_xy(eye, yaw, pitch, p, w, h)?;
    if px < 0.0 || py < 0.0 || px >= w as f64 || py >= h as f64 {
        return None;
    }
    Some((px as usize, py as usize))
}

fn frame(r: &mut Renderer, world: &World, view: &View, mobs: &[Mob]) -> (Vec<u8>, Vec<u32>) {
    let n = r.camera.width * r.camera.height;
    let (mut rgb, mut ids) = (vec![0u8; 3 * n], vec![0u32; n]);
    r.render(world, view, mobs, &mut rgb, &mut ids);
    (rgb, ids)
}

#[test]
fn block_centres_project_to_their_block_id() {
    // Superflat ground lies far below the camera (y ≤ 3, eye at 80), so each placed block is
    // the only thing near the line of sight. One renderer throughout: every placement and
    // removal must invalidate the cached mesh.
    let mut world = World::new(WorldGen::flat());
    let (w, h) = (224, 224);
    let mut r = Renderer::new(Camera::minerl(w, h));
    let mut rng = Rng::new(7);
    let mut tested = 0;
    while tested < 50 {
        let eye = [rng.range_f64(-40.0, 40.0), 80.0, rng.range_f64(-40.0, 40.0)];
        let (yaw, pitch) = (rng.range_f64(-180.0, 180.0), rng.range_f64(-60.0, 60.0));
        let view = View { eye, yaw, pitch };
        // A point at distance 3–20 along a ray inside the view.
        let dist = rng.range_f64(3.0, 20.0);
        let (nx, ny) = (rng.range_f64(-0.8, 0.8), rng.range_f64(-0.8, 0.8));
        let (rt, up, fw) = view.basis();
        let tv = 35f64.to_radians().tan();
        let th = tv * 16.0 / 9.0;
        let d = [0, 1, 2].map(|a| fw[a] + nx * th * rt[a] + ny * tv * up[a]);
        let dn = dot(d, d).sqrt();
        let b = [0, 1, 2].map(|a| (eye[a] + dist * d[a] / dn).floor() as i32);
        let centre = b.map(|c| c as f64 + 0.5);
        let Some((px, py)) = reference_pixel(eye, yaw, pitch, centre, w, h) else {
            continue;
        };
        let ours = r.camera.project(&view, centre).expect("in front");
        let theirs = reference_xy(eye, yaw, pitch, centre, w, h).expect("in front");
        assert!((ours[0] - theirs.0).abs() < 1e-6 && (ours[1] - theirs.1).abs() < 1e-6);
        let kind = [Block::Stone, Block::Log, Block::DiamondBlock, Block::Sand][tested % 4];
        world.set(b[0], b[1], b[2], kind);
        let (_, ids) = frame(&mut r, &world, &view, &[]);
        assert_eq!(
            PixelId::decode(ids[py * w + px]),
            PixelId::decode(block_id(kind, b[0], b[1], b[2])),
            "case {tested}: block {b:?} at pixel ({px}, {py}), dist {dist:.1}, yaw {yaw:.1} pitch {pitch:.1}"
        );
        // Every pixel with the id lies inside the projected box of the block's corners.
        let corners: Vec<(f64, f64)> = (0..8)
            .map(|k| {
                let c = [0, 1, 2].map(|a| (b[a] + ((k >> a) & 1)) as f64);
                reference_xy(eye, yaw, pitch, c, w, h).expect("corner in front")
            })
            .collect();
        let (x0, x1) = corners
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, z), c| (a.min(c.0), z.max(c.0)));
        let (y0, y1) = corners
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, z), c| (a.min(c.1), z.max(c.1)));
        let id = block_id(kind, b[0], b[1], b[2]);
        for (p, _) in ids.iter().enumerate().filter(|(_, &i)| i == id) {
            let (x, y) = ((p % w) as f64 + 0.5, (p / w) as f64 + 0.5);
            assert!(
                x >= x0 - 1.0 && x <= x1 + 1.0 && y >= y0 - 1.0 && y <= y1 + 1.0,
                "case {tested}: pixel ({x}, {y}) outside the block's box [{x0:.1}, {x1:.1}]×[{y0:.1}, {y1:.1}]"
            );
        }
        world.set(b[0], b[1], b[2], Block::Air);
        let (_, ids) = frame(&mut r, &world, &view, &[]);
        assert_ne!(
            ids[py * w + px],
            block_id(kind, b[0], b[1], b[2]),
            "removed block still drawn"
        );
        tested += 1;
    }
}

fn frame_hash(rgb: &[u8], ids: &[u32]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in rgb.iter().chain(
        ids.iter()
            .flat_map(|i| i.to_le_bytes())
            .collect::<Vec<_>>()
            .iter(),
    ) {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

#[test]
fn same_seed_and_actions_give_identical_frames() {
    // Passive and hostile mobs, a bow with arrows and blocks to place: frames hold models,
    // arrows, edits and water. Env `b` runs on another thread; its renderer sees only every
    // 10th state, so its mesh cache is rebuilt from different histories.
    let config = EnvConfig {
        mobs: 12,
        hostile_mobs: 3,
        ..EnvConfig::default()
    };
    let actions: Vec<Action> = {
        let mut rng = Rng::new(11);
        (0..300)
            .map(|i| {
                let mut hotbar = [false; 9];
                hotbar[(i / 50) % 2] = i % 50 == 0;
                Action {
                    forward: rng.below(4) != 0,
                    jump: rng.below(8) == 0,
                    sneak: rng.below(10) == 0,
                    attack: rng.below(3) == 0,
                    use_: rng.below(4) == 0,
                    hotbar,
                    camera: [
                        rng.range_f64(-5.0, 5.0) as f32,
                        rng.range_f64(-15.0, 15.0) as f32,
                    ],
                    ..Action::noop()
                }
            })
            .collect()
    };
    let cam = Camera::minerl(48, 48);
    let run = move |actions: &[Action], every: usize| {
        let mut env = Env::new(5, config);
        env.give(voxel_sim::Item::Bow, 1);
        env.give(voxel_sim::Item::Block(Block::Planks), 64);
        env.give(voxel_sim::Item::Arrow, 64);
        let mut r = Renderer::new(cam);
        let (mut rgb, mut ids) = (vec![0u8; 3 * 48 * 48], vec![0u32; 48 * 48]);
        let mut hashes = Vec::new();
        let mut arrows_seen = 0;
        for (step, act) in actions.iter().enumerate() {
            env.step(act);
            if step % every == 0 {
                let view = View::of_body(&env.player.body);
                r.render_with_arrows(
                    &env.world,
                    &view,
                    &env.mobs,
                    env.projectiles(),
                    &mut rgb,
                    &mut ids,
                );
                hashes.push((step, frame_hash(&rgb, &ids)));
            }
            arrows_seen += env.projectiles().len();
        }
        (hashes, env.state_hash(), arrows_seen)
    };
    let theirs = actions.clone();
    let other = std::thread::spawn(move || run(&theirs, 10));
    let (all, state_a, arrows) = run(&actions, 1);
    let (tenth, state_b, _) = other.join().unwrap();
    assert_eq!(state_a, state_b, "same final state");
    for (step, h) in &tenth {
        assert_eq!(all[*step], (*step, *h), "step {step}");
    }
    assert!(arrows > 0, "the bow was used");
    let distinct: std::collections::BTreeSet<u64> = all.iter().map(|&(_, h)| h).collect();
    assert!(
        distinct.len() > 100,
        "frames barely change: {}",
        distinct.len()
    );
}

#[test]
fn sky_pixels_have_id_zero() {
    let world = World::new(WorldGen::flat());
    let mut r = Renderer::new(Camera::minerl(64, 64));
    let eye = [0.5, 5.62, 0.5];
    let (rgb, ids) = frame(
        &mut r,
        &world,
        &View {
            eye,
            yaw: 30.0,
            pitch: -90.0,
        },
        &[],
    );
    assert!(ids.iter().all(|&i| i == 0));
    assert!(rgb.chunks(3).all(|c| c[2] > c[0]), "sky is blue");
    // Looking down the ground fills the frame: no sky id at all.
    let (_, ids) = frame(
        &mut r,
        &world,
        &View {
            eye,
            yaw: 30.0,
            pitch: 90.0,
        },
        &[],
    );
    assert!(ids.iter().all(|&i| matches!(
        PixelId::decode(i),
        PixelId::Block {
            block: Block::Grass,
            ..
        }
    )));
}

#[test]
fn mob_in_front_shows_its_entity_id() {
    let world = World::new(WorldGen::flat());
    let mut r = Renderer::new(Camera::minerl(64, 64));
    let mut far = Mob::new(MobKind::Pig, [0.5, 4.0, -6.0]);
    far.wander = false;
    let mut cow = Mob::new(MobKind::Cow, [0.5, 4.0, 4.5]);
    cow.wander = false;
    let mobs = [far, cow];
    // Eye at cow height, looking +z at the cow; the pig is behind the camera.
    let view = View {
        eye: [0.5, 4.8, 0.5],
        yaw: 0.0,
        pitch: 0.0,
    };
    let (_, ids) = frame(&mut r, &world, &view, &mobs);
    let centre = ids[32 * 64 + 32];
    assert_eq!(centre, entity_id(1));
    assert_eq!(PixelId::decode(centre), PixelId::Entity(1));
    assert!(!ids.contains(&entity_id(0)), "mob behind the camera drawn");
    // Turned round, the pig is in view and the cow is not.
    let (_, ids) = frame(&mut r, &world, &View { yaw: 180.0, ..view }, &mobs);
    assert_eq!(ids[32 * 64 + 32], entity_id(0));
    assert!(!ids.contains(&entity_id(1)));
}

#[test]
fn edit_at_a_chunk_border_updates_the_neighbour_mesh() {
    // Two stone blocks either side of the x = 16 chunk border; the eye looks +x at them.
    // Removing the near one (chunk 0) exposes the far one's −x face, which lives in chunk
    // 1's mesh: that mesh must be rebuilt although chunk 1 itself was not edited.
    let mut world = World::new(WorldGen::flat());
    world.set(15, 10, 5, Block::Stone);
    world.set(16, 10, 5, Block::Cobblestone);
    let mut r = Renderer::new(Camera::minerl(64, 64));
    let view = View {
        eye: [10.5, 10.5, 5.5],
        yaw: -90.0,
        pitch: 0.0,
    };
    let (_, ids) = frame(&mut r, &world, &view, &[]);
    assert_eq!(ids[32 * 64 + 32], block_id(Block::Stone, 15, 10, 5));
    world.set(15, 10, 5, Block::Air);
    let (_, ids) = frame(&mut r, &world, &view, &[]);
    assert_eq!(ids[32 * 64 + 32], block_id(Block::Cobblestone, 16, 10, 5));
    assert!(r.cached_meshes() > 0);
}

#[test]
fn nothing_beyond_the_view_distance_and_observer_matches_render() {
    let mut world = World::new(WorldGen::flat());
    let mut r = Renderer::new(Camera::minerl(64, 64));
    let far = r.far() as i32;
    // 3×3 walls, so each covers pixel centres even that far away.
    for (dx, dy) in (-1..=1).flat_map(|a| (-1..=1).map(move |b| (a, b))) {
        world.set(dx, 40 + dy, far - 4, Block::Stone);
        world.set(10 + dx, 40 + dy, far + 4, Block::Stone);
    }
    let look = |x: f64| View {
        eye: [x, 40.5, 0.5],
        yaw: 0.0,
        pitch: 0.0,
    };
    let (_, ids) = frame(&mut r, &world, &look(0.5), &[]);
    assert!(
        matches!(PixelId::decode(ids[32 * 64 + 32]), PixelId::Block { block: Block::Stone, z, .. } if z as i32 == far - 4),
        "{:?}",
        PixelId::decode(ids[32 * 64 + 32])
    );
    let (_, ids) = frame(&mut r, &world, &look(10.5), &[]);
    assert_eq!(ids[32 * 64 + 32], 0, "block beyond the view distance drawn");

    let mut env = Env::new(
        2,
        EnvConfig {
            mobs: 4,
            ..EnvConfig::default()
        },
    );
    env.step(&Action {
        camera: [10.0, 30.0],
        ..Action::noop()
    });
    let mut obs = Renderer::new(Camera::minerl(64, 64));
    env.observe(&mut obs);
    let (rgb, ids) = frame(
        &mut r,
        &env.world,
        &View::of_body(&env.player.body),
        &env.mobs,
    );
    assert_eq!((obs.rgb, obs.ids), (rgb, ids));
}

/// Block faces are textured: ore specks on stone, a green fringe over dirt on grass sides,
/// a dark mouth on furnaces; each face's pixels keep the block's id.
#[test]
fn block_faces_are_textured() {
    let frame = |b: Block| {
        let mut env = Env::new(0, EnvConfig::flat());
        env.world.fill([-2, 4, 2], [2, 7, 2], b);
        let mut r = Renderer::new(Camera::minerl(64, 64));
        let view = View {
            eye: [0.5, 5.5, 0.9],
            yaw: 0.0,
            pitch: 0.0,
        };
        let (rgb, ids) = frame(&mut r, &env.world, &view, &[]);
        // The block right ahead fills the centre of the frame.
        let k = 32 * 64 + 32;
        assert_eq!(
            PixelId::decode(ids[k]),
            PixelId::Block {
                block: b,
                x: 0,
                y: 5,
                z: 2
            }
        );
        rgb.chunks_exact(3)
            .map(|p| [p[0], p[1], p[2]])
            .collect::<Vec<_>>()
    };
    let cyan = |px: &[[u8; 3]]| px.iter().filter(|p| p[2] as i32 > p[0] as i32 + 60).count();
    assert!(cyan(&frame(Block::DiamondOre)) > 40, "diamond specks");
    assert_eq!(cyan(&frame(Block::Stone)), 0, "plain stone");
    let grass = frame(Block::Grass);
    let green = grass
        .iter()
        .filter(|p| p[1] as i32 > p[0] as i32 + 40)
        .count();
    let brown = grass
        .iter()
        .filter(|p| p[0] as i32 > p[2] as i32 + 40 && p[1] < 120)
        .count();
    assert!(
        green > 40 && brown > 400,
        "grass side: {green} green, {brown} dirt"
    );
    let furnace = frame(Block::Furnace);
    let dark = furnace.iter().filter(|p| p.iter().all(|&c| c < 30)).count();
    assert!(dark > 40, "furnace mouth: {dark} dark pixels");
}

/// Sky light: ground under a roof is drawn darker than the same ground under open sky, with
/// the same ids; the roof's edge lets some light in.
#[test]
fn covered_ground_is_darker_than_open_ground() {
    let render = |roof: bool| {
        let mut env = Env::new(0, EnvConfig::flat());
        if roof {
            env.world.fill([-6, 9, 0], [6, 9, 12], Block::Stone);
        }
        let mut r = Renderer::new(Camera::minerl(32, 32));
        let view = View {
            eye: [0.5, 6.0, 4.0],
            yaw: 0.0,
            pitch: 45.0,
        };
        let (rgb, ids) = frame(&mut r, &env.world, &view, &[]);
        let k = 16 * 32 + 16;
        let lum: f32 = rgb[3 * k..3 * k + 3].iter().map(|&c| c as f32).sum();
        (lum, ids[k])
    };
    let ((open, id_open), (covered, id_covered)) = (render(false), render(true));
    assert_eq!(id_open, id_covered, "same block under the crosshair");
    assert!(
        matches!(
            PixelId::decode(id_open),
            PixelId::Block {
                block: Block::Grass,
                ..
            }
        ),
        "{:?}",
        PixelId::decode(id_open)
    );
    assert!(covered < 0.6 * open, "covered {covered} vs open {open}");
    assert!(covered > 0.3 * open, "not black: {covered} vs {open}");
}

/// Side textures are not mirrored: the crafting table's saw (left half of its side texture)
/// is on the viewer's left from all four sides.
#[test]
fn side_textures_read_the_same_from_every_side() {
    let mut env = Env::new(0, EnvConfig::flat());
    env.world.set(0, 6, 0, Block::CraftingTable);
    let c = [0.5, 6.5, 0.5];
    // (eye offset from the centre, yaw facing the block)
    for (off, yaw) in [
        ([2.0, 0.0, 0.0], 90.0),
        ([-2.0, 0.0, 0.0], -90.0),
        ([0.0, 0.0, 2.0], 180.0),
        ([0.0, 0.0, -2.0], 0.0),
    ] {
        let mut r = Renderer::new(Camera::minerl(96, 96));
        let view = View {
            eye: [c[0] + off[0], c[1], c[2] + off[2]],
            yaw,
            pitch: 0.0,
        };
        let (rgb, ids) = frame(&mut r, &env.world, &view, &[]);
        let table = |k: usize| {
            matches!(
                PixelId::decode(ids[k]),
                PixelId::Block {
                    block: Block::CraftingTable,
                    ..
                }
            )
        };
        let cols: Vec<usize> = (0..96 * 96).filter(|&k| table(k)).map(|k| k % 96).collect();
        let mid = (cols.iter().min().unwrap() + cols.iter().max().unwrap()) as f64 / 2.0;
        // The saw's grey texels (150 × the side shade, equal channels).
        let saw: Vec<f64> = (0..96 * 96)
            .filter(|&k| {
                table(k)
                    && rgb[3 * k] == rgb[3 * k + 1]
                    && rgb[3 * k] == rgb[3 * k + 2]
                    && rgb[3 * k] > 60
            })
            .map(|k| (k % 96) as f64)
            .collect();
        assert!(saw.len() > 10, "yaw {yaw}: {} saw pixels", saw.len());
        let mean = saw.iter().sum::<f64>() / saw.len() as f64;
        assert!(
            mean < mid,
            "yaw {yaw}: saw at column {mean}, face centre {mid}"
        );
    }
}

#[test]
fn render_ids_writes_exactly_the_ids_of_a_full_render() {
    // Terrain with water at sea level, mobs and the horizon: every kind of id (sky, blocks,
    // water surfaces, entities) in a few views, cold and warm caches.
    let mut world = World::new(WorldGen::new(11));
    // A pond in front of the cameras.
    let y = world.top_y(0, 12);
    world.fill([-6, y - 1, 8], [6, y, 16], Block::Water);
    let mut full = Renderer::new(Camera::minerl(160, 90));
    let mut only = Renderer::new(Camera::minerl(160, 90));
    let mut rng = Rng::new(5);
    let mobs: Vec<Mob> = (0..4)
        .map(|i| Mob::new(MobKind::ALL[i * 3], [2.0 + i as f64 * 2.0, 64.0, 6.0]))
        .collect();
    let mut kinds = [false; 4];
    for k in 0..8 {
        let view = View {
            eye: [
                rng.range_f64(-4.0, 4.0),
                y as f64 + 3.0 + k as f64,
                rng.range_f64(0.0, 4.0),
            ],
            yaw: rng.range_f64(-40.0, 40.0),
            pitch: rng.range_f64(-5.0, 40.0),
        };
        let (_, ids) = frame(&mut full, &world, &view, &mobs);
        let mut got = vec![7u32; ids.len()];
        only.render_ids(&world, &view, &mobs, &[], &mut got);
        assert_eq!(got, ids, "view {k}");
        for &id in &ids {
            match PixelId::decode(id) {
                PixelId::Sky => kinds[0] = true,
                PixelId::Block {
                    block: Block::Water,
                    ..
                } => kinds[1] = true,
                PixelId::Block { .. } => kinds[2] = true,
                _ => kinds[3] = true,
            }
        }
    }
    assert!(
        kinds[0] && kinds[1] && kinds[2],
        "sky, water and blocks were seen: {kinds:?}"
    );
}

#[test]
fn after_edits_anywhere_a_warm_renderer_draws_what_a_cold_one_does() {
    // Edits in the middle of a chunk leave the neighbours' meshes cached; edits within two
    // columns of a side (face culling and the sky light's border) must rebuild the
    // neighbour. Either way the warm renderer's frame equals a fresh renderer's, pixel for
    // pixel, including roofs that shade cells across a chunk side.
    // First the sharpest case: the −x face of a wall in chunk 1 faces a covered cell in
    // chunk 0 (x = 15); that face's light counts the open neighbours of that cell, so a roof
    // over x = 14 — two columns in from chunk 0's side — must rebuild chunk 1's mesh.
    let mut flat = World::new(WorldGen::flat());
    flat.set(16, 5, 5, Block::Stone);
    flat.set(15, 8, 5, Block::Stone);
    let mut warm = Renderer::new(Camera::minerl(96, 64));
    let side = View {
        eye: [13.5, 5.5, 5.5],
        yaw: -90.0,
        pitch: 0.0,
    };
    let (before, _) = frame(&mut warm, &flat, &side, &[]);
    flat.set(14, 8, 5, Block::Stone);
    let (rgb_w, _) = frame(&mut warm, &flat, &side, &[]);
    let (rgb_c, _) = frame(
        &mut Renderer::new(Camera::minerl(96, 64)),
        &flat,
        &side,
        &[],
    );
    assert_ne!(before, rgb_c, "the roof darkens the wall's face");
    assert_eq!(rgb_w, rgb_c, "the neighbour's mesh was rebuilt");

    let mut world = World::new(WorldGen::new(21));
    let mut warm = Renderer::new(Camera::minerl(96, 64));
    let mut rng = Rng::new(8);
    let y = world.top_y(16, 16) + 1;
    let view = View {
        eye: [8.0, y as f64 + 6.0, 8.0],
        yaw: -45.0,
        pitch: 35.0,
    };
    frame(&mut warm, &world, &view, &[]);
    for k in 0..24 {
        // Columns 0, 1, 2, 13, 14, 15 and the middle of chunks around x, z = 16.
        let cols = [14, 15, 16, 17, 18, 29, 30, 31, 32, 33, 8, 24];
        let x = cols[rng.below(cols.len() as u64) as usize];
        let z = cols[rng.below(cols.len() as u64) as usize];
        let top = world.top_y(x, z);
        let block = [Block::Stone, Block::Planks, Block::Air, Block::Leaves][k % 4];
        // A block on the surface, or a roof slab three cells up that shades its neighbours.
        let dy = if k % 3 == 0 { 3 } else { 1 };
        world.set(x, top + dy, z, block);
        let (rgb_w, ids_w) = frame(&mut warm, &world, &view, &[]);
        let mut cold = Renderer::new(Camera::minerl(96, 64));
        let (rgb_c, ids_c) = frame(&mut cold, &world, &view, &[]);
        assert_eq!(ids_w, ids_c, "edit {k} at ({x}, {}, {z})", top + dy);
        assert_eq!(rgb_w, rgb_c, "edit {k} at ({x}, {}, {z})", top + dy);
    }
}

/// The 8-lane kernels (face depth test, shading) draw exactly what the portable ones do:
/// every byte of RGB and every id, over frames with terrain, trees, water, mobs, arrows and
/// edits, looking up, level and down, and over the car's room (untextured faces). On a CPU
/// without AVX2 both renderers run the portable kernels and the test only checks determinism.
#[test]
fn the_simd_kernels_draw_exactly_what_the_portable_ones_do() {
    #[cfg(target_arch = "x86_64")]
    eprintln!("avx2: {}", std::arch::is_x86_feature_detected!("avx2"));
    let config = EnvConfig {
        mobs: 12,
        hostile_mobs: 3,
        ..EnvConfig::default()
    };
    let (w, h) = (96, 80);
    let mut kinds = [0usize; 4]; // sky, block, entity, water pixels seen
    for seed in [3u64, 8] {
        let mut env = Env::new(seed, config);
        env.give(voxel_sim::Item::Bow, 1);
        env.give(voxel_sim::Item::Arrow, 64);
        env.give(voxel_sim::Item::Block(Block::Planks), 64);
        let (mut fast, mut portable) = (
            Renderer::new(Camera::minerl(w, h)),
            Renderer::new(Camera::minerl(w, h)),
        );
        portable.set_portable(true);
        let (mut rgb_a, mut ids_a) = (vec![0u8; 3 * w * h], vec![0u32; w * h]);
        let (mut rgb_b, mut ids_b) = (rgb_a.clone(), ids_a.clone());
        let mut rng = Rng::new(seed);
        for step in 0..150 {
            let mut hotbar = [false; 9];
            hotbar[(step / 40) % 2] = step % 40 == 0;
            env.step(&Action {
                forward: rng.below(4) != 0,
                jump: rng.below(8) == 0,
                attack: rng.below(4) == 0,
                use_: rng.below(6) == 0,
                hotbar,
                camera: [
                    rng.range_f64(-8.0, 8.0) as f32,
                    rng.range_f64(-20.0, 20.0) as f32,
                ],
                ..Action::noop()
            });
            let view = View::of_body(&env.player.body);
            let (mobs, arrows) = (&env.mobs, env.projectiles());
            fast.render_with_arrows(&env.world, &view, mobs, arrows, &mut rgb_a, &mut ids_a);
            portable.render_with_arrows(&env.world, &view, mobs, arrows, &mut rgb_b, &mut ids_b);
            assert!(rgb_a == rgb_b, "seed {seed} step {step}: RGB differs");
            assert!(ids_a == ids_b, "seed {seed} step {step}: ids differ");
            for &id in &ids_a {
                let k = match PixelId::decode(id) {
                    PixelId::Sky => 0,
                    PixelId::Block {
                        block: Block::Water,
                        ..
                    } => 3,
                    PixelId::Block { .. } => 1,
                    _ => 2,
                };
                kinds[k] += 1;
            }
        }
    }
    assert!(
        kinds.iter().all(|&n| n > 0),
        "sky, block, entity, water pixels: {kinds:?}"
    );

    use voxel_sim::room::{car_camera, CarPose, Layout, Room};
    let (w, h) = (160, 90);
    let (mut fast, mut portable) = (
        Renderer::new(car_camera(w, h)),
        Renderer::new(car_camera(w, h)),
    );
    portable.set_portable(true);
    let (mut rgb_a, mut ids_a) = (vec![0u8; 3 * w * h], vec![0u32; w * h]);
    let (mut rgb_b, mut ids_b) = (rgb_a.clone(), ids_a.clone());
    for i in 0..12 {
        let room = Room::new(if i % 2 == 0 {
            Layout::Easy
        } else {
            Layout::Hard
        });
        let pose = CarPose {
            x: 0.5 * (i % 7) as f64,
            y: 0.3 * (i % 5) as f64 - 0.6,
            yaw: 0.37 * i as f64,
            pitch: 0.0,
        };
        fast.render_room(&room, &pose, &mut rgb_a, &mut ids_a);
        portable.render_room(&room, &pose, &mut rgb_b, &mut ids_b);
        assert!(rgb_a == rgb_b && ids_a == ids_b, "room frame {i} differs");
    }
}

/// Skipping the mesh sections the z-buffer hides changes no pixel and no id (the test is
/// conservative), and it does skip: over level, downward and upward views of generated
/// worlds (hills, caves under the ground, water) a good share of the sections drawn without
/// culling are skipped.
#[test]
fn culling_hidden_sections_changes_no_pixel_and_skips_many() {
    let config = EnvConfig {
        mobs: 6,
        ..EnvConfig::default()
    };
    let (w, h) = (128, 96);
    let (mut skipped, mut frames) = (0usize, 0usize);
    for seed in [1u64, 3, 12] {
        let mut env = Env::new(seed, config);
        let (mut culled, mut all) = (
            Renderer::new(Camera::minerl(w, h)),
            Renderer::new(Camera::minerl(w, h)),
        );
        all.set_cull_hidden(false);
        let (mut rgb_a, mut ids_a) = (vec![0u8; 3 * w * h], vec![0u32; w * h]);
        let (mut rgb_b, mut ids_b) = (rgb_a.clone(), ids_a.clone());
        let mut rng = Rng::new(seed);
        for step in 0..120 {
            env.step(&Action {
                forward: true,
                jump: rng.below(8) == 0,
                camera: [
                    if step % 40 < 20 { 2.0 } else { -2.0 },
                    rng.range_f64(-10.0, 10.0) as f32,
                ],
                ..Action::noop()
            });
            let view = View::of_body(&env.player.body);
            culled.render(&env.world, &view, &env.mobs, &mut rgb_a, &mut ids_a);
            all.render(&env.world, &view, &env.mobs, &mut rgb_b, &mut ids_b);
            assert!(
                rgb_a == rgb_b && ids_a == ids_b,
                "seed {seed} step {step} differs"
            );
            assert_eq!(all.hidden_sections(), 0);
            skipped += culled.hidden_sections();
            frames += 1;
        }
    }
    eprintln!("{skipped} sections skipped over {frames} frames");
    assert!(
        skipped >= 10 * frames,
        "{skipped} sections skipped over {frames} frames"
    );
}
