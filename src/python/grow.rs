//! Bindings for connected components, minor-region removal and seeded
//! region growing (`chromaseg::region`).

use super::convert::{Image3, Mask};
use super::errors::to_py;
use super::runtime::run;
use crate::region::{self as core, Connectivity, SrgParams, SrgQueue, Ties};
use crate::Error;
use ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyReadonlyArray2};
use pyo3::prelude::*;

fn connectivity(c: u32) -> crate::Result<Connectivity> {
    match c {
        4 => Ok(Connectivity::Four),
        8 => Ok(Connectivity::Eight),
        other => Err(Error::param(
            "connectivity",
            format!("expected 4 or 8, got {other}"),
        )),
    }
}

type LabelOut<'py> = (Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>);

#[pyfunction]
fn label_components<'py>(
    py: Python<'py>,
    mask: PyReadonlyArray2<'py, bool>,
    connectivity: u32,
) -> PyResult<LabelOut<'py>> {
    let conn = self::connectivity(connectivity).map_err(|e| to_py(py, e))?;
    let m = mask.as_array();
    let c = run(py, || core::label(m, conn))?;
    let bbox =
        Array2::from_shape_vec((c.n + 1, 4), c.bbox.into_iter().flatten().collect()).expect("(n + 1) × 4");
    Ok((
        c.labels.into_pyarray(py).into_any(),
        Array1::from(c.area).into_pyarray(py).into_any(),
        bbox.into_pyarray(py).into_any(),
    ))
}

/// `remove_small_components(mask, max_size, connectivity, holes)`: small
/// objects (`holes=False`) or small holes (`holes=True`) removed.
#[pyfunction]
fn remove_small_components<'py>(
    py: Python<'py>,
    mask: PyReadonlyArray2<'py, bool>,
    max_size: u64,
    connectivity: u32,
    holes: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let conn = self::connectivity(connectivity).map_err(|e| to_py(py, e))?;
    let m = mask.as_array();
    let out = run(py, || {
        if holes {
            core::remove_small_holes(m, conn, max_size)
        } else {
            core::remove_small_objects(m, conn, max_size)
        }
    })?;
    Ok(out.into_pyarray(py).into_any())
}

#[pyfunction]
#[pyo3(signature = (image, seeds, mask, connectivity, ties, queue, bucket_step))]
#[allow(clippy::too_many_arguments)]
fn seeded_region_growing<'py>(
    py: Python<'py>,
    image: Image3<'py>,
    seeds: PyReadonlyArray2<'py, u32>,
    mask: Mask<'py>,
    connectivity: u32,
    ties: &str,
    queue: &str,
    bucket_step: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let parse = || -> crate::Result<SrgParams> {
        Ok(SrgParams {
            connectivity: self::connectivity(connectivity)?,
            ties: match ties {
                "nearest" => Ties::Nearest,
                "boundary" => Ties::Boundary,
                other => {
                    return Err(Error::param(
                        "ties",
                        format!("expected 'nearest' or 'boundary', got {other:?}"),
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
            bucket_step,
        })
    };
    let p = parse().map_err(|e| to_py(py, e))?;
    let s = seeds.as_array();
    let m = mask.as_ref().map(|m| m.as_array());
    let out = on_image!(py, image, |v| core::seeded_region_growing(v, s, m, &p));
    Ok(out.into_pyarray(py).into_any())
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(label_components, m)?)?;
    m.add_function(wrap_pyfunction!(remove_small_components, m)?)?;
    m.add_function(wrap_pyfunction!(seeded_region_growing, m)?)?;
    m.add("SRG_BOUNDARY", core::SRG_BOUNDARY)?;
    Ok(())
}
