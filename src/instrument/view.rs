//! The field of view of the instrument pipeline.

use crate::error::{Error, Result};
use crate::filter::{binary_dilation, Footprint, MorphParams};
use crate::region::{label, Connectivity};
use ndarray::{s, Array2, ArrayView2};

/// The pipeline's view of an `(h, w)` frame:
///
/// 1. with `dark`, everything but the dark surround: the union of the
///    4-connected dark components that touch the image border (a circular
///    optic's black corners, letterbox bars); without it, the whole frame;
/// 2. eroded by `m = min(margin, (min(h, w) − 1) / 2)` px with the image
///    border included: the outer `m` rows and columns are removed and,
///    when the view is not the whole frame, every pixel within `m`
///    (square) of its outside.
///
/// # Errors
/// [`Error::Shape`] for a `dark` mask of another size, [`Error::Empty`] for
/// an empty frame.
pub fn field_of_view(
    dark: Option<ArrayView2<'_, bool>>,
    shape: (usize, usize),
    margin: usize,
) -> Result<Array2<bool>> {
    let (h, w) = shape;
    if h == 0 || w == 0 {
        return Err(Error::Empty {
            what: "frame",
            shape: format!("({h}, {w})"),
        });
    }
    let mut view = match dark {
        None => Array2::from_elem((h, w), true),
        Some(d) => {
            if d.dim() != shape {
                return Err(Error::Shape {
                    what: "dark",
                    expected: format!("{shape:?}"),
                    got: format!("{:?}", d.dim()),
                });
            }
            let comp = label(d, Connectivity::Four)?;
            let lab = &comp.labels;
            let mut surround = vec![false; comp.n + 1];
            for c in 0..w {
                surround[lab[[0, c]] as usize] = true;
                surround[lab[[h - 1, c]] as usize] = true;
            }
            for r in 0..h {
                surround[lab[[r, 0]] as usize] = true;
                surround[lab[[r, w - 1]] as usize] = true;
            }
            surround[0] = false;
            lab.mapv(|l| !surround[l as usize])
        }
    };
    let m = margin.min((h.min(w) - 1) / 2);
    if m == 0 {
        return Ok(view);
    }
    let whole = view.iter().all(|&v| v);
    let near = if whole {
        None
    } else {
        let out = view.mapv(|v| !v);
        Some(binary_dilation(
            out.view(),
            &MorphParams {
                radius: m,
                shape: Footprint::Square,
                iterations: 1,
            },
        )?)
    };
    view.slice_mut(s![..m, ..]).fill(false);
    view.slice_mut(s![h - m.., ..]).fill(false);
    view.slice_mut(s![.., ..m]).fill(false);
    view.slice_mut(s![.., w - m..]).fill(false);
    if let Some(near) = near {
        view.zip_mut_with(&near, |v, &d| *v &= !d);
    }
    Ok(view)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_surround_touching_the_border_is_outside() {
        let mut d = Array2::from_elem((6, 7), false);
        d.column_mut(0).fill(true);
        d[[3, 3]] = true; // dark inside the view stays in it
        let v = field_of_view(Some(d.view()), (6, 7), 0).unwrap();
        assert!(v.column(0).iter().all(|&x| !x));
        assert!(v[[3, 3]] && v[[0, 1]]);
        let v = field_of_view(Some(d.view()), (6, 7), 1).unwrap();
        // the outer ring and the column next to the surround are removed
        assert!(!v[[2, 1]] && !v[[0, 3]] && v[[2, 2]]);
    }
}
