"""Pin lavapipe where it is installed (its filtering is exact, which the
tolerances rely on), as `make test` does for the Rust tests."""

import os
from pathlib import Path

import pytest

LAVAPIPE = "/usr/share/vulkan/icd.d/lvp_icd.x86_64.json"
if Path(LAVAPIPE).is_file():
    os.environ.setdefault("VK_DRIVER_FILES", LAVAPIPE)

REPO = Path(__file__).resolve().parents[2]
DATA = REPO.parent / "shared" / "data"


@pytest.fixture(scope="session")
def data():
    if not DATA.is_dir():
        pytest.fail(f"the shared volumes are missing: {DATA}")
    return DATA


@pytest.fixture(scope="session")
def cli():
    """The voxray binary `cargo test --release` (or `cargo build --release`) built."""
    path = Path(os.environ.get("VOXRAY_BIN", REPO / "target" / "release" / "voxray"))
    if not path.is_file():
        pytest.fail(f"no voxray binary at {path}: run cargo build --release first")
    return path
