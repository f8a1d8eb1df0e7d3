"""Training (feature cache, resume, bad input), closed-loop evaluation, Rerun, and vpf-run."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import BIN, make_cfg, short_cfg

# Fast enough at 64x36 on two cores; the ImageNet weights come from a PyPI package.
POLICY = ["policy.backbone=efficientnet_lite0_blocks", "policy.weights=imagenet"]


def train_cfg(short_dataset, tmp_path, *extra):
    return short_cfg(short_dataset.cfg.path.file, short_dataset.root, *POLICY, "train.epochs=3",
                     f"train.cache_dir={tmp_path / 'cache'}", f"train.output_dir={tmp_path / 'train'}", *extra)


@pytest.fixture(scope="module")
def trained(short_dataset, tmp_path_factory):
    from vpf_policy.train import train_from_cfg

    tmp = tmp_path_factory.mktemp("trained")
    cfg = train_cfg(short_dataset, tmp)
    out = tmp / "train"
    out.mkdir()
    return cfg, out, train_from_cfg(cfg, out, progress=False), tmp


def test_training_writes_metrics_and_a_loadable_checkpoint(trained):
    from vpf_policy.checkpoint import load_policy

    cfg, out, s, _ = trained
    rows = json.loads((out / "metrics.json").read_text())
    assert [r["epoch"] for r in rows] == [1, 2, 3]
    assert rows[-1]["train_mse"] < rows[0]["train_mse"]
    assert (out / "metrics.csv").read_text().splitlines()[0] == "epoch,lr,train_mse,test_mse,epoch_seconds"
    assert s["final_test_mse"] == rows[-1]["test_mse"] and s["epochs"] == 3
    assert s["feature_cache"]["cache"] == "miss"
    policy, _, _ = load_policy(s["checkpoint"])
    assert policy.config.image_shape == (3, 36, 64) and float(policy.feature_scale) != 1.0


def test_feature_cache_is_reused_and_invalidated(trained, short_dataset, tiny_dataset, tmp_path):
    from vpf_policy.train import train_from_cfg

    cfg, _, first, tmp = trained
    again = train_from_cfg(cfg, tmp_path, progress=False)
    assert again["feature_cache"]["cache"] == "hit"
    assert again["feature_cache"]["cache_dir"] == first["feature_cache"]["cache_dir"]
    assert again["final_test_mse"] == pytest.approx(first["final_test_mse"], rel=1e-6)  # seeded: same run
    other_backbone = train_cfg(short_dataset, tmp, "policy.backbone=vgg16", "policy.weights=none",
                               "train.epochs=1", f"train.output_dir={tmp_path / 'b'}")
    assert train_from_cfg(other_backbone, tmp_path / "b", progress=False)["feature_cache"]["cache"] == "miss"
    other_data = make_cfg("path=path1", "camera=tiny", "dataset.n_augmented=2", "dataset.n_test=1",
                          f"dataset.root={tiny_dataset.root}", *POLICY, "train.epochs=1",
                          f"train.cache_dir={tmp / 'cache'}")
    (tmp_path / "c").mkdir()
    assert train_from_cfg(other_data, tmp_path / "c", progress=False)["feature_cache"]["cache"] == "miss"


def test_resume_continues_from_the_last_epoch(short_dataset, tmp_path):
    from vpf_policy.train import train_from_cfg

    out = tmp_path / "train"
    out.mkdir()
    first = train_from_cfg(train_cfg(short_dataset, tmp_path, "train.epochs=2"), out, progress=False)
    assert first["epochs"] == 2
    first_rows = json.loads((out / "metrics.json").read_text())
    resumed = train_from_cfg(train_cfg(short_dataset, tmp_path, "train.epochs=4"), out, progress=False)
    assert resumed["resumed_from_epoch"] == 2 and resumed["epochs"] == 4
    rows = json.loads((out / "metrics.json").read_text())
    assert [r["epoch"] for r in rows] == [1, 2, 3, 4]
    assert rows[:2] == first_rows  # the first two epochs are kept, not redone


def test_training_bad_input(short_dataset, tmp_path):
    from vpf_data.dataset import DatasetError
    from vpf_data.record import record_from_cfg
    from vpf_policy.train import train_from_cfg

    with pytest.raises(DatasetError, match="no dataset at .*record it first"):
        train_from_cfg(short_cfg(short_dataset.cfg.path.file, tmp_path / "missing"), tmp_path)
    with pytest.raises(DatasetError, match="has 64x36 frames but camera=cpu is 256x144"):
        train_from_cfg(short_cfg(short_dataset.cfg.path.file, short_dataset.root, "camera=cpu"), tmp_path)
    no_test = short_cfg(short_dataset.cfg.path.file, tmp_path / "notest", "dataset.n_test=0")
    record_from_cfg(no_test, progress=False)
    with pytest.raises(DatasetError, match="has no 'test' split"):
        train_from_cfg(no_test, tmp_path)


# ---------------------------------------------------------------- closed loop

def test_expert_oracle_flies_the_path_through_the_rollout_loop():
    from vpf_data.camera import get_camera
    from vpf_data.flight import oracle_policy
    from vpf_data.paths import get_path
    from vpf_policy.rollout import rollout

    res = rollout(lambda frame, d, tr: oracle_policy(d, tr), get_path("path1"), get_camera("blocks", "tiny"))
    assert res.end_reason == "completed" and res.metrics["completion"] == 1.0
    assert res.metrics["mean_cross_track_m"] < 0.05
    np.testing.assert_allclose(res.predictions, res.labels, atol=1e-6)  # the oracle answers the true yaw


def test_a_policy_that_never_turns_gets_lost():
    from vpf_data.camera import get_camera
    from vpf_data.paths import get_path
    from vpf_policy.rollout import rollout

    res = rollout(lambda frame, d, tr: 0.0, get_path("path1"), get_camera("blocks", "tiny"), lost_distance=5.0)
    assert res.end_reason == "lost" and res.metrics["completion"] < 1.0
    assert res.metrics["max_cross_track_m"] > 4.5


def test_vpf_eval_outputs_and_rerun_recording(trained, tmp_path):
    import rerun.dataframe as rdf

    from vpf_policy.evaluate import evaluate_from_cfg

    cfg, _, s, _ = trained
    summary = evaluate_from_cfg(cfg, tmp_path, policy_path=s["checkpoint"], progress=False)
    row = summary["rollouts"][0]
    for key in ("mean_waypoints_min_distance_m", "mean_cross_track_m", "completion", "steps", "end_reason",
                "control_rate_hz", "distance_flown_m"):
        assert key in row
    assert (tmp_path / "metrics.md").read_text().startswith("| path | seed | MWMD (m)")
    assert (tmp_path / f"flight_{summary['path']}_0.png").stat().st_size > 10_000
    rec = rdf.load_recording(row["rrd"])
    entities = {c.entity_path for c in rec.schema().component_columns()}
    for e in ("/world/desired_path", "/world/waypoints", "/world/flown_path", "/world/drone",
              "/world/drone/camera", "/world/drone/camera/image", "/world/ground_map",
              "/plots/yaw/predicted", "/plots/yaw/true", "/plots/cross_track_m"):
        assert e in entities, e


def test_eval_bad_input(trained, tmp_path):
    from vpf_policy.checkpoint import CheckpointError
    from vpf_policy.evaluate import evaluate_from_cfg

    cfg, _, s, _ = trained
    with pytest.raises(CheckpointError, match="does not exist"):
        evaluate_from_cfg(cfg, tmp_path, policy_path=tmp_path / "missing")
    wrong_camera = make_cfg("path=path1", "camera=cpu")
    with pytest.raises(CheckpointError, match="trained on 64x36 frames but the camera is 256x144"):
        evaluate_from_cfg(wrong_camera, tmp_path, policy_path=s["checkpoint"])


def test_vpf_run_end_to_end_then_skips_done_stages(short_path_csv, tmp_path):
    args = [str(BIN / "vpf-run"), "path=custom", f"path.file={short_path_csv}", "scene=blocks", "camera=tiny",
            "dataset.n_augmented=1", "dataset.n_test=1", f"dataset.root={tmp_path / 'ds'}", *POLICY,
            "train.epochs=2", f"train.cache_dir={tmp_path / 'cache'}", f"train.output_dir={tmp_path / 'work'}"]
    first = subprocess.run(args + [f"hydra.run.dir={tmp_path / 'r1'}"], capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr[-2000:]
    assert first.stdout.strip().splitlines()[-1] == str(tmp_path / "r1" / "summary.json")
    assert "rerun recording:" in first.stdout and "| path | seed |" in first.stdout
    s1 = json.loads((tmp_path / "r1" / "summary.json").read_text())
    assert not s1["stages"]["record"]["skipped"] and not s1["stages"]["train"]["skipped"]
    second = subprocess.run(args + [f"hydra.run.dir={tmp_path / 'r2'}"], capture_output=True, text=True, timeout=600)
    assert second.returncode == 0, second.stderr[-2000:]
    s2 = json.loads((tmp_path / "r2" / "summary.json").read_text())
    assert s2["stages"]["record"]["skipped"] and s2["stages"]["train"]["skipped"]
    for k in ("mean_waypoints_min_distance_m", "mean_cross_track_m", "completion", "steps"):
        assert s2["metrics"][k] == s1["metrics"][k]  # same checkpoint, same flight


def test_vpf_run_unknown_path_fails_cleanly(tmp_path):
    r = subprocess.run([str(BIN / "vpf-run"), "path=custom", f"path.file={tmp_path / 'none.csv'}", "scene=blocks",
                        f"hydra.run.dir={tmp_path}"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines()[-1] == f"vpf-run: error: {tmp_path / 'none.csv'}: waypoint file not found"
