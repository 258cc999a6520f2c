"""Hypothesis properties of the README's promises across the public kernels:
float results never hold NaN / inf, float32 in gives float32 out and float64
gives float64, and results do not depend on the thread count."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import chromaseg
from chromaseg import color, edges, filters, instrument, regions, sky

#: Kernels taking one colour image, with the dtype their float result has for
#: float32 input (None: the kernel's float output is float32 whatever the input).
KERNELS: dict[str, tuple[Callable[[np.ndarray], Any], str | None]] = {
    "purity": (color.purity, "same"),
    "saturation": (color.saturation, "same"),
    "luminance": (color.luminance, "same"),
    **{f"invariant {n}": ((lambda a, n=n: color.invariant(a, n)), "same") for n in color.INVARIANTS},
    "di_zenzo": (lambda a: edges.di_zenzo(a)[0], None),
    "sigma_filter": (lambda a: filters.sigma_filter(a, half_window=2), "same"),
    "grey_maps": (lambda a: instrument.grey_maps(a).feature, None),
    "lens_roi": (lambda a: sky.lens_roi(a), None),
}


def images(dtype: Any) -> st.SearchStrategy[np.ndarray]:
    shape = st.tuples(st.integers(1, 12), st.integers(1, 12), st.just(3))
    if np.dtype(dtype).kind == "f":
        elems = st.floats(0.0, 1.0, width=np.dtype(dtype).itemsize * 8, allow_nan=False)
    else:
        elems = st.integers(0, np.iinfo(dtype).max)
    return hnp.arrays(dtype, shape, elements=elems)


def _floats(x: Any) -> list[np.ndarray]:
    out = []
    for v in x if isinstance(x, tuple) else (x,):
        if isinstance(v, np.ndarray) and v.dtype.kind == "f":
            out.append(v)
    return out


@pytest.mark.parametrize("name", sorted(KERNELS))
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32, np.float64])
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_no_nan_out_and_dtype_rule(name: str, dtype: Any, data: st.DataObject) -> None:
    f, rule = KERNELS[name]
    img = data.draw(images(dtype))
    out = f(img)
    for v in _floats(out):
        assert np.isfinite(v).all(), f"{name} gave NaN / inf on {img.dtype} {img.shape}"
        if rule == "same" and img.dtype.kind == "f":
            assert v.dtype == img.dtype, f"{name}: {img.dtype} in, {v.dtype} out"
        if rule == "same" and img.dtype.kind != "f":
            assert v.dtype == np.float32


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(img=images(np.uint8), q=st.floats(1.0, 256.0))
def test_srm_and_graph_are_thread_count_independent(img: np.ndarray, q: float) -> None:
    try:
        chromaseg.set_num_threads(1)
        a = regions.srm(img, q)
        ga = regions.region_graph(a.labels, img)
        chromaseg.set_num_threads(2)
        b = regions.srm(img, q)
        gb = regions.region_graph(b.labels, img)
    finally:
        chromaseg.set_num_threads(None)
    np.testing.assert_array_equal(a.labels, b.labels)
    np.testing.assert_array_equal(a.means, b.means)
    np.testing.assert_array_equal(ga.mean, gb.mean)
    assert np.isfinite(ga.var).all()


@settings(max_examples=30, deadline=None)
@given(
    labels=hnp.arrays(np.int64, st.tuples(st.integers(1, 8), st.integers(1, 8)), elements=st.integers(0, 2**40)),
)
def test_any_label_value_gives_a_result_or_a_clear_error(labels: np.ndarray) -> None:
    """Whatever the label values, the answer is a graph or InvalidInputError,
    decided by the label count limit alone (max(pixels, 1024))."""
    limit = max(labels.size, 1024)
    if labels.max() < limit:
        g = regions.region_graph(labels)
        assert g.n_regions == int(labels.max()) + 1
        assert int(g.area.sum()) == labels.size
    else:
        with pytest.raises(chromaseg.InvalidInputError):
            regions.region_graph(labels)


@settings(max_examples=40, deadline=None)
@given(value=st.one_of(st.integers(-2**70, 2**70), st.floats(allow_nan=True, allow_infinity=True), st.none(),
                       st.text(max_size=3), st.booleans()))
def test_parameters_accept_only_valid_values(value: Any) -> None:
    """A parameter value is accepted or refused with a documented error,
    never another exception (q, half_window, n_theta as examples)."""
    img = np.zeros((8, 8, 3), np.uint8)
    for call in (lambda: regions.srm(img, value), lambda: filters.sigma_filter(img, half_window=value),
                 lambda: instrument.InstrumentParams(n_theta=value)):
        try:
            call()
        except chromaseg.ChromasegError as e:
            assert not isinstance(e, chromaseg.InternalError)
