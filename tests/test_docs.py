"""The examples in the public docstrings run and give what they show."""

from __future__ import annotations

import doctest
import importlib

import pytest


@pytest.mark.parametrize("module", ["chromaseg", "chromaseg.color", "chromaseg.filters", "chromaseg.io", "chromaseg.regions",
                                    "chromaseg.threshold", "chromaseg.edges", "chromaseg.instrument.stages",
                                    "chromaseg.instrument.pipeline",
                                    "chromaseg.exposure.activity", "chromaseg.exposure.saturation",
                                    "chromaseg.exposure.alignment", "chromaseg.exposure.fusion",
                                    "chromaseg.exposure.stream", "chromaseg.exposure.control",
                                    "chromaseg.pyramid", "chromaseg.metrics",
                                    "chromaseg.geometry", "chromaseg.sky.params", "chromaseg.sky.frontend",
                                    "chromaseg.sky.descriptors", "chromaseg.sky.similarity",
                                    "chromaseg.sky.database", "chromaseg.sky.classifier", "chromaseg.texture",
                                    "chromaseg.gnss.camera", "chromaseg.gnss.satellites", "chromaseg.gnss.orbits",
                                    "chromaseg.gnss.rinex_obs", "chromaseg.gnss.visibility", "chromaseg.gnss.plot"])
def test_docstring_examples(module: str) -> None:
    mod = importlib.import_module(module)
    result = doctest.testmod(mod, optionflags=doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert result.attempted > 0 or module == "chromaseg"
    assert result.failed == 0
