//! Criterion benchmarks of the region kernels: SRM, the region adjacency
//! graph and the per-region histograms.
//!
//! Images are procedural "scenes" (no data files needed, the same pixels on
//! every machine): a smooth two-colour gradient, a dozen flat discs and
//! rectangles of distinct colours, and ±4 levels of LCG noise, which gives
//! SRM the mixture of flat areas, edges and texture of a real frame (on
//! uniform noise every pair would be a tie). The label image for the graph
//! and histogram benches is SRM's output on the same image (Q = 32).
//!
//! Run:
//! ```text
//! cargo bench --bench regions                  # everything (~1 min on 2 cores)
//! cargo bench --bench regions -- srm           # one group
//! RAYON_NUM_THREADS=1 cargo bench --bench regions
//! ```

use std::hint::black_box;
use std::time::Duration;

use chromaseg::region::{code_histograms, color_histograms, region_graph, srm, HistogramNorm, SrmParams};
use criterion::{criterion_group, criterion_main, BenchmarkGroup, BenchmarkId, Criterion, Throughput};
use ndarray::Axis;

mod common;
use common::scene;

const SIZES: [(usize, usize); 2] = [(640, 480), (1920, 1080)];

fn group<'a>(c: &'a mut Criterion, name: &str) -> BenchmarkGroup<'a, criterion::measurement::WallTime> {
    let mut g = c.benchmark_group(name);
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    g
}

fn bench_srm(c: &mut Criterion) {
    let mut g = group(c, "srm");
    for (w, h) in SIZES {
        let img = scene(h, w);
        let grey = img.index_axis(Axis(2), 1).insert_axis(Axis(2)).to_owned();
        let size = format!("{w}x{h}");
        g.throughput(Throughput::Elements((w * h) as u64));
        let p = SrmParams::default();
        g.bench_with_input(BenchmarkId::new("rgb_q32", &size), &img, |b, img| {
            b.iter(|| black_box(srm(black_box(img.view()), &p).unwrap()))
        });
        let fiji = SrmParams {
            q: 25.0,
            factor: 0.1,
            strict: true,
            log_delta: chromaseg::region::LogDelta::Reference,
            ..SrmParams::default()
        };
        g.bench_with_input(BenchmarkId::new("grey_fiji_q25", &size), &grey, |b, img| {
            b.iter(|| black_box(srm(black_box(img.view()), &fiji).unwrap()))
        });
    }
    g.finish();
}

fn bench_graph_and_histograms(c: &mut Criterion) {
    for (w, h) in SIZES {
        let img = scene(h, w);
        let seg = srm(img.view(), &SrmParams::default()).unwrap();
        let labels = seg.labels;
        let size = format!("{w}x{h}");
        eprintln!("regions bench {size}: {} SRM regions", seg.means.nrows());
        let codes = img.mapv(|v| v / 4);
        let mut g = group(c, "region_graph");
        g.throughput(Throughput::Elements((w * h) as u64));
        g.bench_function(BenchmarkId::new("labels_only", &size), |b| {
            b.iter(|| black_box(region_graph::<u8>(black_box(labels.view()), None, None).unwrap()))
        });
        g.bench_function(BenchmarkId::new("with_rgb_stats", &size), |b| {
            b.iter(|| black_box(region_graph(black_box(labels.view()), Some(img.view()), None).unwrap()))
        });
        g.finish();
        let mut g = group(c, "region_histograms");
        g.throughput(Throughput::Elements((w * h) as u64));
        g.bench_function(BenchmarkId::new("color_l16_sqrt", &size), |b| {
            let norm = HistogramNorm {
                normalize: true,
                sqrt: true,
            };
            b.iter(|| black_box(color_histograms(labels.view(), img.view(), 16, None, None, norm).unwrap()))
        });
        g.bench_function(BenchmarkId::new("codes_3x64", &size), |b| {
            let norm = HistogramNorm::default();
            b.iter(|| black_box(code_histograms(labels.view(), codes.view(), 64, None, None, norm).unwrap()))
        });
        g.finish();
    }
}

criterion_group!(benches, bench_srm, bench_graph_and_histograms);
criterion_main!(benches);
