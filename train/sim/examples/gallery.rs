//! Writes a few 224×224 frames as binary PPM (RGB and the id buffer in false colour) to look
//! at: `cargo run -p voxel-sim --release --example gallery -- [out_dir]` (default
//! `target/gallery`). One view per biome found near the origin, plus one with mobs.
use std::io::Write;
use std::path::Path;
use voxel_sim::render::{Camera, Renderer, View};
use voxel_sim::worldgen::SEA_LEVEL;
use voxel_sim::{Biome, Env, EnvConfig};

fn write_ppm(path: &Path, w: usize, h: usize, rgb: &[u8]) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    write!(f, "P6\n{w} {h}\n255\n")?;
    f.write_all(rgb)?;
    f.flush()
}

/// Ids hashed to colours; sky stays black.
fn false_colour(ids: &[u32]) -> Vec<u8> {
    ids.iter()
        .flat_map(|&id| {
            if id == 0 {
                return [0, 0, 0];
            }
            let h = voxel_sim::rng::splitmix64(id as u64);
            [h as u8, (h >> 8) as u8, (h >> 16) as u8]
        })
        .collect()
}

fn main() -> std::io::Result<()> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "target/gallery".into());
    let out = Path::new(&out);
    std::fs::create_dir_all(out)?;
    let (w, h) = (224, 224);
    let mut r = Renderer::new(Camera::minerl(w, h));
    let (mut rgb, mut ids) = (vec![0u8; 3 * w * h], vec![0u32; w * h]);
    let mut env = Env::new(
        1,
        EnvConfig {
            mobs: 12,
            ..EnvConfig::default()
        },
    );
    let mut shots: Vec<(String, View)> = vec![(
        "spawn_mobs".into(),
        View {
            pitch: 15.0,
            ..View::of_body(&env.player.body)
        },
    )];
    // The first dry column of each biome on a coarse scan round the origin.
    for biome in Biome::ALL {
        let found = (0..200)
            .flat_map(|i| (0..200).map(move |j| (i * 16 - 1600, j * 16 - 1600)))
            .find(|&(x, z)| {
                env.world.biome_at(x, z) == biome && env.world.top_y(x, z) > SEA_LEVEL + 1
            });
        if let Some((x, z)) = found {
            let y = env.world.top_y(x, z) as f64 + 1.0;
            env.teleport(x as f64 + 0.5, y, z as f64 + 0.5, 45.0, 10.0);
            shots.push((
                format!("{biome:?}").to_lowercase(),
                View::of_body(&env.player.body),
            ));
        }
    }
    let mobs = env.mobs.clone();
    for (i, (name, view)) in shots.iter().enumerate() {
        let m: &[_] = if i == 0 { &mobs } else { &[] };
        r.render(&env.world, view, m, &mut rgb, &mut ids);
        write_ppm(&out.join(format!("{name}.ppm")), w, h, &rgb)?;
        write_ppm(
            &out.join(format!("{name}_ids.ppm")),
            w,
            h,
            &false_colour(&ids),
        )?;
        println!("{}", out.join(format!("{name}.ppm")).display());
    }
    Ok(())
}
