//! `sim-gallery`: writes PNGs of what the simulator draws, for people to look at: one view per
//! biome, translucent water, the textured blocks, a line-up of every mob, the car's room in
//! each layout (from the car and from above, as the paper's goal photos), and next to each
//! image its instance-id buffer in false colour (`*_ids.png`; sky black, each block or object
//! its own colour).
//!
//! ```text
//! sim-gallery [--out DIR] [--size WxH]      (defaults: target/gallery, 640x360)
//! ```

use anyhow::{bail, Context, Result};
use clap::Parser;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use voxel_sim::mob::{Mob, MobKind};
use voxel_sim::render::{Camera, Renderer, View};
use voxel_sim::room::{car_camera, CarPose, Layout, Room};
use voxel_sim::worldgen::SEA_LEVEL;
use voxel_sim::{Biome, Env, EnvConfig};

#[derive(Parser)]
#[command(
    about = "Write PNGs of what the simulator draws (biomes, water, blocks, mobs, the car's room) with their id buffers"
)]
struct Args {
    /// Output directory (created if missing)
    #[arg(long, default_value = "target/gallery")]
    out: PathBuf,
    /// Image size WxH, each 8 to 4096
    #[arg(long, default_value = "640x360", value_parser = parse_size, allow_hyphen_values = true)]
    size: (usize, usize),
}

fn parse_size(v: &str) -> Result<(usize, usize), String> {
    v.split_once('x')
        .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)))
        .filter(|&(w, h): &(usize, usize)| (8..=4096).contains(&w) && (8..=4096).contains(&h))
        .ok_or_else(|| format!("{v:?}: expected WxH, each 8 to 4096, e.g. 640x360"))
}

/// Writes an RGB PNG next to its final name, then renames it into place.
fn write_png(path: &Path, w: usize, h: usize, rgb: &[u8]) -> Result<()> {
    let tmp = path.with_extension("png.tmp");
    let write = || -> Result<()> {
        let file = std::fs::File::create(&tmp)?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w as u32, h as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc.write_header()?;
        wr.write_image_data(rgb)?;
        wr.finish()?;
        std::fs::rename(&tmp, path)?;
        Ok(())
    };
    write().with_context(|| format!("writing {}", path.display()))
}

/// Ids hashed to colours; sky (0) stays black.
fn false_colour(ids: &[u32]) -> Vec<u8> {
    ids.iter()
        .flat_map(|&id| {
            if id == 0 {
                return [0, 0, 0];
            }
            let h = voxel_sim::rng::splitmix64(id as u64);
            [
                h as u8 | 0x20,
                (h >> 8) as u8 | 0x20,
                (h >> 16) as u8 | 0x20,
            ]
        })
        .collect()
}

struct Gallery {
    out: PathBuf,
    rgb: Vec<u8>,
    ids: Vec<u32>,
    written: usize,
}

impl Gallery {
    fn save(&mut self, name: &str, w: usize, h: usize) -> Result<()> {
        write_png(&self.out.join(format!("{name}.png")), w, h, &self.rgb)?;
        write_png(
            &self.out.join(format!("{name}_ids.png")),
            w,
            h,
            &false_colour(&self.ids),
        )?;
        println!("{}", self.out.join(format!("{name}.png")).display());
        self.written += 2;
        Ok(())
    }
}

fn run(args: Args) -> Result<usize> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let (w, h) = args.size;
    let mut g = Gallery {
        out: args.out,
        rgb: vec![0; 3 * w * h],
        ids: vec![0; w * h],
        written: 0,
    };

    // Biomes: the first dry column of each on a coarse scan round the origin, as the MineRL
    // camera (70° vertical at 16:9) sees it.
    let mut r = Renderer::new(Camera::minerl(w, h));
    let mut env = Env::new(1, EnvConfig::default());
    for biome in Biome::ALL {
        let found = (0..200)
            .flat_map(|i| (0..200).map(move |j| (i * 16 - 1600, j * 16 - 1600)))
            .find(|&(x, z)| {
                env.world.biome_at(x, z) == biome && env.world.top_y(x, z) > SEA_LEVEL + 1
            });
        let Some((x, z)) = found else {
            bail!("no dry {biome:?} column within 1600 blocks of the origin of seed 1");
        };
        let y = env.world.top_y(x, z) as f64 + 1.0;
        env.teleport(x as f64 + 0.5, y, z as f64 + 0.5, 45.0, 10.0);
        let view = View::of_body(&env.player.body);
        r.render(&env.world, &view, &[], &mut g.rgb, &mut g.ids);
        g.save(
            &format!("biome_{}", format!("{biome:?}").to_lowercase()),
            w,
            h,
        )?;
    }

    // Water: the first lake or sea found on the scan, from above its shore.
    let water = (0..200)
        .flat_map(|i| (0..200).map(move |j| (i * 8 - 800, j * 8 - 800)))
        .find(|&(x, z)| {
            let y = env.world.top_y(x, z);
            env.world.get(x, y, z) == voxel_sim::Block::Water
        });
    match water {
        Some((x, z)) => {
            let view = View {
                eye: [x as f64 + 0.5, SEA_LEVEL as f64 + 6.0, z as f64 - 8.0],
                yaw: 0.0,
                pitch: 30.0,
            };
            r.render(&env.world, &view, &[], &mut g.rgb, &mut g.ids);
            g.save("water", w, h)?;
        }
        None => bail!("no water within 800 blocks of the origin of seed 1"),
    }

    // Mobs: every kind in a row on flat ground, seen from a few blocks away.
    let mut flat = Env::new(1, EnvConfig::flat());
    let y = flat.player.body.pos[1];
    let mut mobs = Vec::new();
    let mut x = -9.0;
    for kind in MobKind::ALL {
        let (wid, _) = kind.size();
        x += wid / 2.0 + 0.4;
        let mut m = Mob::new(kind, [x, y, 6.0]);
        m.body.yaw = 160.0 + 25.0 * (mobs.len() % 3) as f64;
        m.wander = false;
        mobs.push(m);
        x += wid / 2.0 + 0.4;
    }
    let view = View {
        eye: [-0.5, y + 2.0, 0.0],
        yaw: 0.0,
        pitch: 14.0,
    };
    r.render(&flat.world, &view, &mobs, &mut g.rgb, &mut g.ids);
    g.save("mobs", w, h)?;
    let close = View {
        eye: [-5.0, y + 1.6, 2.0],
        yaw: 0.0,
        pitch: 10.0,
    };
    r.render(&flat.world, &close, &mobs, &mut g.rgb, &mut g.ids);
    g.save("mobs_close", w, h)?;
    flat.teleport(0.5, y, 0.5, 0.0, 0.0);

    // Blocks: every solid full block the task generator uses, in two rows on flat ground.
    use voxel_sim::Block as B;
    let blocks = [
        B::Stone,
        B::Cobblestone,
        B::Dirt,
        B::Grass,
        B::Sand,
        B::Gravel,
        B::Log,
        B::Leaves,
        B::Planks,
        B::Snow,
        B::Cactus,
        B::CoalOre,
        B::IronOre,
        B::GoldOre,
        B::DiamondOre,
        B::DiamondBlock,
        B::CraftingTable,
        B::Furnace,
        B::Anvil,
        B::Chest,
    ];
    let by = y as i32;
    for (i, &b) in blocks.iter().enumerate() {
        let (col, row) = ((i % 10) as i32, (i / 10) as i32);
        flat.world.set(4 - col * 2 + 5, by + row * 2, 8, b);
    }
    let view = View {
        eye: [0.5, y + 2.0, 1.0],
        yaw: 0.0,
        pitch: 5.0,
    };
    r.render(&flat.world, &view, &[], &mut g.rgb, &mut g.ids);
    g.save("blocks", w, h)?;

    // The car's room: the car's first view, and a goal view from above the ball.
    let mut rc = Renderer::new(car_camera(w, h));
    for layout in [Layout::Easy, Layout::Hard] {
        let mut room = Room::new(layout);
        rc.render_room(&room, &room.start(), &mut g.rgb, &mut g.ids);
        g.save(&format!("room_{layout}_start"), w, h)?;
        // As the paper's goal photos: the car held up in the air, looking down at the ball.
        let b = room.ball();
        let (gx, gy) = (b[0] - 0.6, b[1] + 0.2);
        room.camera_height = 1.2;
        let goal = CarPose {
            x: gx,
            y: gy,
            yaw: (b[1] - gy).atan2(b[0] - gx),
            pitch: -55f64.to_radians(),
        };
        rc.render_room(&room, &goal, &mut g.rgb, &mut g.ids);
        g.save(&format!("room_{layout}_goal"), w, h)?;
    }
    Ok(g.written)
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(n) => {
            println!("wrote {n} PNGs");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("sim-gallery: {e:#}");
            ExitCode::FAILURE
        }
    }
}
