//! Criterion benchmarks of the colour kernels.
//!
//! Every kernel runs at 640×480 and 1920×1080 on a deterministic
//! pseudo-random `u8` RGB image (a 64-bit LCG, so no `rand` dependency and
//! the same pixels on every machine). The `_into` forms write into
//! destinations allocated once outside the timing loop, so only the kernel
//! (including its input validation) is measured. Throughput is reported in
//! pixels, and the `copy` group (`Array3::<u8>::assign` of the same image
//! into a preallocated array, plus `clone` for reference) gives the memory
//! bandwidth baseline against which the kernels can be read as ratios.
//!
//! Uniform noise is a worst case for branchy kernels (purity's max = 0 test,
//! HSL's max-channel dispatch): real photographs predict better.
//!
//! Run:
//! ```text
//! cargo bench --bench color                      # everything (~3-4 min on 2 cores)
//! cargo bench --bench color -- purity            # one group (criterion filter)
//! cargo bench --bench color -- '1920x1080'       # one size
//! cargo bench --bench color -- --test            # each bench once (smoke test)
//! RAYON_NUM_THREADS=1 cargo bench --bench color  # single-threaded
//! ```

use std::hint::black_box;
use std::time::Duration;

use chromaseg::color::{
    exponential_transform_into, high_intensity_mask_into, invariant_into, luminance_into,
    purity_display_into, purity_into, saturation_into, ComprehensiveMethod, ExpTransformParams,
    IntensityMeasure, Invariant, InvariantParams,
};
use criterion::{
    criterion_group, criterion_main, BenchmarkGroup, BenchmarkId, Criterion, SamplingMode, Throughput,
};
use ndarray::{Array2, Array3};

/// (width, height) of the benchmarked images.
const SIZES: [(usize, usize); 2] = [(640, 480), (1920, 1080)];

/// A deterministic pseudo-random `(h, w, 3)` `u8` image: Knuth's MMIX LCG,
/// taking the top byte of the state (the low bits of an LCG are poor).
fn lcg_image(h: usize, w: usize, seed: u64) -> Array3<u8> {
    let mut state = seed;
    Array3::from_shape_simple_fn((h, w, 3), || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 56) as u8
    })
}

/// Benchmark label of a size, e.g. `640x480`.
fn label(w: usize, h: usize) -> String {
    format!("{w}x{h}")
}

/// The test images, one per size, with their labels.
fn images() -> Vec<(String, Array3<u8>)> {
    SIZES
        .iter()
        .map(|&(w, h)| (label(w, h), lcg_image(h, w, 0x5eed_c010_u64 ^ (w * h) as u64)))
        .collect()
}

/// A benchmark group with the suite's timing settings.
fn group<'a>(c: &'a mut Criterion, name: &str) -> BenchmarkGroup<'a, criterion::measurement::WallTime> {
    let mut g = c.benchmark_group(name);
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    g
}

fn pixels(img: &Array3<u8>) -> u64 {
    (img.dim().0 * img.dim().1) as u64
}

/// Baseline: a plain copy of the image (preallocated `assign`, and `clone`
/// which also allocates, as numpy's `img.copy()` does).
fn bench_copy(c: &mut Criterion) {
    let mut g = group(c, "copy");
    for (size, img) in images() {
        g.throughput(Throughput::Elements(pixels(&img)));
        let mut dst = Array3::<u8>::zeros(img.raw_dim());
        g.bench_with_input(BenchmarkId::new("assign", &size), &img, |b, img| {
            b.iter(|| {
                dst.assign(black_box(img));
                black_box(&mut dst);
            })
        });
        g.bench_with_input(BenchmarkId::new("clone", &size), &img, |b, img| {
            b.iter(|| black_box(black_box(img).clone()))
        });
    }
    g.finish();
}

/// The `(M, N)` float-plane kernels, `u8 -> f32`.
fn bench_planes(c: &mut Criterion) {
    type PlaneFn = fn(ndarray::ArrayView3<'_, u8>, ndarray::ArrayViewMut2<'_, f32>) -> chromaseg::Result<()>;
    let kernels: [(&str, PlaneFn); 3] = [
        ("purity", purity_into::<u8, f32>),
        ("saturation", saturation_into::<u8, f32>),
        ("luminance", luminance_into::<u8, f32>),
    ];
    let imgs = images();
    for (name, f) in kernels {
        let mut g = group(c, name);
        for (size, img) in &imgs {
            g.throughput(Throughput::Elements(pixels(img)));
            let mut dst = Array2::<f32>::zeros((img.dim().0, img.dim().1));
            g.bench_with_input(BenchmarkId::new("u8_f32", size), img, |b, img| {
                b.iter(|| {
                    f(black_box(img.view()), dst.view_mut()).unwrap();
                    black_box(&mut dst);
                })
            });
        }
        g.finish();
    }
}

fn bench_high_intensity_mask(c: &mut Criterion) {
    let mut g = group(c, "high_intensity_mask");
    let measures = [
        ("intensity", IntensityMeasure::Intensity),
        ("max", IntensityMeasure::Max),
        ("luminance", IntensityMeasure::Luminance),
    ];
    for (size, img) in images() {
        g.throughput(Throughput::Elements(pixels(&img)));
        let mut dst = Array2::<bool>::default((img.dim().0, img.dim().1));
        for (mname, measure) in measures {
            g.bench_with_input(BenchmarkId::new(mname, &size), &img, |b, img| {
                b.iter(|| {
                    high_intensity_mask_into(black_box(img.view()), 0.9, measure, dst.view_mut()).unwrap();
                    black_box(&mut dst);
                })
            });
        }
    }
    g.finish();
}

fn bench_purity_display(c: &mut Criterion) {
    let mut g = group(c, "purity_display");
    for (size, img) in images() {
        g.throughput(Throughput::Elements(pixels(&img)));
        let mut dst = Array3::<u8>::zeros(img.raw_dim());
        g.bench_with_input(BenchmarkId::new("u8_u8", &size), &img, |b, img| {
            b.iter(|| {
                purity_display_into(black_box(img.view()), dst.view_mut()).unwrap();
                black_box(&mut dst);
            })
        });
    }
    g.finish();
}

/// All 21 invariants with the default parameters (`u8 -> f32`), one group
/// each (`invariant/<name>`), plus the non-default variants whose code path
/// differs: local-window affine / A1A2A3 and log-domain comprehensive.
fn bench_invariants(c: &mut Criterion) {
    let imgs = images();
    let default = InvariantParams::default();
    let window = InvariantParams {
        window: Some(15),
        ..default
    };
    let log = InvariantParams {
        comprehensive: ComprehensiveMethod::Log,
        ..default
    };
    for inv in Invariant::ALL {
        let mut variants: Vec<(&str, InvariantParams)> = vec![("u8_f32", default)];
        match inv {
            Invariant::Affine | Invariant::A1A2A3 => variants.push(("u8_f32_window15", window)),
            Invariant::Comprehensive => variants.push(("u8_f32_log", log)),
            _ => {}
        }
        let mut g = group(c, &format!("invariant/{}", inv.name()));
        if inv == Invariant::Comprehensive {
            // ~15-200 ms per call: equal-sized samples instead of criterion's
            // linear ramp, which would need ~200 calls.
            g.sampling_mode(SamplingMode::Flat);
        }
        for (size, img) in &imgs {
            g.throughput(Throughput::Elements(pixels(img)));
            let mut dst = Array3::<f32>::zeros((img.dim().0, img.dim().1, inv.channels()));
            for (vname, params) in &variants {
                g.bench_with_input(BenchmarkId::new(*vname, size), img, |b, img| {
                    b.iter(|| {
                        invariant_into(black_box(img.view()), None, inv, params, dst.view_mut()).unwrap();
                        black_box(&mut dst);
                    })
                });
            }
        }
        g.finish();
    }
}

/// Exponential transform of an `f32 (M, N, 3)` image in `[0, 1]` (the LCG
/// image / 255) into `f32`, default output range `[0, 255]`.
fn bench_exponential_transform(c: &mut Criterion) {
    let mut g = group(c, "exponential_transform");
    let params = ExpTransformParams::default();
    for (size, img) in images() {
        let src = img.mapv(|v| f32::from(v) / 255.0);
        g.throughput(Throughput::Elements(pixels(&img)));
        let mut dst = Array3::<f32>::zeros(src.raw_dim());
        g.bench_with_input(BenchmarkId::new("f32_f32", &size), &src, |b, src| {
            b.iter(|| {
                exponential_transform_into(black_box(src.view()), None, &params, dst.view_mut()).unwrap();
                black_box(&mut dst);
            })
        });
    }
    g.finish();
}

criterion_group!(
    benches,
    bench_copy,
    bench_planes,
    bench_high_intensity_mask,
    bench_purity_display,
    bench_invariants,
    bench_exponential_transform
);
criterion_main!(benches);
