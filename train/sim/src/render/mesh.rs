//! Chunk meshes: the faces of a chunk that touch a transparent neighbour, built once and
//! cached with the edit stamps that invalidate them.

use super::*;

impl Renderer {
    pub(super) fn chunk_ref<'a>(
        world: &'a World,
        generated: &'a HashMap<(i32, i32), Chunk>,
        key: (i32, i32),
    ) -> &'a Chunk {
        world
            .loaded_chunk(key.0, key.1)
            .unwrap_or_else(|| &generated[&key])
    }

    pub(super) fn ensure_mesh(&mut self, world: &World, cx: i32, cz: i32) {
        let keys = [
            (cx, cz),
            (cx - 1, cz),
            (cx + 1, cz),
            (cx, cz - 1),
            (cx, cz + 1),
        ];
        // The chunk's own edits, and each neighbour's edits near the shared side (all that
        // its mesh reads of them).
        let stamps = [
            world.chunk_stamp(cx, cz),
            world.edge_stamp(cx - 1, cz, 1),
            world.edge_stamp(cx + 1, cz, 0),
            world.edge_stamp(cx, cz - 1, 3),
            world.edge_stamp(cx, cz + 1, 2),
        ];
        if self
            .meshes
            .get(&(cx, cz))
            .is_some_and(|m| m.stamps == stamps)
        {
            return;
        }
        let gen = *world.generator();
        for k in keys {
            if world.loaded_chunk(k.0, k.1).is_none() {
                self.generated
                    .entry(k)
                    .or_insert_with(|| gen.generate_chunk(k.0, k.1));
            }
        }
        let chunks = keys.map(|k| Self::chunk_ref(world, &self.generated, k));
        let mut mesh = self.meshes.remove(&(cx, cz)).unwrap_or(Mesh {
            stamps,
            faces: Vec::new(),
            water: Vec::new(),
            y_range: (0, 0),
            sections: Vec::new(),
            wsections: Vec::new(),
        });
        mesh.stamps = stamps;
        build_mesh(cx, cz, &chunks, &mut mesh);
        self.meshes.insert((cx, cz), mesh);
    }
}

/// Neighbour offsets per direction.
pub(super) const DIRS: [[i32; 3]; 6] = [
    [-1, 0, 0],
    [1, 0, 0],
    [0, -1, 0],
    [0, 1, 0],
    [0, 0, -1],
    [0, 0, 1],
];

/// Faces of chunk `(cx, cz)` that touch a transparent neighbour. `chunks` is the chunk and
/// its −x, +x, −z, +z neighbours.
pub(super) fn build_mesh(cx: i32, cz: i32, chunks: &[&Chunk; 5], mesh: &mut Mesh) {
    mesh.faces.clear();
    mesh.water.clear();
    let c = chunks[0];
    let top = (0..HEIGHT)
        .rev()
        .find(|&y| {
            let s = Chunk::index(0, y, 0);
            c.blocks[s..s + (CHUNK * CHUNK) as usize]
                .iter()
                .any(|&b| b != 0)
        })
        .unwrap_or(-1);
    let at = |lx: i32, y: i32, lz: i32| -> Block {
        if y < 0 {
            return Block::Bedrock;
        }
        if y >= HEIGHT {
            return Block::Air;
        }
        let (k, lx, lz) = if lx < 0 {
            (1, lx + CHUNK, lz)
        } else if lx >= CHUNK {
            (2, lx - CHUNK, lz)
        } else if lz < 0 {
            (3, lx, lz + CHUNK)
        } else if lz >= CHUNK {
            (4, lx, lz - CHUNK)
        } else {
            (0, lx, lz)
        };
        chunks[k].get(lx, y, lz)
    };
    // Sky light, Minecraft-like but simplified: a cell under open sky (nothing solid or leafy
    // above it in its column) is fully lit; a covered cell gets 0.45 plus 0.1 for each of its
    // four horizontal neighbours that is under open sky (overhangs and tree shade are a
    // little darker, caves much darker). A face takes the light of the cell it faces.
    // Column tops for the chunk and a two-column border (a border cell's neighbours must be
    // known too; diagonal corners, which the five chunks don't hold, borrow the nearest held
    // column). Leaves are solid, so they shade.
    const B: i32 = 2;
    let mut sky_top = [[-1i32; (CHUNK + 2 * B) as usize]; (CHUNK + 2 * B) as usize];
    for (i, row) in sky_top.iter_mut().enumerate() {
        for (j, t) in row.iter_mut().enumerate() {
            let (lx, mut lz) = (i as i32 - B, j as i32 - B);
            if !(0..CHUNK).contains(&lx) && !(0..CHUNK).contains(&lz) {
                lz = lz.clamp(0, CHUNK - 1);
            }
            *t = (0..HEIGHT)
                .rev()
                .find(|&y| at(lx, y, lz).is_solid())
                .unwrap_or(-1);
        }
    }
    let open = |lx: i32, y: i32, lz: i32| -> bool {
        let hi = CHUNK + 2 * B - 1;
        let (i, j) = ((lx + B).clamp(0, hi), (lz + B).clamp(0, hi));
        y > sky_top[i as usize][j as usize]
    };
    let light_at = |lx: i32, y: i32, lz: i32| -> u8 {
        if open(lx, y, lz) {
            return 255;
        }
        let k = [(-1, 0), (1, 0), (0, -1), (0, 1)]
            .iter()
            .filter(|(dx, dz)| open(lx + dx, y, lz + dz))
            .count();
        ((0.45 + 0.1 * k as f32) * 255.0) as u8
    };
    // Whether each block byte is transparent, for the fast test below.
    let mut clear = [false; 256];
    for (i, t) in clear.iter_mut().enumerate() {
        *t = Block::from_u8(i as u8).is_transparent();
    }
    let (mut ylo, mut yhi) = (HEIGHT, -1);
    for y in 0..=top {
        for lz in 0..CHUNK {
            for lx in 0..CHUNK {
                let k = Chunk::index(lx, y, lz);
                let raw = c.blocks[k];
                let b = Block::from_u8(raw);
                if b == Block::Air {
                    continue;
                }
                // Most blocks are opaque and buried: an opaque full cell inside the chunk
                // whose six neighbours are all opaque has no face (the loop below would
                // find none), so skip it on a direct look at the six bytes.
                let interior = (1..CHUNK - 1).contains(&lx)
                    && (1..CHUNK - 1).contains(&lz)
                    && (1..HEIGHT - 1).contains(&y);
                if interior && !clear[raw as usize] && b.shape().is_none() {
                    let (sz, sy) = (CHUNK as usize, (CHUNK * CHUNK) as usize);
                    let nbs = [k - 1, k + 1, k - sy, k + sy, k - sz, k + sz];
                    if nbs.iter().all(|&n| !clear[c.blocks[n] as usize]) {
                        continue;
                    }
                }
                let pos = [cx * CHUNK + lx, y, cz * CHUNK + lz];
                // Blocks smaller than their cell never cull a neighbour.
                let always = b.shape().is_some();
                let before = mesh.faces.len() + mesh.water.len();
                let list = if b == Block::Water {
                    &mut mesh.water
                } else {
                    &mut mesh.faces
                };
                for (dir, d) in DIRS.iter().enumerate() {
                    let nb = at(lx + d[0], y + d[1], lz + d[2]);
                    if always || (nb.is_transparent() && nb != b) {
                        // A small block is lit by its own cell, a full face by the one it faces.
                        let light = if always {
                            light_at(lx, y, lz)
                        } else {
                            light_at(lx + d[0], y + d[1], lz + d[2])
                        };
                        list.push(MeshFace {
                            pos,
                            dir: dir as u8,
                            block: b,
                            small: always,
                            light,
                        });
                    }
                }
                if mesh.faces.len() + mesh.water.len() > before {
                    ylo = ylo.min(y);
                    yhi = yhi.max(y);
                }
            }
        }
    }
    mesh.y_range = (ylo, yhi);
    sections(&mesh.faces, &mut mesh.sections);
    sections(&mesh.water, &mut mesh.wsections);
}

/// Splits a face list (in the build order: by `y`, then `z`, then `x`) into runs of
/// [`SECTION`] block levels, each with the levels its faces occupy.
fn sections(faces: &[MeshFace], out: &mut Vec<Section>) {
    out.clear();
    for (i, f) in faces.iter().enumerate() {
        let y = f.pos[1];
        match out.last_mut() {
            Some(s) if s.ylo.div_euclid(SECTION) == y.div_euclid(SECTION) => {
                s.end = i as u32 + 1;
                s.yhi = s.yhi.max(y);
            }
            _ => out.push(Section {
                start: i as u32,
                end: i as u32 + 1,
                ylo: y,
                yhi: y,
            }),
        }
    }
}
