"""bench/reproduce.py, the reproduction harness, end to end at the tiny camera on a short path.

The real benchmark runs the four reference paths at the cpu camera (BENCHMARKS.md); here the same
commands run with one copy and one epoch, to show that jobs write their results, that a job whose
result exists is skipped, and that the report collects them.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPRODUCE = Path(__file__).resolve().parents[1] / "bench" / "reproduce.py"


def harness(tmp_path, *args):
    cmd = [sys.executable, str(REPRODUCE), *args, "--out", str(tmp_path / "results"), "--work", str(tmp_path / "work")]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    return r.stdout


def test_reproduce_harness_runs_skips_and_reports(tmp_path, short_path_csv):
    extra = [f"path.file={short_path_csv}", "scene=blocks", f"train.cache_dir={tmp_path / 'cache'}"]
    common = ["--camera", "tiny", "--epochs", "1", "--copies", "1", "--workers", "1", "--paths", "custom",
              "--extra", *extra]
    out = harness(tmp_path, "table2", *common)
    [result] = (tmp_path / "results").glob("table2_default_custom_tiny-*.json")
    assert f"[done] {result}" in out
    r = json.loads(result.read_text())
    assert (r["config"], r["path"], r["camera"]) == ("default", "custom", "tiny")
    assert r["train"]["epochs"] == 1 and r["train"]["dataset"]["train_frames"] > 100
    assert r["rollout"]["end_reason"] in ("completed", "lost", "budget")
    assert 0 <= r["rollout"]["completion"] <= 1 and r["record"]["frames"] > r["train"]["dataset"]["train_frames"]
    assert Path(r["rollout"]["figure"]).is_file() and Path(r["rollout"]["rrd"]).is_file()

    # Same config again: skipped, result untouched. Another config (a tag with overrides): a new job.
    before = result.read_bytes()
    assert f"[skip] {result.name}" in harness(tmp_path, "table2", *common)
    assert result.read_bytes() == before
    harness(tmp_path, "table2", *common, "augment=wide", "--tag=-wide")
    [wide] = (tmp_path / "results").glob("table2_default-wide_custom_tiny-*.json")
    assert json.loads(wide.read_text())["config_hash"] != r["config_hash"]

    # Robustness reuses the trained checkpoint and flies one rollout per seed from perturbed starts.
    harness(tmp_path, "robustness", *common, "--seeds", "2")
    [robust] = (tmp_path / "results").glob("robust_default_custom_tiny-*.json")
    rollouts = json.loads(robust.read_text())["rollouts"]
    assert len(rollouts) == 2 and rollouts[0]["start_lateral_m"] != rollouts[1]["start_lateral_m"]
    assert all(abs(ro["start_lateral_m"]) <= 1.0 and abs(ro["start_heading_offset_rad"]) <= 0.2 for ro in rollouts)

    harness(tmp_path, "report")
    tables = (tmp_path / "results" / "tables.md").read_text()
    assert "| default (tiny) | custom |" in tables and "| default-wide (tiny) | custom |" in tables
    assert "| default | custom | 2 |" in tables
    assert json.loads((tmp_path / "results" / "targets.json").read_text()) == {}  # no config ran all four paths
