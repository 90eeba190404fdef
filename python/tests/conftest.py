import os
import pathlib

import pytest


@pytest.fixture
def bin_dir():
    """The scenario executables of the same build (SWARM_BIN_DIR, set by ctest)."""
    path = os.environ.get("SWARM_BIN_DIR")
    if not path:
        pytest.fail("SWARM_BIN_DIR is not set: run these tests through ctest (scripts/test)")
    return pathlib.Path(path)
