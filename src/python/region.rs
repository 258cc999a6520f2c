//! Bindings for `chromaseg::region`.

use super::convert::{Image3, Mask};
use super::errors::to_py;
use super::runtime::run;
use crate::region::{
    self as core, HistogramNorm, LogDelta, MergeCriterion, RegionGraph, SmallRegions, SrmParams, TieOrder,
};
use crate::Error;
use ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// An integer code image.
#[derive(FromPyObject)]
enum Codes<'py> {
    U8(PyReadonlyArray3<'py, u8>),
    U16(PyReadonlyArray3<'py, u16>),
    U32(PyReadonlyArray3<'py, u32>),
}

fn choice<T: Copy>(name: &'static str, got: &str, options: &[(&str, T)]) -> crate::Result<T> {
    options
        .iter()
        .find(|(k, _)| *k == got)
        .map(|(_, v)| *v)
        .ok_or_else(|| {
            let names: Vec<String> = options.iter().map(|(k, _)| format!("'{k}'")).collect();
            Error::param(name, format!("expected one of {}, got {got:?}", names.join(", ")))
        })
}

#[pyfunction]
#[pyo3(signature = (image, q, levels, log_delta, factor, strict, tie_order, min_size, small_regions))]
#[allow(clippy::too_many_arguments)]
fn srm<'py>(
    py: Python<'py>,
    image: Image3<'py>,
    q: f64,
    levels: u32,
    log_delta: &str,
    factor: f64,
    strict: bool,
    tie_order: &str,
    min_size: usize,
    small_regions: &str,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let parse = || -> crate::Result<SrmParams> {
        Ok(SrmParams {
            q,
            levels,
            log_delta: choice(
                "log_delta",
                log_delta,
                &[("paper", LogDelta::Paper), ("reference", LogDelta::Reference)],
            )?,
            factor,
            strict,
            tie_order: choice(
                "tie_order",
                tie_order,
                &[("fiji", TieOrder::Fiji), ("nielsen", TieOrder::Nielsen)],
            )?,
            min_size,
            small_regions: choice(
                "small_regions",
                small_regions,
                &[
                    ("nielsen", SmallRegions::Nielsen),
                    ("sorted", SmallRegions::Sorted),
                ],
            )?,
        })
    };
    let params = parse().map_err(|e| to_py(py, e))?;
    let seg = on_image!(py, image, |v| core::srm(v, &params));
    Ok((
        seg.labels.into_pyarray(py).into_any(),
        seg.means.into_pyarray(py).into_any(),
    ))
}

#[pyfunction]
fn quantize<'py>(
    py: Python<'py>,
    image: Image3<'py>,
    low: f64,
    high: f64,
    levels: u32,
) -> PyResult<Bound<'py, PyAny>> {
    let out = on_image!(py, image, |v| core::quantize(v, low, high, levels));
    Ok(out.into_pyarray(py).into_any())
}

fn graph_dict<'py>(py: Python<'py>, g: RegionGraph) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let r = g.n_regions;
    let e = g.edges.len();
    let bbox = Array2::from_shape_vec((r, 4), g.bbox.into_iter().flatten().collect()).expect("r × 4");
    let centroid = Array2::from_shape_vec((r, 2), g.centroid.into_iter().flatten().collect()).expect("r × 2");
    let edges = Array2::from_shape_vec((e, 2), g.edges.into_iter().flatten().collect()).expect("e × 2");
    d.set_item("area", Array1::from(g.area).into_pyarray(py))?;
    d.set_item("bbox", bbox.into_pyarray(py))?;
    d.set_item("centroid", centroid.into_pyarray(py))?;
    d.set_item("perimeter", Array1::from(g.perimeter).into_pyarray(py))?;
    d.set_item("border_length", Array1::from(g.border_length).into_pyarray(py))?;
    d.set_item("mean", g.mean.into_pyarray(py))?;
    d.set_item("var", g.var.into_pyarray(py))?;
    d.set_item("edges", edges.into_pyarray(py))?;
    d.set_item("edge_length", Array1::from(g.edge_length).into_pyarray(py))?;
    Ok(d)
}

#[pyfunction]
#[pyo3(signature = (labels, image=None, n_regions=None))]
fn region_graph<'py>(
    py: Python<'py>,
    labels: PyReadonlyArray2<'py, u32>,
    image: Option<Image3<'py>>,
    n_regions: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let l = labels.as_array();
    let g = match image {
        None => run(py, || core::region_graph::<u8>(l, None, n_regions))?,
        Some(image) => on_image!(py, image, |v| core::region_graph(l, Some(v), n_regions)),
    };
    graph_dict(py, g)
}

fn pairs_of(a: &ndarray::ArrayView2<'_, u32>) -> Vec<[u32; 2]> {
    a.rows().into_iter().map(|r| [r[0], r[1]]).collect()
}

#[pyfunction]
#[pyo3(signature = (labels, pairs, n_regions=None))]
fn merge_labels<'py>(
    py: Python<'py>,
    labels: PyReadonlyArray2<'py, u32>,
    pairs: PyReadonlyArray2<'py, u32>,
    n_regions: Option<usize>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let l = labels.as_array();
    let p = pairs_of(&pairs.as_array());
    let (new, map) = run(py, || core::merge_labels(l, &p, n_regions))?;
    Ok((
        new.into_pyarray(py).into_any(),
        Array1::from(map).into_pyarray(py).into_any(),
    ))
}

#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn merge_similar<'py>(
    py: Python<'py>,
    labels: PyReadonlyArray2<'py, u32>,
    area: PyReadonlyArray1<'py, u64>,
    mean: PyReadonlyArray2<'py, f64>,
    edges: PyReadonlyArray2<'py, u32>,
    threshold: f64,
    min_area: u64,
    criterion: &str,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let crit = choice(
        "criterion",
        criterion,
        &[
            ("mean_distance", MergeCriterion::MeanDistance),
            ("max_channel_difference", MergeCriterion::MaxChannelDifference),
        ],
    )
    .map_err(|e| to_py(py, e))?;
    let r = area.len()?;
    let graph = RegionGraph {
        n_regions: r,
        area: area.as_array().to_vec(),
        bbox: Vec::new(),
        centroid: Vec::new(),
        perimeter: Vec::new(),
        border_length: Vec::new(),
        mean: mean.as_array().to_owned(),
        var: Array2::zeros((0, 0)),
        edges: pairs_of(&edges.as_array()),
        edge_length: Vec::new(),
    };
    if graph.mean.nrows() != r {
        return Err(to_py(
            py,
            Error::param("graph", "area and mean have different region counts"),
        ));
    }
    let l = labels.as_array();
    let (new, map) = run(py, || core::merge_similar(l, &graph, threshold, min_area, crit))?;
    Ok((
        new.into_pyarray(py).into_any(),
        Array1::from(map).into_pyarray(py).into_any(),
    ))
}

type HistOut<'py> = (Bound<'py, PyAny>, Bound<'py, PyAny>);

fn hist_out(py: Python<'_>, h: core::RegionHistograms) -> HistOut<'_> {
    (
        h.hist.into_pyarray(py).into_any(),
        Array1::from(h.counts).into_pyarray(py).into_any(),
    )
}

#[pyfunction]
#[pyo3(signature = (labels, image, levels, mask, n_regions, normalize, sqrt))]
#[allow(clippy::too_many_arguments)]
fn color_histograms<'py>(
    py: Python<'py>,
    labels: PyReadonlyArray2<'py, u32>,
    image: Image3<'py>,
    levels: usize,
    mask: Mask<'py>,
    n_regions: Option<usize>,
    normalize: bool,
    sqrt: bool,
) -> PyResult<HistOut<'py>> {
    let norm = HistogramNorm { normalize, sqrt };
    let l = labels.as_array();
    let m = mask.as_ref().map(|m| m.as_array());
    let h = on_image!(py, image, |v| core::color_histograms(
        l, v, levels, m, n_regions, norm
    ));
    Ok(hist_out(py, h))
}

#[pyfunction]
#[pyo3(signature = (labels, codes, n_bins, mask, n_regions, normalize, sqrt))]
#[allow(clippy::too_many_arguments)]
fn code_histograms<'py>(
    py: Python<'py>,
    labels: PyReadonlyArray2<'py, u32>,
    codes: Codes<'py>,
    n_bins: usize,
    mask: Mask<'py>,
    n_regions: Option<usize>,
    normalize: bool,
    sqrt: bool,
) -> PyResult<HistOut<'py>> {
    let norm = HistogramNorm { normalize, sqrt };
    let l = labels.as_array();
    let m = mask.as_ref().map(|m| m.as_array());
    let h = match codes {
        Codes::U8(a) => {
            let v = a.as_array();
            run(py, || core::code_histograms(l, v, n_bins, m, n_regions, norm))?
        }
        Codes::U16(a) => {
            let v = a.as_array();
            run(py, || core::code_histograms(l, v, n_bins, m, n_regions, norm))?
        }
        Codes::U32(a) => {
            let v = a.as_array();
            run(py, || core::code_histograms(l, v, n_bins, m, n_regions, norm))?
        }
    };
    Ok(hist_out(py, h))
}

#[pyfunction]
#[pyo3(signature = (labels, classes, roi=None, rgb=None, table=None, shift=0))]
fn pixel_classes<'py>(
    py: Python<'py>,
    labels: PyReadonlyArray2<'py, u32>,
    classes: PyReadonlyArray1<'py, bool>,
    roi: Mask<'py>,
    rgb: Option<PyReadonlyArray3<'py, u8>>,
    table: Option<PyReadonlyArray1<'py, bool>>,
    shift: u32,
) -> PyResult<Bound<'py, numpy::PyArray2<bool>>> {
    let l = labels.as_array();
    let c = classes
        .as_slice()
        .map_err(|e| to_py(py, Error::param("classes", e.to_string())))?;
    let r = roi.as_ref().map(|m| m.as_array());
    let t = match (&rgb, &table) {
        (Some(img), Some(tab)) => Some(core::ColorTable {
            rgb: img.as_array(),
            table: tab
                .as_slice()
                .map_err(|e| to_py(py, Error::param("table", e.to_string())))?,
            shift,
        }),
        (None, None) => None,
        _ => return Err(to_py(py, Error::param("table", "rgb and table go together"))),
    };
    let out = run(py, || core::pixel_classes(l, c, t, r))?;
    Ok(out.into_pyarray(py))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(pixel_classes, m)?)?;
    m.add_function(wrap_pyfunction!(srm, m)?)?;
    m.add_function(wrap_pyfunction!(quantize, m)?)?;
    m.add_function(wrap_pyfunction!(region_graph, m)?)?;
    m.add_function(wrap_pyfunction!(merge_labels, m)?)?;
    m.add_function(wrap_pyfunction!(merge_similar, m)?)?;
    m.add_function(wrap_pyfunction!(color_histograms, m)?)?;
    m.add_function(wrap_pyfunction!(code_histograms, m)?)?;
    Ok(())
}
