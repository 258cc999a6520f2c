//! Property tests of the region kernels on random images (proptest).

use chromaseg::region::{
    code_histograms, color_histograms, merge_labels, region_graph, srm, HistogramNorm, LogDelta, SrmParams,
    TieOrder,
};
use ndarray::{Array2, Array3};
use proptest::prelude::*;

/// A random `(h, w, c)` u8 image with few levels (many equal keys).
fn image() -> impl Strategy<Value = Array3<u8>> {
    (1usize..20, 1usize..20, 1usize..4).prop_flat_map(|(h, w, c)| {
        proptest::collection::vec(0u8..5, h * w * c).prop_map(move |v| {
            Array3::from_shape_vec((h, w, c), v.into_iter().map(|x| x * 50).collect()).unwrap()
        })
    })
}

fn params() -> impl Strategy<Value = SrmParams> {
    (
        0.5f64..400.0,
        any::<bool>(),
        any::<bool>(),
        any::<bool>(),
        0usize..6,
    )
        .prop_map(|(q, strict, paper, fiji, m)| SrmParams {
            q,
            strict,
            log_delta: if paper {
                LogDelta::Paper
            } else {
                LogDelta::Reference
            },
            tie_order: if fiji { TieOrder::Fiji } else { TieOrder::Nielsen },
            min_size: m,
            ..SrmParams::default()
        })
}

/// Number of 4-connected components of each label.
fn components(labels: &Array2<u32>) -> Vec<usize> {
    let (h, w) = labels.dim();
    let r = labels.iter().copied().max().unwrap_or(0) as usize + 1;
    let mut seen = Array2::<bool>::default((h, w));
    let mut count = vec![0usize; r];
    for y in 0..h {
        for x in 0..w {
            if seen[[y, x]] {
                continue;
            }
            let l = labels[[y, x]];
            count[l as usize] += 1;
            let mut stack = vec![(y, x)];
            seen[[y, x]] = true;
            while let Some((a, b)) = stack.pop() {
                let nb = [
                    (a.wrapping_sub(1), b),
                    (a + 1, b),
                    (a, b.wrapping_sub(1)),
                    (a, b + 1),
                ];
                for (p, q) in nb {
                    if p < h && q < w && !seen[[p, q]] && labels[[p, q]] == l {
                        seen[[p, q]] = true;
                        stack.push((p, q));
                    }
                }
            }
        }
    }
    count
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    /// SRM regions are 4-connected, numbered in raster order, and their
    /// means are the means of their pixels.
    #[test]
    fn srm_regions_connected_raster_ordered(img in image(), p in params()) {
        let seg = srm(img.view(), &p).unwrap();
        let r = seg.n_regions();
        prop_assert!(components(&seg.labels).iter().all(|&c| c == 1));
        let mut next = 0u32;
        for &l in seg.labels.iter() {
            prop_assert!(l <= next);
            if l == next {
                next += 1;
            }
        }
        prop_assert_eq!(next as usize, r);
        let (h, w, c) = img.dim();
        let mut sums = vec![0.0f64; r * c];
        let mut n = vec![0.0f64; r];
        for y in 0..h {
            for x in 0..w {
                let l = seg.labels[[y, x]] as usize;
                n[l] += 1.0;
                for k in 0..c {
                    sums[l * c + k] += img[[y, x, k]] as f64;
                }
            }
        }
        for l in 0..r {
            for k in 0..c {
                prop_assert!((seg.means[[l, k]] - sums[l * c + k] / n[l]).abs() < 1e-9);
            }
        }
    }

    /// Every pixel side is either on the image border (once) or between two
    /// regions (counted in both perimeters and in one edge).
    #[test]
    fn graph_lengths_balance(img in image(), p in params()) {
        let seg = srm(img.view(), &p).unwrap();
        let g = region_graph(seg.labels.view(), Some(img.view()), None).unwrap();
        let (h, w) = seg.labels.dim();
        let per: u64 = g.perimeter.iter().sum();
        let border: u64 = g.border_length.iter().sum();
        let edges: u64 = g.edge_length.iter().sum();
        prop_assert_eq!(border, 2 * (h + w) as u64);
        prop_assert_eq!(per, border + 2 * edges);
        prop_assert_eq!(g.area.iter().sum::<u64>(), (h * w) as u64);
        // Merging along every edge leaves one region per connected whole: one.
        let (merged, map) = merge_labels(seg.labels.view(), &g.edges, None).unwrap();
        prop_assert!(merged.iter().all(|&l| l == 0));
        prop_assert!(map.iter().all(|&l| l == 0));
    }

    /// Normalised histogram rows sum to 1, square-rooted rows have norm 1,
    /// and the counts are the region areas.
    #[test]
    fn histogram_rows_normalised(img in image(), p in params(), levels in 1usize..9) {
        let seg = srm(img.view(), &p).unwrap();
        let sq = HistogramNorm { normalize: true, sqrt: true };
        let h = color_histograms(seg.labels.view(), img.view(), levels, None, None, sq).unwrap();
        let g = region_graph::<u8>(seg.labels.view(), None, None).unwrap();
        prop_assert_eq!(&h.counts, &g.area);
        for row in h.hist.rows() {
            let s: f64 = row.iter().map(|&v| (v as f64) * (v as f64)).sum();
            prop_assert!((s - 1.0).abs() < 1e-5);
        }
        let codes = img.mapv(|v| v / 50);
        let c = code_histograms(seg.labels.view(), codes.view(), 5, None, None, HistogramNorm::default()).unwrap();
        for row in c.hist.rows() {
            prop_assert!((row.sum() as f64 - 1.0).abs() < 1e-5);
        }
    }
}
