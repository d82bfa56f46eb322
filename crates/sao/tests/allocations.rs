//! A frame after the first allocates nothing (its own test binary: it installs a counting
//! global allocator, which must not see other tests' allocations).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use sao::{DepthFormat, DepthImage, Projection, Sao, Settings};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator, only counting calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as ours.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as ours.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as ours.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by `frames` calls of `frame`.
fn allocations_in(frames: usize, mut frame: impl FnMut()) -> usize {
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for _ in 0..frames {
        frame();
    }
    ALLOCATIONS.load(Ordering::SeqCst) - before
}

#[test]
fn frames_after_the_first_allocate_nothing_and_scratch_fits_16_bytes_per_pixel() {
    let (w, h) = (320, 200);
    let p = Projection::perspective(1.0, 1.6, 0.1, 100.0).unwrap();
    let depth: Vec<f32> = (0..w * h)
        .map(|i| 0.9 + 0.09 * ((i % w) as f32 / w as f32) * ((i / w) as f32 / h as f32))
        .collect();
    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    pool.install(|| {
        let mut sao = Sao::new(Settings {
            guard_band: 4,
            ..Settings::pc()
        })
        .unwrap();
        sao.compute(&image, &p).unwrap();
        sao.compute(&image, &p).unwrap();
        let allocations = allocations_in(5, || {
            sao.compute(&image, &p).unwrap();
        });
        assert_eq!(allocations, 0, "allocations in 5 frames");
        let per_pixel = sao.scratch_bytes() as f64 / (w * h) as f64;
        assert!(per_pixel <= 16.0, "{per_pixel} bytes of scratch per pixel");

        // Half resolution and temporal accumulation allocate nothing after the first frame
        // either; the history is 16 bytes per pixel (two ping-pong texels).
        for (half_resolution, temporal, budget) in
            [(true, false, 13.0), (false, true, 32.0), (true, true, 29.0)]
        {
            let mut sao = Sao::new(Settings {
                half_resolution,
                temporal,
                ..Settings::pc()
            })
            .unwrap();
            sao.compute(&image, &p).unwrap();
            let allocations = allocations_in(3, || {
                sao.compute(&image, &p).unwrap();
            });
            assert_eq!(
                allocations, 0,
                "allocations, half {half_resolution} temporal {temporal}"
            );
            let per_pixel = sao.scratch_bytes() as f64 / (w * h) as f64;
            assert!(
                per_pixel <= budget,
                "half {half_resolution} temporal {temporal}: {per_pixel} B/px"
            );
            eprintln!("half {half_resolution} temporal {temporal}: {per_pixel:.1} B/px");
        }

        // Conditioning quantised depth (Settings::depth_step) neither: its two buffers are
        // 8 bytes per pixel, and the ramps' sweeps 320 bytes per pixel of the longer side per
        // worker (about 3.2 of the 27 bytes at this size, 0.6 at 1080p).
        let linear: Vec<f32> = (0..w * h)
            .map(|i| (300.0 + ((i % w) + (i / w)) as f32).round() * 0.01)
            .collect();
        let image = DepthImage::new(&linear, w, h, DepthFormat::Linear).unwrap();
        let mut sao = Sao::new(Settings {
            depth_step: sao::quantisation::DepthStep::Linear { metres: 0.01 },
            ..Settings::pc()
        })
        .unwrap();
        sao.compute(&image, &p).unwrap();
        let allocations = allocations_in(3, || {
            sao.compute(&image, &p).unwrap();
        });
        assert_eq!(allocations, 0, "allocations, depth step");
        let per_pixel = sao.scratch_bytes() as f64 / (w * h) as f64;
        assert!(per_pixel <= 27.0, "depth step: {per_pixel} B/px");
    });
}
