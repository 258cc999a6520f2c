//! Criterion benchmarks of the filters: Lee's sigma filter on uint8 grey
//! (the scene's first channel, as the instrument pipeline's purity image)
//! and RGB images of the procedural scene (flat shapes on a gradient with ±4
//! noise) at 640×480, 720×576 and 1920×1080, σ = 8 (Δ = 16), for windows
//! w = 2, 6 (the paper's 13 × 13), 10, 20 and 40. Small windows run the
//! direct vectorised kernel, large ones the sliding histograms (their cost
//! per pixel does not grow with the window).
//!
//! Run: `cargo bench --bench filters`.

use std::hint::black_box;
use std::time::Duration;

use chromaseg::filter::{sigma_filter, SigmaParams};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use ndarray::s;

mod common;

fn bench_sigma(c: &mut Criterion) {
    let mut g = c.benchmark_group("sigma_filter");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for (w, h) in [(640, 480), (720, 576), (1920, 1080)] {
        let rgb = common::scene(h, w);
        let grey = rgb.slice(s![.., .., 0..1]).to_owned();
        g.throughput(Throughput::Elements((w * h) as u64));
        for hw in [2usize, 6, 10, 20, 40] {
            let p = SigmaParams {
                half_window: hw,
                ..SigmaParams::default()
            };
            for (name, img) in [("grey", &grey), ("rgb", &rgb)] {
                g.bench_with_input(
                    BenchmarkId::new(format!("{name}_u8_w{hw}"), format!("{w}x{h}")),
                    img,
                    |b, img| b.iter(|| black_box(sigma_filter(black_box(img.view()), &p).unwrap())),
                );
            }
        }
    }
    g.finish();
}

criterion_group!(benches, bench_sigma);
criterion_main!(benches);
