//! Once its meshes are cached, rendering allocates nothing, mob models included (its own
//! test binary: the counting allocator is global).
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use voxel_sim::render::{Camera, PixelId, Renderer, View};
use voxel_sim::{Env, EnvConfig};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn rendering_with_warm_caches_does_not_allocate() {
    let env = Env::new(
        4,
        EnvConfig {
            mobs: 12,
            ..EnvConfig::default()
        },
    );
    let mut r = Renderer::new(Camera::minerl(96, 96));
    let (mut rgb, mut ids) = (vec![0u8; 3 * 96 * 96], vec![0u32; 96 * 96]);
    let mut view = View::of_body(&env.player.body);
    // Frames (of the 24) that show a mob.
    let mut turn = |r: &mut Renderer, view: &mut View| {
        let mut with_mobs = 0;
        for k in 0..24 {
            view.yaw += 15.0;
            view.pitch = (k % 5) as f64 * 10.0 - 20.0;
            r.render(&env.world, view, &env.mobs, &mut rgb, &mut ids);
            with_mobs += ids
                .iter()
                .any(|&i| matches!(PixelId::decode(i), PixelId::Entity(_)))
                as usize;
        }
        with_mobs
    };
    turn(&mut r, &mut view);
    let before = ALLOCS.load(Ordering::Relaxed);
    let with_mobs = turn(&mut r, &mut view);
    assert_eq!(ALLOCS.load(Ordering::Relaxed) - before, 0);
    assert!(with_mobs >= 3, "only {with_mobs} frames show a mob");
}
