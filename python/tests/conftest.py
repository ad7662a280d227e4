"""Shared fixtures: the repository's test data and a seeded random generator."""

from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"


@pytest.fixture
def rng():
    return np.random.default_rng(7)
