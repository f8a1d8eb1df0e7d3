"""Shared fixtures for the vpf_data tests.

Everything a test writes lands under pytest's tmp dirs: LeRobot's dataset home is pointed at a
temporary folder before lerobot is imported, and the Hugging Face Hub is switched off, so no test
touches the real home or the network.

The recorded datasets are session-scoped (rendered once): `tiny_dataset` is reference path1 at
the `tiny` camera (64x36) with 2 train copies and 1 test copy; `short_path_csv` is a 29 m piece
of path1 (5 waypoints) for the tests that record several datasets.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import pytest

# Set before anything imports lerobot (lerobot.utils.constants reads HF_LEROBOT_HOME at import).
_HOME = Path(tempfile.mkdtemp(prefix="vpf-tests-home-"))
os.environ["HF_LEROBOT_HOME"] = str(_HOME / "lerobot")
os.environ["HF_HUB_OFFLINE"] = "1"
os.environ.setdefault("MUJOCO_GL", "egl")

BIN = Path(sys.executable).parent


def pytest_configure(config):
    # LeRobot requires a (1,) array for a (1,) feature and `datasets` then converts it with
    # float(array): one NumPy DeprecationWarning per frame recorded. Not ours to fix.
    config.addinivalue_line(
        "filterwarnings", "ignore:Conversion of an array with ndim > 0 to a scalar:DeprecationWarning:datasets")


def pytest_unconfigure(config):
    shutil.rmtree(_HOME, ignore_errors=True)


def make_cfg(*overrides: str):
    """The Hydra config the apps see, composed from conf/ (the `vpf_conf` package)."""
    from vpf_data.app import compose_config

    return compose_config(list(overrides))


def tree_snapshot(root: Path) -> dict[str, bytes]:
    """Every file under root (relative path -> bytes), to prove a folder was left unchanged."""
    root = Path(root)
    return {str(f.relative_to(root)): f.read_bytes() for f in sorted(root.rglob("*")) if f.is_file()}


def listing(root: Path) -> list[str]:
    root = Path(root)
    return sorted(str(f.relative_to(root)) for f in root.rglob("*"))


@dataclass
class Recorded:
    cfg: object
    summary: dict
    repo_id: str
    root: Path


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Recorded:
    """Reference path1, camera tiny, 2 train + 1 test episodes, recorded once per session."""
    from vpf_data.record import dataset_location, record_from_cfg

    root = tmp_path_factory.mktemp("datasets") / "path1-tiny"
    cfg = make_cfg("path=path1", "camera=tiny", "dataset.n_augmented=2", "dataset.n_test=1",
                   f"dataset.root={root}")
    summary = record_from_cfg(cfg, progress=False)
    repo_id, _ = dataset_location(cfg)
    return Recorded(cfg, summary, repo_id, root)


@pytest.fixture(scope="session")
def short_path_csv(tmp_path_factory) -> Path:
    """The first 5 waypoints of path1 (29 m, clear of the blocks by construction) as a CSV."""
    from vpf_data.paths import get_path

    f = tmp_path_factory.mktemp("paths") / "short.csv"
    wp = get_path("path1").waypoints[:5]
    f.write_text("x,y\n" + "".join(f"{x:.3f},{y:.3f}\n" for x, y in wp))
    return f


def short_cfg(csv: Path, root: Path, *extra: str):
    return make_cfg("path=custom", f"path.file={csv}", "scene=blocks", "camera=tiny",
                    "dataset.n_augmented=1", "dataset.n_test=1", f"dataset.root={root}", *extra)


@pytest.fixture(scope="session")
def short_dataset(tmp_path_factory, short_path_csv) -> Recorded:
    """The short path, 1 train + 1 test episode: for merging and for the overwrite tests."""
    from vpf_data.record import dataset_location, record_from_cfg

    root = tmp_path_factory.mktemp("datasets") / "short-tiny"
    cfg = short_cfg(short_path_csv, root)
    summary = record_from_cfg(cfg, progress=False)
    repo_id, _ = dataset_location(cfg)
    return Recorded(cfg, summary, repo_id, root)
