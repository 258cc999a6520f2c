//! Criterion benchmarks of the filters: Lee's sigma filter on a uint8 RGB
//! scene (the same procedural image as the region benches: flat shapes on a
//! gradient with ±4 noise) at 640×480 and 1920×1080, for the paper's
//! 13 × 13 window and larger ones (the cost per pixel is bounded whatever
//! the window for 8-bit input).
//!
//! Run: `cargo bench --bench filters`.

use std::hint::black_box;
use std::time::Duration;

use chromaseg::filter::{sigma_filter, SigmaParams};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

mod common;

fn bench_sigma(c: &mut Criterion) {
    let mut g = c.benchmark_group("sigma_filter");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for (w, h) in [(640, 480), (1920, 1080)] {
        let img = common::scene(h, w);
        g.throughput(Throughput::Elements((w * h) as u64));
        for hw in [6usize, 20, 40] {
            let p = SigmaParams {
                half_window: hw,
                ..SigmaParams::default()
            };
            g.bench_with_input(
                BenchmarkId::new(format!("rgb_u8_w{hw}"), format!("{w}x{h}")),
                &img,
                |b, img| b.iter(|| black_box(sigma_filter(black_box(img.view()), &p).unwrap())),
            );
        }
    }
    g.finish();
}

criterion_group!(benches, bench_sigma);
criterion_main!(benches);
