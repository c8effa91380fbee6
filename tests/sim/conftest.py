"""Fixtures for the simulator tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest


@pytest.fixture(scope="session")
def reference(reference_npz_path: Path) -> dict[str, np.ndarray]:
    """Every array of the reference run (`shared/reference/README.md` lists the keys)."""
    with np.load(reference_npz_path) as npz:
        return {key: npz[key] for key in npz.files}
