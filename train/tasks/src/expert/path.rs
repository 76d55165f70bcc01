//! A* over the voxel grid for a walking player: the nodes are cells where the feet can stand,
//! with a solid floor below and two free cells of body space. Moves go to the 8 neighbours:
//!
//! * level, straight or diagonal (no cutting corners: both side cells must be free);
//! * up one block, straight only, with a jump (needs head room above the start);
//! * down one to three blocks, straight only, walking off the edge (a longer drop hurts, so
//!   it is not taken).
//!
//! Water, lava and cactus are never body space or floor, so paths go around them. The
//! search is bounded: it keeps to a box around start and goal and expands at most
//! [`PathQuery::max_expansions`] nodes. When no path reaches the goal region, it returns the
//! path to the node closest to the goal, and the follower replans from there.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};
use voxel_sim::world::HEIGHT;
use voxel_sim::{Block, World};

/// The largest drop a path takes (blocks). From 4 blocks, Minecraft fall damage starts.
pub const MAX_DROP: i32 = 3;

/// Whether a body can occupy the cell (feet or head): not solid, not liquid, not cactus.
pub fn passable(b: Block) -> bool {
    !b.is_solid() && !b.is_liquid() && b != Block::Cactus
}

/// Whether the block can be stood on.
fn floor_ok(b: Block) -> bool {
    b.is_solid() && b != Block::Cactus
}

/// Whether feet can stand at cell `(x, y, z)`.
pub fn standable(w: &mut World, x: i32, y: i32, z: i32) -> bool {
    (1..HEIGHT - 2).contains(&y)
        && floor_ok(w.get(x, y - 1, z))
        && passable(w.get(x, y, z))
        && passable(w.get(x, y + 1, z))
}

/// The standable cell a body at feet position `p` occupies: its cell, or the one below when
/// it is mid-step or mid-air above a floor.
pub fn feet_cell(w: &mut World, p: [f64; 3]) -> [i32; 3] {
    let (x, z) = (p[0].floor() as i32, p[2].floor() as i32);
    let y = (p[1] + 1e-3).floor() as i32;
    for dy in 0..=MAX_DROP + 1 {
        if standable(w, x, y - dy, z) {
            return [x, y - dy, z];
        }
    }
    [x, y, z]
}

/// Where to go: any standable cell from which `target` is within `radius`: measured from the
/// eye (3-D) when `from_eye`, else horizontally from the cell's centre with the feet at most
/// `max_dy` blocks from `target`'s height.
#[derive(Clone, Copy, Debug)]
pub struct PathQuery {
    pub target: [f64; 3],
    pub radius: f64,
    pub from_eye: bool,
    /// The goal cell must also see `target` from its eye: no solid block on the way.
    pub line_of_sight: bool,
    /// Cells nearer than this (horizontally) do not count (archery keeps its distance).
    pub min_radius: f64,
    pub max_dy: f64,
    pub max_expansions: usize,
    /// How far (blocks) the search may stray outside the start–goal box.
    pub margin: i32,
}

impl PathQuery {
    pub fn new(target: [f64; 3], radius: f64) -> Self {
        PathQuery {
            target,
            radius,
            from_eye: false,
            line_of_sight: false,
            min_radius: 0.0,
            max_dy: 3.0,
            max_expansions: 40_000,
            margin: 12,
        }
    }

    fn horizontal(&self, c: [i32; 3]) -> f64 {
        let dx = c[0] as f64 + 0.5 - self.target[0];
        let dz = c[2] as f64 + 0.5 - self.target[2];
        (dx * dx + dz * dz).sqrt()
    }

    pub fn is_goal(&self, w: &mut World, c: [i32; 3]) -> bool {
        let d = self.horizontal(c);
        let eye_y = c[1] as f64 + voxel_sim::physics::EYE_HEIGHT;
        let near = if self.from_eye {
            let dy = eye_y - self.target[1];
            (d * d + dy * dy).sqrt() <= self.radius
        } else {
            d <= self.radius && (c[1] as f64 - self.target[1]).abs() <= self.max_dy
        };
        near && d >= self.min_radius
            && (!self.line_of_sight
                || sees(
                    w,
                    [c[0] as f64 + 0.5, eye_y, c[2] as f64 + 0.5],
                    self.target,
                ))
    }

    /// Lower bound on the remaining cost: the horizontal distance to the goal ring.
    fn heuristic(&self, c: [i32; 3]) -> f64 {
        let d = self.horizontal(c);
        (d - self.radius).max(self.min_radius - d).max(0.0)
    }
}

/// Whether the segment from `eye` to `p` is free of solid blocks.
pub fn sees(w: &mut World, eye: [f64; 3], p: [f64; 3]) -> bool {
    let d = [p[0] - eye[0], p[1] - eye[1], p[2] - eye[2]];
    let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    voxel_sim::physics::raycast(w, eye, d, len, Block::is_solid).is_none()
}

/// A found path: standable cells from the start (first) to the end (last).
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    pub cells: Vec<[i32; 3]>,
    /// Whether the last cell is in the goal region (else it is the closest one reached).
    pub reaches_goal: bool,
    pub expansions: usize,
}

#[derive(PartialEq)]
struct Open {
    f: f64,
    g: f64,
    cell: [i32; 3],
}

impl Eq for Open {}

impl Ord for Open {
    fn cmp(&self, o: &Self) -> Ordering {
        // A min-heap on f, ties to the deeper node (larger g), then by cell for determinism.
        o.f.total_cmp(&self.f)
            .then(self.g.total_cmp(&o.g))
            .then(o.cell.cmp(&self.cell))
    }
}

impl PartialOrd for Open {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

const DIRS: [(i32, i32); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];

/// The moves out of `c`: (next cell, cost).
fn moves(w: &mut World, c: [i32; 3], out: &mut Vec<([i32; 3], f64)>) {
    out.clear();
    let [x, y, z] = c;
    for (dx, dz) in DIRS {
        let (nx, nz) = (x + dx, z + dz);
        if dx != 0 && dz != 0 {
            // Diagonal: level only, both side columns free at feet and head.
            let free = |w: &mut World, x: i32, z: i32| {
                passable(w.get(x, y, z)) && passable(w.get(x, y + 1, z))
            };
            if free(w, nx, z) && free(w, x, nz) && standable(w, nx, y, nz) {
                out.push(([nx, y, nz], std::f64::consts::SQRT_2));
            }
            continue;
        }
        if standable(w, nx, y, nz) {
            out.push(([nx, y, nz], 1.0));
            continue;
        }
        // Up one: the target column has a floor at y and room above; the start has head
        // room for the jump.
        if standable(w, nx, y + 1, nz) && passable(w.get(x, y + 2, z)) {
            out.push(([nx, y + 1, nz], 2.0));
            continue;
        }
        // Down: walk off into the target column while it is free, land on its first floor.
        if !(passable(w.get(nx, y, nz)) && passable(w.get(nx, y + 1, nz))) {
            continue;
        }
        for drop in 1..=MAX_DROP {
            let ny = y - drop;
            if !passable(w.get(nx, ny, nz)) {
                break;
            }
            if standable(w, nx, ny, nz) {
                out.push(([nx, ny, nz], 1.0 + 0.3 * drop as f64));
                break;
            }
        }
    }
}

/// A* from `start` to the region of `q` (see the module docs).
pub fn find_path(w: &mut World, start: [i32; 3], q: &PathQuery) -> Path {
    let lo = [
        start[0].min(q.target[0].floor() as i32) - q.margin,
        start[2].min(q.target[2].floor() as i32) - q.margin,
    ];
    let hi = [
        start[0].max(q.target[0].floor() as i32) + q.margin,
        start[2].max(q.target[2].floor() as i32) + q.margin,
    ];
    let mut open = BinaryHeap::new();
    let mut came: HashMap<[i32; 3], ([i32; 3], f64)> = HashMap::new();
    came.insert(start, (start, 0.0));
    open.push(Open {
        f: q.heuristic(start),
        g: 0.0,
        cell: start,
    });
    let mut best = (q.heuristic(start), start);
    let mut expansions = 0;
    let mut next = Vec::with_capacity(8);
    let mut goal = None;
    while let Some(Open { g, cell, .. }) = open.pop() {
        if came.get(&cell).is_some_and(|&(_, gc)| gc < g) {
            continue; // a stale entry
        }
        if q.is_goal(w, cell) {
            goal = Some(cell);
            break;
        }
        expansions += 1;
        if expansions > q.max_expansions {
            break;
        }
        let h = q.heuristic(cell);
        if h < best.0 {
            best = (h, cell);
        }
        moves(w, cell, &mut next);
        for &(n, cost) in &next {
            if n[0] < lo[0] || n[0] > hi[0] || n[2] < lo[1] || n[2] > hi[1] {
                continue;
            }
            let ng = g + cost;
            if came.get(&n).is_none_or(|&(_, gn)| ng < gn) {
                came.insert(n, (cell, ng));
                open.push(Open {
                    f: ng + q.heuristic(n),
                    g: ng,
                    cell: n,
                });
            }
        }
    }
    let (end, reaches_goal) = match goal {
        Some(c) => (c, true),
        None => (best.1, false),
    };
    let mut cells = vec![end];
    let mut c = end;
    while c != start {
        c = came[&c].0;
        cells.push(c);
    }
    cells.reverse();
    Path {
        cells,
        reaches_goal,
        expansions,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use voxel_sim::WorldGen;

    /// A flat stone floor at y = 10 (feet at 11) over 64×64 blocks, air above.
    fn flat() -> World {
        let mut w = World::new(WorldGen::flat());
        for x in -32..32 {
            for z in -32..32 {
                for y in 0..HEIGHT {
                    let b = if y <= 10 { Block::Stone } else { Block::Air };
                    w.set(x, y, z, b);
                }
            }
        }
        w
    }

    fn cost(p: &Path) -> usize {
        p.cells.len()
    }

    #[test]
    fn open_ground_goes_straight_and_diagonal() {
        let mut w = flat();
        let q = PathQuery::new([10.5, 11.0, 10.5], 0.1);
        let p = find_path(&mut w, [0, 11, 0], &q);
        assert!(p.reaches_goal);
        // Ten diagonal steps.
        assert_eq!(cost(&p), 11, "{:?}", p.cells);
        assert_eq!(*p.cells.last().unwrap(), [10, 11, 10]);
    }

    #[test]
    fn a_wall_is_walked_around_and_a_one_block_step_is_jumped() {
        let mut w = flat();
        // A wall two high across x = 5 from z = -5 to 5.
        for z in -5..=5 {
            w.set(5, 11, z, Block::Stone);
            w.set(5, 12, z, Block::Stone);
        }
        let q = PathQuery::new([8.5, 11.0, 0.5], 0.1);
        let p = find_path(&mut w, [2, 11, 0], &q);
        assert!(p.reaches_goal);
        assert!(
            p.cells.iter().all(|c| c[1] == 11),
            "no climbing a 2-high wall"
        );
        assert!(
            p.cells.iter().any(|c| c[2].abs() >= 6),
            "goes round: {:?}",
            p.cells
        );
        // A single block step up is climbed (jump), not walked around.
        let mut w = flat();
        for z in -20..=20 {
            for x in 5..=12 {
                w.set(x, 11, z, Block::Stone);
            }
        }
        let q = PathQuery::new([8.5, 12.0, 0.5], 0.1);
        let p = find_path(&mut w, [2, 11, 0], &q);
        assert!(p.reaches_goal);
        assert!(p.cells.iter().any(|c| c[1] == 12));
        assert!(
            p.cells.iter().all(|c| c[2] == 0),
            "straight over the step: {:?}",
            p.cells
        );
    }

    #[test]
    fn water_lava_and_deep_drops_are_avoided() {
        for hazard in [Block::Water, Block::Lava] {
            let mut w = flat();
            // A pool across the straight line, with a dry way round at |z| > 4.
            for x in 4..=6 {
                for z in -4..=4 {
                    w.set(x, 10, z, hazard);
                }
            }
            let q = PathQuery::new([9.5, 11.0, 0.5], 0.1);
            let p = find_path(&mut w, [1, 11, 0], &q);
            assert!(p.reaches_goal, "{hazard:?}");
            for c in &p.cells {
                assert!(floor_ok(w.get(c[0], c[1] - 1, c[2])), "{hazard:?}: {c:?}");
                assert!(
                    !(4..=6).contains(&c[0]) || c[2].abs() > 4,
                    "{hazard:?}: {c:?}"
                );
            }
        }
        // A 5-deep trench across the way: its floor is not walked into; a 3-deep one is.
        for (depth, crosses) in [(5, false), (3, true)] {
            let mut w = flat();
            for z in -32..32 {
                for y in 11 - depth..=10 {
                    w.set(5, y, z, Block::Air);
                }
            }
            let q = PathQuery::new([5.5, (11 - depth) as f64, 0.5], 0.1);
            let mut q = q;
            q.max_dy = 0.0;
            let p = find_path(&mut w, [1, 11, 0], &q);
            assert_eq!(p.reaches_goal, crosses, "depth {depth}: {:?}", p.cells);
        }
    }

    #[test]
    fn an_unreachable_goal_gives_the_closest_cell() {
        let mut w = flat();
        // The goal is boxed in by a 3-high ring.
        for x in 8..=12 {
            for z in -2i32..=2 {
                if x == 8 || x == 12 || z.abs() == 2 {
                    for y in 11..=13 {
                        w.set(x, y, z, Block::Stone);
                    }
                }
            }
        }
        let mut q = PathQuery::new([10.5, 11.0, 0.5], 0.1);
        q.max_expansions = 5_000;
        let p = find_path(&mut w, [0, 11, 0], &q);
        assert!(!p.reaches_goal);
        let end = *p.cells.last().unwrap();
        assert!((end[0] - 7).abs() <= 1 && end[2].abs() <= 1, "{end:?}");
    }

    #[test]
    fn the_archery_ring_keeps_its_distance() {
        let mut w = flat();
        let mut q = PathQuery::new([0.5, 11.0, 0.5], 8.0);
        q.min_radius = 5.0;
        let p = find_path(&mut w, [1, 11, 0], &q);
        assert!(p.reaches_goal);
        let end = *p.cells.last().unwrap();
        let d = ((end[0] as f64 + 0.5 - 0.5).powi(2) + (end[2] as f64).powi(2)).sqrt();
        assert!((5.0..=8.0).contains(&d), "{end:?} at {d}");
    }
}
