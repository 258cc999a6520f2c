//! Bindings for `chromaseg::edge`.

use super::convert::{Image3, Mask};
use super::errors::to_py;
use super::runtime::run;
use crate::edge::{
    self as core, CannyParams, FitParams, HoughAngles, HoughVoting, LineFit, Loss, RefinedLine,
};
use crate::Error;
use ndarray::Array1;
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

type Py2<'py> = (Bound<'py, PyAny>, Bound<'py, PyAny>);

#[pyfunction]
#[pyo3(signature = (image, mask=None))]
fn di_zenzo<'py>(py: Python<'py>, image: Image3<'py>, mask: Mask<'py>) -> PyResult<Py2<'py>> {
    let m = mask.as_ref().map(|m| m.as_array());
    let dz = on_image!(py, image, |v| core::di_zenzo(v, m));
    Ok((
        dz.magnitude.into_pyarray(py).into_any(),
        dz.direction.into_pyarray(py).into_any(),
    ))
}

#[pyfunction]
#[pyo3(signature = (image, low, high, mask=None))]
fn color_canny<'py>(
    py: Python<'py>,
    image: Image3<'py>,
    low: f64,
    high: f64,
    mask: Mask<'py>,
) -> PyResult<Bound<'py, PyAny>> {
    let m = mask.as_ref().map(|m| m.as_array());
    let p = CannyParams { low, high };
    Ok(on_image!(py, image, |v| core::color_canny(v, m, &p), to_numpy))
}

fn angles(
    theta: PyReadonlyArray1<'_, f64>,
    cos: PyReadonlyArray1<'_, f64>,
    sin: PyReadonlyArray1<'_, f64>,
) -> crate::Result<HoughAngles> {
    HoughAngles::with_tables(
        theta.as_array().to_vec(),
        cos.as_array().to_vec(),
        sin.as_array().to_vec(),
    )
}

#[pyfunction]
#[pyo3(signature = (edges, theta, cos, sin, orientation=None, tolerance=0.0))]
#[allow(clippy::too_many_arguments)]
fn hough_line<'py>(
    py: Python<'py>,
    edges: PyReadonlyArray2<'py, bool>,
    theta: PyReadonlyArray1<'py, f64>,
    cos: PyReadonlyArray1<'py, f64>,
    sin: PyReadonlyArray1<'py, f64>,
    orientation: Option<PyReadonlyArray2<'py, f32>>,
    tolerance: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let a = angles(theta, cos, sin).map_err(|e| to_py(py, e))?;
    let e = edges.as_array();
    let o = orientation.as_ref().map(|o| (o.as_array(), tolerance));
    let acc = run(py, || core::hough_line(e, &a, o))?;
    Ok(acc.into_pyarray(py).into_any())
}

#[pyfunction]
#[pyo3(signature = (rows, cols, shape, theta, cos, sin, orientation=None, tolerance=0.0))]
#[allow(clippy::too_many_arguments)]
fn hough_line_points<'py>(
    py: Python<'py>,
    rows: PyReadonlyArray1<'py, i64>,
    cols: PyReadonlyArray1<'py, i64>,
    shape: (usize, usize),
    theta: PyReadonlyArray1<'py, f64>,
    cos: PyReadonlyArray1<'py, f64>,
    sin: PyReadonlyArray1<'py, f64>,
    orientation: Option<PyReadonlyArray1<'py, f32>>,
    tolerance: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let a = angles(theta, cos, sin).map_err(|e| to_py(py, e))?;
    let conv = |v: &PyReadonlyArray1<'py, i64>, name: &'static str| -> crate::Result<Vec<usize>> {
        v.as_array()
            .iter()
            .map(|&x| {
                usize::try_from(x)
                    .map_err(|_| Error::param(name, format!("coordinates must be >= 0, got {x}")))
            })
            .collect()
    };
    let r = conv(&rows, "rows").map_err(|e| to_py(py, e))?;
    let c = conv(&cols, "cols").map_err(|e| to_py(py, e))?;
    let o = orientation.as_ref().map(|o| o.as_array().to_vec());
    let acc = run(py, || {
        let voting = o.as_ref().map(|d| HoughVoting {
            orientation: d,
            tolerance,
        });
        core::hough_line_points(&r, &c, shape, &a, voting)
    })?;
    Ok(acc.into_pyarray(py).into_any())
}

#[pyfunction]
#[pyo3(signature = (hspace, min_distance, min_angle, threshold=None, num_peaks=None))]
fn hough_line_peaks<'py>(
    py: Python<'py>,
    hspace: PyReadonlyArray2<'py, u64>,
    min_distance: usize,
    min_angle: usize,
    threshold: Option<f64>,
    num_peaks: Option<usize>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let h = hspace.as_array();
    let p = run(py, || {
        core::hough_line_peaks(h, min_distance, min_angle, threshold, num_peaks)
    })?;
    let idx = |v: Vec<usize>| Array1::from(v.into_iter().map(|x| x as i64).collect::<Vec<_>>());
    Ok((
        Array1::from(p.values).into_pyarray(py).into_any(),
        idx(p.dist_idx).into_pyarray(py).into_any(),
        idx(p.angle_idx).into_pyarray(py).into_any(),
    ))
}

fn fit_params(loss: &str, scale: Option<f64>, max_iter: usize) -> crate::Result<FitParams> {
    let loss = match loss {
        "l2" => Loss::L2,
        "huber" => Loss::Huber,
        "tukey" => Loss::Tukey,
        other => {
            return Err(Error::param(
                "loss",
                format!("expected 'huber', 'tukey' or 'l2', got {other:?}"),
            ))
        }
    };
    Ok(FitParams {
        loss,
        scale,
        max_iter,
    })
}

fn fit_dict<'py>(py: Python<'py>, f: LineFit) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("point", f.point.to_vec())?;
    d.set_item("direction", f.direction.to_vec())?;
    d.set_item("rho", f.rho)?;
    d.set_item("theta", f.theta)?;
    d.set_item("weights", Array1::from(f.weights).into_pyarray(py))?;
    d.set_item("rms", f.rms)?;
    d.set_item("n_inliers", f.n_inliers)?;
    d.set_item("scale", f.scale)?;
    d.set_item("iterations", f.iterations)?;
    Ok(d)
}

#[pyfunction]
#[pyo3(signature = (points, weights, loss, scale, max_iter))]
fn fit_line<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
    weights: Option<PyReadonlyArray1<'py, f64>>,
    loss: &str,
    scale: Option<f64>,
    max_iter: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let p = fit_params(loss, scale, max_iter).map_err(|e| to_py(py, e))?;
    let pts = points.as_array();
    let w = weights.as_ref().map(|w| w.as_array());
    // Microseconds of work: run attached (a detach costs as much).
    let f = core::fit_line(pts, w, &p).map_err(|e| to_py(py, e))?;
    fit_dict(py, f)
}

#[pyfunction]
#[pyo3(signature = (points, rho, theta, epsilon, loss, scale, max_iter))]
#[allow(clippy::too_many_arguments)]
fn refine_line<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
    rho: f64,
    theta: f64,
    epsilon: f64,
    loss: &str,
    scale: Option<f64>,
    max_iter: usize,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    let p = fit_params(loss, scale, max_iter).map_err(|e| to_py(py, e))?;
    let pts = points.as_array();
    let r: Option<RefinedLine> = core::refine_line(pts, rho, theta, epsilon, &p).map_err(|e| to_py(py, e))?;
    match r {
        None => Ok(None),
        Some(r) => {
            let d = fit_dict(py, r.fit)?;
            d.set_item("start", r.start.to_vec())?;
            d.set_item("end", r.end.to_vec())?;
            d.set_item("segment_inliers", r.n_inliers)?;
            d.set_item("inliers", Array1::from(r.inliers).into_pyarray(py))?;
            Ok(Some(d))
        }
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(di_zenzo, m)?)?;
    m.add_function(wrap_pyfunction!(color_canny, m)?)?;
    m.add_function(wrap_pyfunction!(hough_line, m)?)?;
    m.add_function(wrap_pyfunction!(hough_line_points, m)?)?;
    m.add_function(wrap_pyfunction!(hough_line_peaks, m)?)?;
    m.add_function(wrap_pyfunction!(fit_line, m)?)?;
    m.add_function(wrap_pyfunction!(refine_line, m)?)?;
    Ok(())
}
