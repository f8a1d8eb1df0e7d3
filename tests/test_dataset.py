"""The recorded LeRobot dataset, read back through LeRobot's own loader (PyAV decoding): schema,
splits, labels, frames, determinism, provenance, and LeRobot's tools on it."""

from __future__ import annotations

import json
import math
import subprocess

import numpy as np
import pandas as pd
import pytest
import torch

from conftest import BIN, short_cfg, tree_snapshot
from vpf_data import __version__
from vpf_data.config import config_hash, dataset_identity, jitter_from_cfg
from vpf_data.dataset import (ACTION_KEY, IMAGE_KEY, NEXT_WAYPOINT_KEY, STATE_KEY, VPF_META_FILE, DatasetError,
                              dataset_info, episode_plans, open_dataset, read_vpf_meta, split_episodes)
from vpf_data.flight import JitterConfig, augmented_copy, expert_walk, true_yaw
from vpf_data.paths import get_path

H, W = 36, 64


@pytest.fixture(scope="module")
def ds(tiny_dataset):
    return open_dataset(tiny_dataset.repo_id, tiny_dataset.root)


@pytest.fixture(scope="module")
def frames(ds):
    """The data parquet (no video) as one DataFrame."""
    return pd.read_parquet(ds.root / "data" / "chunk-000" / "file-000.parquet")


@pytest.fixture(scope="module")
def copies():
    """The augmented copies the tiny dataset must hold, recomputed from the flight model."""
    p = get_path("path1")
    walk = expert_walk(p)
    return [augmented_copy(p, plan.seed, JitterConfig(1.0, 0.1), walk=walk) for plan in episode_plans(0, 2, 1)]


# ---------------------------------------------------------------- summary and info.json

def test_summary(tiny_dataset, copies):
    s = tiny_dataset.summary
    assert s["repo_id"] == tiny_dataset.repo_id
    assert s["repo_id"].startswith("vpf/path1-blocks-tiny-")
    assert s["root"] == str(tiny_dataset.root)
    assert s["episodes"] == {"train": 2, "test": 1}
    assert s["frames"] == sum(len(c.labels) for c in copies)
    assert s["frames_per_split"] == {"train": len(copies[0].labels) + len(copies[1].labels),
                                     "test": len(copies[2].labels)}
    assert s["fps"] == 10 and s["dataset_version"] == "v3.0" and s["vpf_version"] == __version__
    assert s["config_hash"] == read_vpf_meta(tiny_dataset.root)["config_hash"]
    assert s["size_on_disk_mb"] > 0 and s["frames_per_second"] > 0


def test_info_json_schema(tiny_dataset):
    info = json.loads((tiny_dataset.root / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0"
    assert info["fps"] == 10 and info["robot_type"] == "vpf_drone"
    assert info["total_episodes"] == 3 and info["splits"] == {"train": "0:2", "test": "2:3"}
    f = info["features"]
    assert f[IMAGE_KEY]["dtype"] == "video"
    assert f[IMAGE_KEY]["shape"] == [H, W, 3] and f[IMAGE_KEY]["names"] == ["height", "width", "channels"]
    assert f[STATE_KEY] == {"dtype": "float32", "shape": [4], "names": ["x", "y", "z", "yaw"]}
    assert f[ACTION_KEY] == {"dtype": "float32", "shape": [1], "names": ["yaw"]}
    assert f[NEXT_WAYPOINT_KEY] == {"dtype": "int64", "shape": [1], "names": ["index"]}
    assert split_episodes(info, "train") == [0, 1] and split_episodes(info, "test") == [2]
    assert split_episodes(info, "val") == []


def test_layout_and_card(tiny_dataset):
    root = tiny_dataset.root
    for rel in ("meta/info.json", "meta/stats.json", "meta/tasks.parquet", "meta/episodes/chunk-000/file-000.parquet",
                "data/chunk-000/file-000.parquet", f"videos/{IMAGE_KEY}/chunk-000/file-000.mp4", VPF_META_FILE,
                "README.md"):
        assert (root / rel).is_file(), rel
    assert not list(root.parent.glob(".*.partial")) and not list(root.parent.glob(".*.old"))
    card = (root / "README.md").read_text()
    meta = read_vpf_meta(root)
    assert card.startswith("---\n") and "LeRobot" in card
    for tag in ("vpf", "drone", "path-following", "mujoco"):
        assert f"- {tag}\n" in card
    assert meta["config_hash"] in card and "path `path1`" in card and "scene `blocks`" in card


def test_vpf_meta_provenance(tiny_dataset):
    meta = read_vpf_meta(tiny_dataset.root)
    assert set(meta) == {"vpf_version", "config", "config_hash"}
    assert meta["vpf_version"] == __version__
    assert meta["config_hash"] == config_hash(meta["config"]) == config_hash(dataset_identity(tiny_dataset.cfg))
    c = meta["config"]
    assert c["path"]["name"] == "path1" and c["scene"] == {"name": "blocks", "seed": 0}
    assert c["camera"] == {"name": "tiny", "width": W, "height": H, "hfov_deg": 90.0}
    assert c["jitter"] == {"position": 1.0, "heading": 0.1}
    assert (c["n_augmented"], c["n_test"], c["fps"], c["seed"]) == (2, 1, 10, 0)
    assert c["path"]["distance_m"] == pytest.approx(145.90, rel=0.02)
    # The root is not part of the identity: the same recording elsewhere has the same hash.
    from conftest import make_cfg

    other = make_cfg("path=path1", "camera=tiny", "dataset.n_augmented=2", "dataset.n_test=1", "dataset.root=/elsewhere")
    assert config_hash(dataset_identity(other)) == meta["config_hash"]
    changed = make_cfg("path=path1", "camera=tiny", "dataset.n_augmented=2", "dataset.n_test=1", "seed=1")
    assert config_hash(dataset_identity(changed)) != meta["config_hash"]


@pytest.mark.parametrize("preset, heading, expert_max_turn", [("paper", 0.1, None), ("wide", 0.3, None),
                                                              ("wide_smooth", 0.3, 0.15)])
def test_augment_presets(preset, heading, expert_max_turn):
    from conftest import make_cfg

    from vpf_data.record import expert_max_turn as recording_max_turn

    cfg = make_cfg(f"augment={preset}")
    assert jitter_from_cfg(cfg) == JitterConfig(1.0, heading)
    assert recording_max_turn(cfg) == expert_max_turn
    # A preset is only a name for field values: the same values give the same dataset identity.
    same = make_cfg(f"jitter.heading={heading}", f"flight.expert_max_turn={expert_max_turn or 'null'}")
    assert config_hash(dataset_identity(cfg)) == config_hash(dataset_identity(same))
    # A field override still wins over the preset.
    assert make_cfg(f"augment={preset}", "jitter.heading=0.25").jitter.heading == 0.25
    assert make_cfg(f"augment={preset}", "flight.expert_max_turn=0.5").flight.expert_max_turn == 0.5


def test_dataset_info(tiny_dataset):
    info = dataset_info(tiny_dataset.repo_id, tiny_dataset.root)
    assert info["codebase_version"] == "v3.0" and info["episodes"] == 3 and info["fps"] == 10
    assert info["frames"] == tiny_dataset.summary["frames"]
    assert info["splits"] == {"train": 2, "test": 1}
    assert info["config_hash"] == tiny_dataset.summary["config_hash"] and info["vpf_version"] == __version__
    assert info["tasks"] == ["follow path1 in blocks"]
    assert info["features"][ACTION_KEY] == {"dtype": "float32", "shape": [1]}


def test_open_dataset_refuses_a_missing_root(tmp_path):
    with pytest.raises(DatasetError) as exc:
        open_dataset("vpf/none", tmp_path / "none")
    assert str(exc.value) == f"no dataset at {tmp_path / 'none'} (no meta/info.json); record one with vpf-record"


# ---------------------------------------------------------------- through LeRobot's loader

def test_items_keys_dtypes_shapes(ds, tiny_dataset):
    assert len(ds) == tiny_dataset.summary["frames"] and ds.num_episodes == 3 and ds.fps == 10
    item = ds[0]
    assert {IMAGE_KEY, STATE_KEY, ACTION_KEY, NEXT_WAYPOINT_KEY, "timestamp", "frame_index", "episode_index",
            "index", "task_index", "task"} <= set(item)
    img = item[IMAGE_KEY]
    assert img.dtype == torch.float32 and tuple(img.shape) == (3, H, W)
    assert 0.0 <= float(img.min()) and float(img.max()) <= 1.0 and float(img.std()) > 0.02
    assert item[STATE_KEY].dtype == torch.float32 and tuple(item[STATE_KEY].shape) == (4,)
    # LeRobot stores a (1,) feature as a scalar column: one value per frame.
    assert item[ACTION_KEY].dtype == torch.float32 and item[ACTION_KEY].numel() == 1
    assert item[NEXT_WAYPOINT_KEY].dtype == torch.int64 and item[NEXT_WAYPOINT_KEY].numel() == 1
    assert item["task"] == "follow path1 in blocks"
    last = ds[len(ds) - 1]
    assert int(last["episode_index"]) == 2 and int(last["index"]) == len(ds) - 1


def test_episode_lengths_and_contents_equal_the_copies(ds, frames, copies):
    ep = ds.meta.episodes
    assert list(ep["length"]) == [len(c.labels) for c in copies]
    starts = np.cumsum([0] + [len(c.labels) for c in copies])
    assert list(ep["dataset_from_index"]) == list(starts[:-1])
    for k, c in enumerate(copies):
        part = frames[frames["episode_index"] == k]
        assert len(part) == len(c.labels)
        np.testing.assert_array_equal(part["frame_index"].to_numpy(), np.arange(len(c.labels)))
        np.testing.assert_allclose(part["timestamp"].to_numpy(), np.arange(len(c.labels)) / 10.0, atol=1e-6)
        np.testing.assert_array_equal(np.stack(part[STATE_KEY].to_numpy()), c.states)
        np.testing.assert_array_equal(part[ACTION_KEY].to_numpy(np.float32), c.labels)
        np.testing.assert_array_equal(part[NEXT_WAYPOINT_KEY].to_numpy(), c.targets)


def test_labels_recomputed_from_state_and_next_waypoint(frames):
    wp = get_path("path1").waypoints
    states = np.stack(frames[STATE_KEY].to_numpy())
    targets = frames[NEXT_WAYPOINT_KEY].to_numpy()
    labels = frames[ACTION_KEY].to_numpy()
    recomputed = np.array([true_yaw(s[:2], s[3], wp[t]) for s, t in zip(states, targets)])
    np.testing.assert_allclose(recomputed, labels, atol=1e-5)
    assert ((labels >= -math.pi) & (labels < math.pi)).all()
    np.testing.assert_array_equal(states[:, 2], 2.5)
    assert (targets >= 1).all() and (targets < len(wp)).all()


def test_split_episode_counts_through_the_loader(tiny_dataset):
    info = json.loads((tiny_dataset.root / "meta" / "info.json").read_text())
    train = open_dataset(tiny_dataset.repo_id, tiny_dataset.root, episodes=split_episodes(info, "train"))
    test = open_dataset(tiny_dataset.repo_id, tiny_dataset.root, episodes=split_episodes(info, "test"))
    s = tiny_dataset.summary["frames_per_split"]
    assert (len(train), len(test)) == (s["train"], s["test"])
    assert int(test[0]["episode_index"]) == 2


def test_frames_show_the_recorded_pose(ds, frames):
    """A decoded frame is close to a fresh render of its own pose (AV1 is lossy) and much further
    from renders of other poses in the same episode."""
    from vpf_data.camera import get_camera

    cam = get_camera("blocks", "tiny")
    states = np.stack(frames[STATE_KEY].to_numpy())
    for i in (0, 150, 400, len(ds) - 1):
        decoded = (ds[i][IMAGE_KEY].permute(1, 2, 0).numpy() * 255.0)
        own = np.abs(decoded - cam.render(states[i])).mean()
        other = np.abs(decoded - cam.render(states[(i + 60) % len(ds)])).mean()
        assert own < 10.0, (i, own)
        assert other > 2 * own, (i, own, other)


# ---------------------------------------------------------------- determinism

def test_same_config_records_the_same_dataset(tmp_path, short_path_csv):
    from vpf_data.record import record_from_cfg

    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    sa = record_from_cfg(short_cfg(short_path_csv, a), progress=False)
    sb = record_from_cfg(short_cfg(short_path_csv, b), progress=False)
    assert sa["config_hash"] == sb["config_hash"]
    ta, tb = tree_snapshot(a), tree_snapshot(b)
    assert ta.keys() == tb.keys()
    # Every file is byte-identical: data, metadata, card, and the encoded video.
    assert [k for k in ta if ta[k] != tb[k]] == []
    pd.testing.assert_frame_equal(pd.read_parquet(a / "data/chunk-000/file-000.parquet"),
                                  pd.read_parquet(b / "data/chunk-000/file-000.parquet"))
    # Another seed: another hash and other poses.
    sc = record_from_cfg(short_cfg(short_path_csv, c, "seed=1"), progress=False)
    assert sc["config_hash"] != sa["config_hash"]
    da, dc = pd.read_parquet(a / "data/chunk-000/file-000.parquet"), pd.read_parquet(c / "data/chunk-000/file-000.parquet")
    n = min(len(da), len(dc))
    assert not np.array_equal(np.stack(da[STATE_KEY].to_numpy()[:n]), np.stack(dc[STATE_KEY].to_numpy()[:n]))


# ---------------------------------------------------------------- LeRobot's tools

def test_merge_datasets(tmp_path, tiny_dataset, short_dataset):
    from lerobot.datasets.dataset_tools import merge_datasets

    a = open_dataset(tiny_dataset.repo_id, tiny_dataset.root)
    b = open_dataset(short_dataset.repo_id, short_dataset.root)
    out = tmp_path / "merged"
    merge_datasets([a, b], "vpf/merged", output_dir=out)
    m = open_dataset("vpf/merged", out)
    assert m.num_episodes == a.num_episodes + b.num_episodes == 5
    assert len(m) == len(a) + len(b)
    assert list(m.meta.episodes["length"]) == list(a.meta.episodes["length"]) + list(b.meta.episodes["length"])
    assert set(m.meta.tasks.index) == {"follow path1 in blocks", "follow short in blocks"}
    first_b, last = m[len(a)], m[len(m) - 1]
    assert int(first_b["episode_index"]) == 3 and first_b["task"] == "follow short in blocks"
    torch.testing.assert_close(first_b[STATE_KEY], b[0][STATE_KEY])
    torch.testing.assert_close(last[ACTION_KEY], b[len(b) - 1][ACTION_KEY])
    torch.testing.assert_close(last[IMAGE_KEY], b[len(b) - 1][IMAGE_KEY])
    # The sources are untouched.
    assert open_dataset(short_dataset.repo_id, short_dataset.root).num_episodes == 2


def test_split_dataset_by_our_splits(tmp_path, tiny_dataset):
    from lerobot.datasets.dataset_tools import split_dataset

    from vpf_data.dataset import split_episodes

    ds = open_dataset(tiny_dataset.repo_id, tiny_dataset.root)
    parts = split_dataset(ds, {s: split_episodes(ds.meta.info, s) for s in ("train", "test")}, output_dir=tmp_path)
    assert parts["train"].num_episodes == 2 and parts["test"].num_episodes == 1
    test = open_dataset(parts["test"].repo_id, parts["test"].root)
    torch.testing.assert_close(test[0][ACTION_KEY], ds[len(ds) - len(test)][ACTION_KEY])
    # split_dataset re-encodes the video (lossy): the same frame, up to codec noise.
    diff = (test[0][IMAGE_KEY] - ds[len(ds) - len(test)][IMAGE_KEY]).abs()
    assert float(diff.mean()) < 0.01


def test_lerobot_edit_dataset_info(tiny_dataset):
    exe = BIN / "lerobot-edit-dataset"
    assert exe.is_file()
    r = subprocess.run([str(exe), "--repo_id", tiny_dataset.repo_id, "--root", str(tiny_dataset.root),
                        "--operation.type", "info", "--operation.show_features", "false"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert f"Repository ID: {tiny_dataset.repo_id}" in r.stdout
    assert "Total episode: 3" in r.stdout
    n = tiny_dataset.summary["frames"]
    assert f"Total frame(Actual Count): {n}({n})" in r.stdout
    assert "FPS: 10" in r.stdout


@pytest.mark.xfail(raises=TypeError, strict=True,
                   reason="lerobot 0.4.4 lerobot-dataset-viz iterates the action of each frame, which LeRobot "
                          "itself returns as a 0-d tensor for a (1,) feature (huggingface/lerobot#3415)")
def test_lerobot_visualiser_on_the_dataset_as_loaded(tmp_path, short_dataset):
    from lerobot.scripts.lerobot_dataset_viz import visualize_dataset

    d = open_dataset(short_dataset.repo_id, short_dataset.root, episodes=[0])
    visualize_dataset(d, episode_index=0, mode="local", save=True, output_dir=tmp_path)


def test_lerobot_visualiser_writes_an_rrd(tmp_path, short_dataset):
    from vpf_data.viz import OneDimView

    from lerobot.scripts.lerobot_dataset_viz import visualize_dataset

    d = open_dataset(short_dataset.repo_id, short_dataset.root, episodes=[0])
    rrd = visualize_dataset(OneDimView(d), episode_index=0, mode="local", save=True, output_dir=tmp_path)
    assert rrd is not None and rrd.suffix == ".rrd" and rrd.parent == tmp_path
    assert rrd.name == f"{short_dataset.repo_id.replace('/', '_')}_episode_0.rrd"
    assert rrd.stat().st_size > 10_000


def test_vpf_data_show_logs_the_episode_beside_its_path(tmp_path, short_dataset):
    import rerun.dataframe as rdf

    from vpf_data.viz import show_episode

    rrd = show_episode(short_dataset.repo_id, short_dataset.root, 1, tmp_path)
    entities = {c.entity_path for c in rdf.load_recording(rrd).schema().component_columns()}
    for e in ("/world/desired_path", "/world/waypoints", "/world/episode_poses", "/observation.images.front"):
        assert e in entities, (e, entities)
