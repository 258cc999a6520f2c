//! Criterion benchmarks of the texture code images LDP, LPQ and SDH on the
//! procedural RGB scene (flat shapes on a gradient with ±4 noise) at
//! 926×926 (the sky pipeline's fisheye frame) and 640×480: LDP (four
//! directions), LPQ (3×3 window, with and without whitening) and SDH (the
//! four distance-1 displacements, 32 levels).
//!
//! Run: `cargo bench --bench texture_ext`.

use std::hint::black_box;
use std::time::Duration;

use chromaseg::texture::{ldp, lpq, lpq_covariance, sdh, FreqEstimation, LdpParams, LpqParams, SdhParams};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

mod common;

/// A fixed orthonormal stand-in for the whitening matrix (the cost does not
/// depend on its values): the eigenvectors are computed in Python, so use
/// a normalised covariance row mix instead.
fn whitening() -> [[f64; 8]; 8] {
    let d = lpq_covariance(3, 0.9, FreqEstimation::Uniform).unwrap();
    let mut v = [[0.0; 8]; 8];
    for j in 0..8 {
        let n: f64 = (0..8).map(|i| d[i][j] * d[i][j]).sum::<f64>().sqrt();
        for i in 0..8 {
            v[i][j] = d[i][j] / n;
        }
    }
    v
}

fn bench_texture(c: &mut Criterion) {
    let mut g = c.benchmark_group("texture_ext");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for (w, h) in [(926, 926), (640, 480)] {
        let rgb = common::scene(h, w);
        let size = format!("{w}x{h}x3");
        g.throughput(Throughput::Elements((w * h) as u64));
        g.bench_with_input(BenchmarkId::new("ldp", &size), &rgb, |b, img| {
            b.iter(|| black_box(ldp(black_box(img.view()), &LdpParams::default()).unwrap()))
        });
        let plain = LpqParams::default();
        g.bench_with_input(BenchmarkId::new("lpq_plain", &size), &rgb, |b, img| {
            b.iter(|| black_box(lpq(black_box(img.view()), &plain).unwrap()))
        });
        let white = LpqParams {
            whitening: Some(whitening()),
            ..LpqParams::default()
        };
        g.bench_with_input(BenchmarkId::new("lpq_whitened", &size), &rgb, |b, img| {
            b.iter(|| black_box(lpq(black_box(img.view()), &white).unwrap()))
        });
        let p = SdhParams::default();
        g.bench_with_input(BenchmarkId::new("sdh_g32", &size), &rgb, |b, img| {
            b.iter(|| black_box(sdh(black_box(img.view()), &p).unwrap()))
        });
    }
    g.finish();
}

criterion_group!(benches, bench_texture);
criterion_main!(benches);
