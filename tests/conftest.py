"""Shared fixtures: reproducible random images and the real evaluation data."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

#: ../shared/data relative to the repository (override with CHROMASEG_SHARED_DATA).
SHARED_DATA = Path(
    os.environ.get("CHROMASEG_SHARED_DATA", Path(__file__).resolve().parent.parent.parent / "shared" / "data")
)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


@pytest.fixture
def shared_data() -> Path:
    """The research-only evaluation data; tests using it are marked realdata."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"real data not available at {SHARED_DATA}")
    return SHARED_DATA


@pytest.fixture
def skimage_photo_dir() -> Path:
    """Folder of the real photos shipped inside scikit-image's wheel."""
    import skimage.data

    return Path(os.path.dirname(skimage.data.__file__))
