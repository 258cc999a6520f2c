//! Criterion benchmarks of the LBP-family code images on the procedural
//! RGB scene (flat shapes on a gradient with ±4 noise) at 926×926×3, the
//! sky pipeline's fisheye frame, and 640×480×3: LBP(8, 1) raw / u2 / riu2,
//! the square LBP, LBP(8, 1.5) and (16, 2) (the general `f64` path),
//! CS-LBP, OC-LBP, LTP, ILTP, LQP and 3D-LBP, replicate border.
//!
//! Run: `cargo bench --bench texture`.

use std::hint::black_box;
use std::time::Duration;

use chromaseg::texture::{
    cs_lbp, iltp, lbp, lbp3d, lqp, ltp, oc_lbp, CsLbpParams, IltpParams, Lbp3dParams, LbpMethod, LbpParams,
    LqpParams, LtpParams, OcLbpParams, Sampling,
};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

mod common;

fn bench_texture(c: &mut Criterion) {
    let mut g = c.benchmark_group("texture");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for (w, h) in [(926, 926), (640, 480)] {
        let img = common::scene(h, w);
        let v = img.view();
        let size = format!("{w}x{h}x3");
        g.throughput(Throughput::Elements((w * h) as u64));
        let lbps = [
            ("lbp_8_1", LbpParams::default()),
            (
                "lbp_8_1_u2",
                LbpParams {
                    method: LbpMethod::U2,
                    ..LbpParams::default()
                },
            ),
            (
                "lbp_8_1_riu2",
                LbpParams {
                    method: LbpMethod::Uniform,
                    ..LbpParams::default()
                },
            ),
            (
                "lbp_square",
                LbpParams {
                    sampling: Sampling::Square,
                    ..LbpParams::default()
                },
            ),
            (
                "lbp_8_1.5",
                LbpParams {
                    radius: 1.5,
                    ..LbpParams::default()
                },
            ),
            (
                "lbp_16_2",
                LbpParams {
                    points: 16,
                    radius: 2.0,
                    ..LbpParams::default()
                },
            ),
        ];
        for (name, p) in lbps {
            g.bench_with_input(BenchmarkId::new(name, &size), &p, |b, p| {
                b.iter(|| black_box(lbp(black_box(v), p).unwrap()))
            });
        }
        g.bench_function(BenchmarkId::new("cs_lbp_8_1", &size), |b| {
            b.iter(|| black_box(cs_lbp(black_box(v), &CsLbpParams::default()).unwrap()))
        });
        g.bench_function(BenchmarkId::new("oc_lbp_8_1", &size), |b| {
            b.iter(|| black_box(oc_lbp(black_box(v), &OcLbpParams::default()).unwrap()))
        });
        g.bench_function(BenchmarkId::new("ltp", &size), |b| {
            b.iter(|| black_box(ltp(black_box(v), &LtpParams::default()).unwrap()))
        });
        g.bench_function(BenchmarkId::new("iltp", &size), |b| {
            b.iter(|| black_box(iltp(black_box(v), &IltpParams::default()).unwrap()))
        });
        g.bench_function(BenchmarkId::new("lqp", &size), |b| {
            b.iter(|| black_box(lqp(black_box(v), &LqpParams::default()).unwrap()))
        });
        g.bench_function(BenchmarkId::new("lbp3d", &size), |b| {
            b.iter(|| black_box(lbp3d(black_box(v), &Lbp3dParams::default()).unwrap()))
        });
    }
    g.finish();
}

criterion_group!(benches, bench_texture);
criterion_main!(benches);
