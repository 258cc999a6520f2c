//! Bindings for the instrument pipeline's native stages
//! (`chromaseg::instrument`); internal entry points of
//! `chromaseg.instrument`, which validates the frame once before calling.

use super::convert::Image3;
use super::errors::to_py;
use super::runtime::run;
use crate::instrument::{self as core, GrowStage};
use crate::region::{Connectivity, SrgQueue};
use crate::Error;
use ndarray::ArrayView3;
use numpy::{IntoPyArray, PyReadonlyArray2};
use pyo3::prelude::*;

fn stage(
    scale: usize,
    connectivity: u32,
    queue: &str,
    background_threshold: Option<u8>,
    fill_max: Option<u64>,
) -> crate::Result<GrowStage> {
    Ok(GrowStage {
        scale,
        connectivity: match connectivity {
            4 => Connectivity::Four,
            8 => Connectivity::Eight,
            other => {
                return Err(Error::param(
                    "connectivity",
                    format!("expected 4 or 8, got {other}"),
                ))
            }
        },
        queue: match queue {
            "heap" => SrgQueue::Heap,
            "bucket" => SrgQueue::Bucket,
            other => {
                return Err(Error::param(
                    "queue",
                    format!("expected 'heap' or 'bucket', got {other:?}"),
                ))
            }
        },
        background_threshold,
        fill_max,
    })
}

/// `instrument_grow(small, feature, cores, view, scale, connectivity, queue,
/// background_threshold, fill_max)`: the growing stage
/// (`chromaseg::instrument::grow_candidates`); `small` None: hole filling only.
#[pyfunction]
#[pyo3(signature = (small, feature, cores, view, scale, connectivity, queue, background_threshold, fill_max))]
#[allow(clippy::too_many_arguments)]
fn instrument_grow<'py>(
    py: Python<'py>,
    small: Option<Image3<'py>>,
    feature: PyReadonlyArray2<'py, u8>,
    cores: PyReadonlyArray2<'py, u32>,
    view: PyReadonlyArray2<'py, bool>,
    scale: usize,
    connectivity: u32,
    queue: &str,
    background_threshold: Option<u8>,
    fill_max: Option<u64>,
) -> PyResult<Bound<'py, PyAny>> {
    let p = stage(scale, connectivity, queue, background_threshold, fill_max).map_err(|e| to_py(py, e))?;
    let f = feature.as_array();
    let c = cores.as_array();
    let v = view.as_array();
    let out = match small {
        Some(img) => on_image!(py, img, |s| core::grow_candidates(Some(s), f, c, v, &p)),
        None => run(py, || {
            core::grow_candidates(None::<ArrayView3<'_, u8>>, f, c, v, &p)
        })?,
    };
    Ok(out.into_pyarray(py).into_any())
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(instrument_grow, m)?)?;
    Ok(())
}
