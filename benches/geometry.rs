//! Criterion benchmarks of the homography warp (bilinear, inverse mapping)
//! on the procedural scene at 640×480 RGB u8 (and float32): a rotation by
//! 10° about the centre with a mild perspective term, into a destination of
//! the same size, for both border rules, with and without the validity mask.
//! Compare with `cv2.warpPerspective(img, H, (640, 480), flags=INTER_LINEAR)`
//! timed from Python on the same image.
//!
//! Run: `cargo bench --bench geometry`.

use std::hint::black_box;
use std::time::Duration;

use chromaseg::geometry::{warp_homography, warp_homography_valid, WarpBorder};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

mod common;

/// Rotation by 10° about the image centre, with a small perspective term.
fn homography(h: usize, w: usize) -> [[f64; 3]; 3] {
    let (cx, cy) = (w as f64 / 2.0, h as f64 / 2.0);
    let (s, c) = 10f64.to_radians().sin_cos();
    let p = [1.0e-4, -0.5e-4];
    // T(c) · R · T(−c), then the perspective row.
    [
        [c, -s, cx - c * cx + s * cy],
        [s, c, cy - s * cx - c * cy],
        [p[0], p[1], 1.0 - p[0] * cx - p[1] * cy],
    ]
}

fn bench_warp(c: &mut Criterion) {
    let mut g = c.benchmark_group("warp_homography");
    g.sample_size(30)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    let (w, h) = (640, 480);
    let rgb = common::scene(h, w);
    let rgb_f32 = rgb.mapv(|v| v as f32 / 255.0);
    let m = homography(h, w);
    g.throughput(Throughput::Elements((w * h) as u64));
    for (bname, border) in [
        ("constant", WarpBorder::Constant),
        ("replicate", WarpBorder::Replicate),
    ] {
        g.bench_with_input(
            BenchmarkId::new(format!("rgb_u8_{bname}"), "640x480"),
            &rgb,
            |b, img| b.iter(|| black_box(warp_homography(black_box(img.view()), &m, h, w, border).unwrap())),
        );
    }
    g.bench_with_input(
        BenchmarkId::new("rgb_u8_constant_valid", "640x480"),
        &rgb,
        |b, img| {
            b.iter(|| {
                black_box(
                    warp_homography_valid(black_box(img.view()), &m, h, w, WarpBorder::Constant).unwrap(),
                )
            })
        },
    );
    g.bench_with_input(
        BenchmarkId::new("rgb_f32_constant", "640x480"),
        &rgb_f32,
        |b, img| {
            b.iter(|| {
                black_box(warp_homography(black_box(img.view()), &m, h, w, WarpBorder::Constant).unwrap())
            })
        },
    );
    g.finish();
}

criterion_group!(benches, bench_warp);
criterion_main!(benches);
