//! Criterion benchmarks of the fusion kernels on the procedural scene at
//! 640×480 and 1280×720: Gaussian blur (σ = √10, as the activity with
//! N = 5) on f32 grey and RGB, the spatial activity N = 5 on u8 and f32
//! grey, the median filter 3 × 3 and 5 × 5 on f32 grey, REDUCE / EXPAND on
//! f32 RGB, the Laplacian blend of two u8 RGB images (5 and 7 levels) and
//! of two f32 RGB images (7 levels), and `to_u8`.
//!
//! Run: `cargo bench --bench fusion`.

use std::hint::black_box;
use std::time::Duration;

use chromaseg::fusion::{
    activity_spatial, gaussian_blur, laplacian_blend, median_filter, pyr_down, pyr_up, to_u8, ActivityParams,
    BlurParams,
};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use ndarray::{Array2, Array3, Axis};

mod common;

fn bench_fusion(c: &mut Criterion) {
    let mut g = c.benchmark_group("fusion");
    g.sample_size(30)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for (w, h) in [(640, 480), (1280, 720)] {
        let size = format!("{w}x{h}");
        let rgb = common::scene(h, w);
        let grey: Array2<u8> = rgb.index_axis(Axis(2), 1).to_owned();
        let grey_f: Array2<f32> = grey.mapv(|v| v as f32 / 255.0);
        let rgb_f: Array3<f32> = rgb.mapv(|v| v as f32 / 255.0);
        // The second exposure: the scene brightened and clipped.
        let bright: Array3<u8> = rgb.mapv(|v| (v as u16 * 2).min(255) as u8);
        let mask: Array2<f32> = grey.mapv(|v| 1.0 - v as f32 / 255.0);
        g.throughput(Throughput::Elements((w * h) as u64));
        let bp = BlurParams {
            sigma: 10f64.sqrt(),
            truncate: 4.0,
        };
        g.bench_with_input(BenchmarkId::new("blur_f32_grey_s3.16", &size), &grey_f, |b, x| {
            b.iter(|| black_box(gaussian_blur(black_box(x.view()), &bp).unwrap()))
        });
        g.bench_with_input(BenchmarkId::new("blur_f32_rgb_s3.16", &size), &rgb_f, |b, x| {
            b.iter(|| black_box(gaussian_blur(black_box(x.view()), &bp).unwrap()))
        });
        let ap = ActivityParams::default();
        g.bench_with_input(BenchmarkId::new("activity_u8_n5", &size), &grey, |b, x| {
            b.iter(|| black_box(activity_spatial(black_box(x.view()), &ap).unwrap()))
        });
        let apf = ActivityParams { scale: 1.0, ..ap };
        g.bench_with_input(BenchmarkId::new("activity_f32_n5", &size), &grey_f, |b, x| {
            b.iter(|| black_box(activity_spatial(black_box(x.view()), &apf).unwrap()))
        });
        for k in [3usize, 5] {
            g.bench_with_input(
                BenchmarkId::new(format!("median_f32_{k}"), &size),
                &grey_f,
                |b, x| b.iter(|| black_box(median_filter(black_box(x.view()), k).unwrap())),
            );
        }
        g.bench_with_input(BenchmarkId::new("pyr_down_f32_rgb", &size), &rgb_f, |b, x| {
            b.iter(|| black_box(pyr_down(black_box(x.view())).unwrap()))
        });
        let half = pyr_down(rgb_f.view()).unwrap();
        g.bench_with_input(BenchmarkId::new("pyr_up_f32_rgb", &size), &half, |b, x| {
            b.iter(|| black_box(pyr_up(black_box(x.view()), h, w).unwrap()))
        });
        for levels in [5usize, 7] {
            g.bench_with_input(
                BenchmarkId::new(format!("blend_u8_rgb_l{levels}"), &size),
                &rgb,
                |b, x| {
                    b.iter(|| {
                        black_box(
                            laplacian_blend(black_box(x.view()), bright.view(), mask.view(), levels, None)
                                .unwrap(),
                        )
                    })
                },
            );
        }
        let bright_f: Array3<f32> = bright.mapv(|v| v as f32 / 255.0);
        g.bench_with_input(BenchmarkId::new("blend_f32_rgb_l7", &size), &rgb_f, |b, x| {
            b.iter(|| {
                black_box(
                    laplacian_blend(black_box(x.view()), bright_f.view(), mask.view(), 7, None).unwrap(),
                )
            })
        });
        let fused = laplacian_blend(rgb.view(), bright.view(), mask.view(), 5, None).unwrap();
        g.bench_with_input(BenchmarkId::new("to_u8_rgb", &size), &fused, |b, x| {
            b.iter(|| black_box(to_u8(black_box(x.view()))))
        });
    }
    g.finish();
}

criterion_group!(benches, bench_fusion);
criterion_main!(benches);
