//! Criterion benchmarks of the edge kernels at 640×480 on the procedural
//! uint8 RGB scene of `benches/common`: the Di Zenzo gradient over the full
//! frame and over a band of about 20 % of it, colour Canny, the Hough
//! transform of 5 000 edge points (180 angles, plain and oriented), peak
//! picking, a robust line fit of 2 000 points, and the instrument
//! pipeline's line stage of one candidate (Hough, greedy peaks, refits cut
//! to their longest run, pair tests) on the two limbs of a slanted bar.
//!
//! Run: `cargo bench --bench edges`.

use std::hint::black_box;
use std::time::Duration;

use chromaseg::edge::{
    color_canny, di_zenzo, fit_line, hough_line_peaks, hough_line_points, CannyParams, FitParams,
    HoughAngles, HoughVoting, Loss,
};
use chromaseg::instrument::{line_candidates, PairParams};
use criterion::{criterion_group, criterion_main, Criterion};
use ndarray::{Array2, ArrayView2};

mod common;

/// A band of about 20 % of the frame on both sides of a slanted bar (the
/// instrument's neighbourhood).
fn band(h: usize, w: usize) -> Array2<bool> {
    let (c, s) = (0.3f64.cos(), 0.3f64.sin());
    let half = 0.2 * (h * w) as f64 / (2.0 * 560.0);
    Array2::from_shape_fn((h, w), |(r, x)| {
        let d = ((x as f64 - w as f64 / 2.0) * c + (r as f64 - h as f64 / 2.0) * s).abs();
        d > 40.0 && d < 40.0 + half
    })
}

/// 5 000 deterministic points, as (rows, cols) (a 64-bit LCG).
fn points(h: usize, w: usize, n: usize) -> (Vec<usize>, Vec<usize>) {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 33) as usize
    };
    (0..n).map(|_| (next() % h, next() % w)).unzip()
}

fn bench_edges(c: &mut Criterion) {
    let (h, w) = (480, 640);
    let img = common::scene(h, w);
    let mask = band(h, w);
    let mut g = c.benchmark_group("edges");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    g.bench_function("di_zenzo/rgb_u8/640x480", |b| {
        b.iter(|| black_box(di_zenzo(black_box(img.view()), None).unwrap()))
    });
    g.bench_function("di_zenzo/rgb_u8_band20/640x480", |b| {
        b.iter(|| black_box(di_zenzo(black_box(img.view()), Some(mask.view())).unwrap()))
    });
    let p = CannyParams {
        low: 60.0,
        high: 150.0,
    };
    g.bench_function("color_canny/rgb_u8/640x480", |b| {
        b.iter(|| black_box(color_canny(black_box(img.view()), None, &p).unwrap()))
    });
    let (rows, cols) = points(h, w, 5000);
    let ang = HoughAngles::skimage_default();
    g.bench_function("hough_line_points/5000px_180/640x480", |b| {
        b.iter(|| black_box(hough_line_points(&rows, &cols, (h, w), &ang, None).unwrap()))
    });
    let dirs: Vec<f32> = (0..rows.len()).map(|i| (i as f32 * 0.618).sin() * 1.5).collect();
    g.bench_function("hough_line_points/5000px_180_oriented10/640x480", |b| {
        b.iter(|| {
            let v = HoughVoting {
                orientation: &dirs,
                tolerance: std::f64::consts::PI / 18.0,
            };
            black_box(hough_line_points(&rows, &cols, (h, w), &ang, Some(v)).unwrap())
        })
    });
    let acc = hough_line_points(&rows, &cols, (h, w), &ang, None).unwrap();
    let view: ArrayView2<'_, u64> = acc.view();
    g.bench_function("hough_line_peaks/5000px_180/640x480", |b| {
        b.iter(|| black_box(hough_line_peaks(view, 9, 10, None, None).unwrap()))
    });
    let pts = Array2::from_shape_fn((2000, 2), |(i, k)| {
        let t = i as f64 * 0.1;
        let noise = ((i * 7919) % 1000) as f64 / 1000.0 - 0.5;
        let out = if i % 10 == 0 { 25.0 } else { 0.0 };
        if k == 0 {
            t
        } else {
            5.0 + 0.3 * t + noise + out
        }
    });
    for (name, loss) in [
        ("l2", Loss::L2),
        ("huber_mad", Loss::Huber),
        ("tukey_mad", Loss::Tukey),
    ] {
        let fp = FitParams {
            loss,
            ..FitParams::default()
        };
        g.bench_function(format!("fit_line/{name}/2000pts"), |b| {
            b.iter(|| black_box(fit_line(black_box(pts.view()), None, &fp).unwrap()))
        });
    }
    // the two limbs (rows 200 + 0.3 col and 240 + 0.3 col, columns 20..560)
    // of a bar and the bar as the region
    let mut limbs = Vec::new();
    for a in [200.0, 240.0] {
        for x in 20..560 {
            limbs.extend([(a + 0.3 * x as f64).round(), x as f64]);
        }
    }
    let limbs = Array2::from_shape_vec((limbs.len() / 2, 2), limbs).expect("(K, 2)");
    let region = Array2::from_shape_fn((h, w), |(r, x)| {
        let (r, x) = (r as f64, x as f64);
        r >= 200.0 + 0.3 * x && r <= 240.0 + 0.3 * x && (20.0..560.0).contains(&x)
    });
    let pp = PairParams {
        num_peaks: 8,
        epsilon: 1.5,
        max_pair_angle: 15.0,
        min_pair_width: 6.0,
        peak_threshold: 0.25,
        max_gap: 10.0,
        min_inliers: 20,
        min_fill: 0.7,
        max_outside_fill: 0.5,
    };
    let angles = HoughAngles::skimage_default();
    g.bench_function("instrument_line_stage/1080pts", |b| {
        b.iter(|| {
            black_box(line_candidates(limbs.view(), (h, w), &angles, None, Some(region.view()), &pp).unwrap())
        })
    });
    g.finish();
}

criterion_group!(benches, bench_edges);
criterion_main!(benches);
