//! Test images shared by the benches.

use ndarray::Array3;

/// A deterministic `(h, w, 3)` uint8 scene, the same on every machine (a
/// 64-bit LCG, no `rand`): a smooth two-colour gradient, a dozen flat discs
/// and rectangles of distinct colours, and ±4 levels of noise — flat areas,
/// edges and texture, as in a real frame.
pub fn scene(h: usize, w: usize) -> Array3<u8> {
    let mut state = 0x5eed_5eed_u64 ^ (h * w) as u64;
    let mut next = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 33) as u32
    };
    let shapes: Vec<(f64, f64, f64, [f64; 3], bool)> = (0..12)
        .map(|_| {
            let cy = (next() % 1000) as f64 / 1000.0 * h as f64;
            let cx = (next() % 1000) as f64 / 1000.0 * w as f64;
            let r = (0.05 + (next() % 1000) as f64 / 1000.0 * 0.15) * h as f64;
            let col = [
                (next() % 256) as f64,
                (next() % 256) as f64,
                (next() % 256) as f64,
            ];
            (cy, cx, r, col, next() % 2 == 0)
        })
        .collect();
    let mut img = Array3::<u8>::zeros((h, w, 3));
    for y in 0..h {
        for x in 0..w {
            let (fy, fx) = (y as f64 / h as f64, x as f64 / w as f64);
            let mut col = [40.0 + 150.0 * fy, 90.0 + 60.0 * fx, 200.0 - 120.0 * fy];
            for &(cy, cx, r, c, disc) in &shapes {
                let (dy, dx) = (y as f64 - cy, x as f64 - cx);
                let inside = if disc {
                    dy * dy + dx * dx < r * r
                } else {
                    dy.abs() < r && dx.abs() < 1.5 * r
                };
                if inside {
                    col = c;
                }
            }
            for k in 0..3 {
                let noise = (next() % 9) as f64 - 4.0;
                img[[y, x, k]] = (col[k] + noise).clamp(0.0, 255.0) as u8;
            }
        }
    }
    img
}
