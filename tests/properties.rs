//! Property tests of the colour kernels on random images (proptest).

use chromaseg::color::{
    exponential_transform, invariant, purity, saturation, ExpTransformParams, Invariant, InvariantParams,
};
use ndarray::{Array2, Array3};
use proptest::prelude::*;

/// A random `(h, w, 3)` u8 image.
fn image() -> impl Strategy<Value = Array3<u8>> {
    (1usize..24, 1usize..24).prop_flat_map(|(h, w)| {
        proptest::collection::vec(any::<u8>(), h * w * 3)
            .prop_map(move |v| Array3::from_shape_vec((h, w, 3), v).unwrap())
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// S' ≥ S everywhere, both in [0, 1].
    #[test]
    fn purity_dominates_saturation(img in image()) {
        let p: Array2<f64> = purity(img.view()).unwrap();
        let s: Array2<f64> = saturation(img.view()).unwrap();
        for (p, s) in p.iter().zip(s.iter()) {
            prop_assert!((0.0..=1.0).contains(p) && (0.0..=1.0).contains(s));
            prop_assert!(p + 1e-12 >= *s);
        }
    }

    /// Purity is invariant to scaling the intensity by an integer factor.
    #[test]
    fn purity_scale_invariant(img in image(), k in 1u8..4) {
        let small = img.mapv(|v| v / 4);
        let big = small.mapv(|v| v * k);
        let a: Array2<f64> = purity(small.view()).unwrap();
        let b: Array2<f64> = purity(big.view()).unwrap();
        for (a, b) in a.iter().zip(b.iter()) {
            prop_assert!((a - b).abs() < 1e-12);
        }
    }

    /// Every invariant is finite, has its channel count, and does not
    /// depend on the number of threads (bit for bit).
    #[test]
    fn invariants_finite_and_thread_independent(img in image()) {
        let p = InvariantParams::default();
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let three = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
        for inv in Invariant::ALL {
            let a: Array3<f32> = one.install(|| invariant(img.view(), None, inv, &p)).unwrap();
            let b: Array3<f32> = three.install(|| invariant(img.view(), None, inv, &p)).unwrap();
            prop_assert_eq!(a.dim().2, inv.channels());
            prop_assert!(a.iter().all(|v| v.is_finite()), "{}", inv.name());
            prop_assert!(a.iter().zip(b.iter()).all(|(x, y)| x.to_bits() == y.to_bits()), "{}", inv.name());
        }
    }

    /// The exponential transform is monotone and hits both ends of its range.
    #[test]
    fn exponential_transform_monotone(v in proptest::collection::vec(-1e3f64..1e3, 2..64)) {
        let n = v.len();
        let img = Array3::from_shape_vec((1, n, 1), v.clone()).unwrap();
        let out: Array3<f64> = exponential_transform(img.view(), None, &ExpTransformParams::default()).unwrap();
        let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
        for i in 0..n {
            for j in 0..n {
                if v[i] < v[j] {
                    prop_assert!(out[[0, i, 0]] <= out[[0, j, 0]]);
                }
            }
            if v[i] == lo { prop_assert_eq!(out[[0, i, 0]], 0.0); }
            if v[i] == hi && hi > lo { prop_assert!((out[[0, i, 0]] - 255.0).abs() < 1e-9); }
        }
    }
}
