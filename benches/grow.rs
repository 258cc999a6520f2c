//! Criterion benchmarks of the grey-regions post-processing at 640×480:
//! connected components of an instrument-like mask (three large blobs and
//! ~900 specks), binary erosion / dilation (2 iterations of 3 × 3, and a
//! radius-5 disk), the boundary band, and seeded region growing on the grey
//! (channel mean) version of the shared scene with seeds covering ~70 % of
//! the pixels (heap and bucket queues), and the instrument pipeline's case:
//! a float32 RGB 320×240 scene with ~75 % of the pixels seeded in a few
//! dozen regions (8-connectivity, bucket queue), and the pipeline's whole
//! growing stage at 640×480 (block seeds, half-resolution growing of the
//! opponent image, expansion and hole filling).
//!
//! Run: `cargo bench --bench grow`.

use std::hint::black_box;
use std::time::Duration;

use chromaseg::filter::{
    binary_dilation, binary_erosion, boundary_band, opponent_blocks, Footprint, MorphParams,
};
use chromaseg::instrument::{grow_candidates, GrowStage};
use chromaseg::region::{label, seeded_region_growing, Connectivity, SrgParams, SrgQueue};
use criterion::{criterion_group, criterion_main, Criterion};
use ndarray::{Array2, Array3};

mod common;

/// Two slanted bars from the border, a disc, and specks (a 64-bit LCG).
pub fn instrument_mask(h: usize, w: usize) -> Array2<bool> {
    let mut s = 0x1234_5678_u64;
    Array2::from_shape_fn((h, w), |(y, x)| {
        s = s
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let (fy, fx) = (y as f64, x as f64);
        let bar1 = (fy - 0.6 * fx - 50.0).abs() < 40.0 && fx < 450.0;
        let bar2 = (fy + 0.8 * fx - 700.0).abs() < 30.0 && fx > 300.0;
        let disc = (fy - 100.0).powi(2) + (fx - 500.0).powi(2) < 3600.0;
        bar1 || bar2 || disc || (s >> 33) % 1000 < 3
    })
}

/// Grey scene and seeds: the components of each 32-level band of the grey
/// image, eroded by a 5 × 5 square.
pub fn srg_input(h: usize, w: usize) -> (Array3<u8>, Array2<u32>) {
    let rgb = common::scene(h, w);
    let grey = Array3::from_shape_fn((h, w, 1), |(y, x, _)| {
        ((rgb[[y, x, 0]] as u32 + rgb[[y, x, 1]] as u32 + rgb[[y, x, 2]] as u32) / 3) as u8
    });
    let mut seeds = Array2::<u32>::zeros((h, w));
    let mut next = 0u32;
    for band in 0..8u8 {
        let m = grey.slice(ndarray::s![.., .., 0]).mapv(|v| v / 32 == band);
        let p = MorphParams {
            radius: 2,
            ..Default::default()
        };
        let e = binary_erosion(m.view(), &p).unwrap();
        let c = label(e.view(), Connectivity::Eight).unwrap();
        for ((y, x), &l) in c.labels.indexed_iter() {
            if l > 0 {
                seeds[[y, x]] = next + l;
            }
        }
        next += c.n as u32;
    }
    (grey, seeds)
}

/// Float RGB scene in `[0, 1]` and seeds: the components of each 32-level
/// band of the grey (channel mean) image, eroded by a 3 × 3 square, kept
/// when larger than 100 pixels (a few cores and background components).
pub fn srg_input_rgb(h: usize, w: usize) -> (Array3<f32>, Array2<u32>) {
    let rgb = common::scene(h, w);
    let img = rgb.mapv(|v| v as f32 / 255.0);
    let mut seeds = Array2::<u32>::zeros((h, w));
    let mut next = 0u32;
    for band in 0..8u32 {
        let m = Array2::from_shape_fn((h, w), |(y, x)| {
            (rgb[[y, x, 0]] as u32 + rgb[[y, x, 1]] as u32 + rgb[[y, x, 2]] as u32) / 3 / 32 == band
        });
        let p = MorphParams {
            radius: 1,
            ..Default::default()
        };
        let e = binary_erosion(m.view(), &p).unwrap();
        let c = label(e.view(), Connectivity::Eight).unwrap();
        let mut size = vec![0usize; c.n + 1];
        for &l in c.labels.iter() {
            size[l as usize] += 1;
        }
        let mut id = vec![0u32; c.n + 1];
        for l in 1..=c.n {
            if size[l] > 100 {
                next += 1;
                id[l] = next;
            }
        }
        for ((y, x), &l) in c.labels.indexed_iter() {
            if id[l as usize] > 0 {
                seeds[[y, x]] = id[l as usize];
            }
        }
    }
    (img, seeds)
}

fn bench_grow(c: &mut Criterion) {
    let (h, w) = (480, 640);
    let mut g = c.benchmark_group("grow_640x480");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    let m = instrument_mask(h, w);
    for (name, conn) in [("label8", Connectivity::Eight), ("label4", Connectivity::Four)] {
        g.bench_function(name, |b| {
            b.iter(|| black_box(label(black_box(m.view()), conn).unwrap()))
        });
    }
    let two = MorphParams {
        iterations: 2,
        ..Default::default()
    };
    let disk5 = MorphParams {
        radius: 5,
        shape: Footprint::Disk,
        iterations: 1,
    };
    g.bench_function("erode_3x3_x2", |b| {
        b.iter(|| black_box(binary_erosion(m.view(), &two).unwrap()))
    });
    g.bench_function("dilate_3x3_x2", |b| {
        b.iter(|| black_box(binary_dilation(m.view(), &two).unwrap()))
    });
    g.bench_function("erode_disk5", |b| {
        b.iter(|| black_box(binary_erosion(m.view(), &disk5).unwrap()))
    });
    g.bench_function("boundary_band_2_2", |b| {
        b.iter(|| black_box(boundary_band(m.view(), 2, 2, Footprint::Square).unwrap()))
    });
    let (grey, seeds) = srg_input(h, w);
    let cover = seeds.iter().filter(|&&l| l > 0).count() as f64 / (h * w) as f64;
    eprintln!("srg seeds cover {:.1} % of the pixels", 100.0 * cover);
    for (name, queue) in [("srg_heap", SrgQueue::Heap), ("srg_bucket", SrgQueue::Bucket)] {
        let p = SrgParams {
            queue,
            ..Default::default()
        };
        g.bench_function(name, |b| {
            b.iter(|| black_box(seeded_region_growing(grey.view(), seeds.view(), None, &p).unwrap()))
        });
    }
    g.finish();
    let (h, w) = (240, 320);
    let mut g = c.benchmark_group("grow_320x240");
    g.sample_size(30)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    let (rgb, seeds) = srg_input_rgb(h, w);
    let cover = seeds.iter().filter(|&&l| l > 0).count() as f64 / (h * w) as f64;
    let n = seeds.iter().copied().max().unwrap_or(0);
    eprintln!(
        "rgb srg: {n} regions, seeds cover {:.1} % of the pixels",
        100.0 * cover
    );
    for (name, queue) in [
        ("srg_rgb_f32_bucket", SrgQueue::Bucket),
        ("srg_rgb_f32_heap", SrgQueue::Heap),
    ] {
        let p = SrgParams {
            queue,
            ..Default::default()
        };
        g.bench_function(name, |b| {
            b.iter(|| black_box(seeded_region_growing(rgb.view(), seeds.view(), None, &p).unwrap()))
        });
    }
    g.finish();
    // the growing stage: the mask's large components are the cores, the
    // grey channel mean the feature (background above 160)
    let (h, w) = (480, 640);
    let scene = common::scene(h, w);
    let comp = label(instrument_mask(h, w).view(), Connectivity::Eight).unwrap();
    let cores = comp
        .labels
        .mapv(|l| if comp.area[l as usize] >= 1000 { l } else { 0 });
    let feat = Array2::from_shape_fn((h, w), |(y, x)| {
        ((scene[[y, x, 0]] as u32 + scene[[y, x, 1]] as u32 + scene[[y, x, 2]] as u32) / 3) as u8
    });
    let view = Array2::from_elem((h, w), true);
    let small = opponent_blocks(scene.view(), 2).unwrap();
    let stage = GrowStage {
        scale: 2,
        connectivity: Connectivity::Eight,
        queue: SrgQueue::Bucket,
        background_threshold: Some(160),
        fill_max: Some(3071),
    };
    let mut g = c.benchmark_group("instrument_640x480");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    g.bench_function("grow_stage", |b| {
        b.iter(|| {
            black_box(
                grow_candidates(Some(small.view()), feat.view(), cores.view(), view.view(), &stage).unwrap(),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench_grow);
criterion_main!(benches);
