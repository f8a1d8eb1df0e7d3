"""Recording safety (Ctrl-C, existing roots, bad settings) in-process, and the console scripts
`vpf-record` and `vpf-data` as real subprocesses."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pandas as pd
import pytest

import vpf_data.dataset as vds
from conftest import BIN, listing, make_cfg, short_cfg, tree_snapshot
from vpf_data.config import ConfigError, resolve_path
from vpf_data.dataset import DatasetError, read_vpf_meta
from vpf_data.paths import PathError
from vpf_data.record import record_from_cfg

SUMMARY_KEYS = {"repo_id", "root", "episodes", "frames", "frames_per_split", "fps", "dataset_version", "vpf_version",
                "config_hash", "wall_time_s", "frames_per_second", "size_on_disk_mb"}


def _leftovers(root):
    return sorted(p.name for p in root.parent.iterdir() if p.name.startswith(f".{root.name}."))


def _interrupt_on_second_episode(monkeypatch):
    real, calls = vds._render_states, []

    def render(states):
        calls.append(len(states))
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(states)

    monkeypatch.setattr(vds, "_render_states", render)
    return calls


# ---------------------------------------------------------------- in-process: safety

def test_ctrl_c_leaves_nothing_at_a_new_root(tmp_path, monkeypatch, short_path_csv):
    root = tmp_path / "ds"
    calls = _interrupt_on_second_episode(monkeypatch)
    with pytest.raises(KeyboardInterrupt) as exc:
        record_from_cfg(short_cfg(short_path_csv, root), progress=False)
    assert len(calls) == 2  # the first episode was written to the temporary folder
    assert str(exc.value) == f"recording interrupted: nothing was written at {root.absolute()}"
    assert not root.exists()
    assert list(tmp_path.iterdir()) == []  # no .ds.partial either


def test_ctrl_c_leaves_an_existing_dataset_untouched(tmp_path, monkeypatch, short_path_csv, short_dataset):
    root = tmp_path / "ds"
    shutil.copytree(short_dataset.root, root)
    before = tree_snapshot(root)
    _interrupt_on_second_episode(monkeypatch)
    with pytest.raises(KeyboardInterrupt) as exc:
        record_from_cfg(short_cfg(short_path_csv, root, "seed=5", "dataset.overwrite=true"), progress=False)
    assert "(the existing dataset there is untouched)" in str(exc.value)
    assert tree_snapshot(root) == before
    assert _leftovers(root) == []


def test_existing_dataset_needs_overwrite(tmp_path, short_path_csv, short_dataset):
    root = tmp_path / "ds"
    shutil.copytree(short_dataset.root, root)
    before = tree_snapshot(root)
    with pytest.raises(DatasetError) as exc:
        record_from_cfg(short_cfg(short_path_csv, root), progress=False)
    assert str(exc.value) == (f"a dataset already exists at {root.absolute()}; pass dataset.overwrite=true to replace it "
                              "(the old one is kept until the new one is complete)")
    assert tree_snapshot(root) == before


def test_overwrite_replaces_the_dataset(tmp_path, short_path_csv, short_dataset):
    root = tmp_path / "ds"
    shutil.copytree(short_dataset.root, root)
    old_hash = read_vpf_meta(root)["config_hash"]
    s = record_from_cfg(short_cfg(short_path_csv, root, "seed=3", "dataset.n_augmented=2", "dataset.overwrite=true"),
                        progress=False)
    meta = read_vpf_meta(root)
    assert meta["config_hash"] == s["config_hash"] != old_hash
    assert meta["config"]["seed"] == 3 and meta["config"]["n_augmented"] == 2
    info = json.loads((root / "meta" / "info.json").read_text())
    assert info["total_episodes"] == 3 and info["splits"] == {"train": "0:2", "test": "2:3"}
    assert _leftovers(root) == []
    assert vds.open_dataset(s["repo_id"], root).num_episodes == 3


def test_root_that_is_not_a_dataset_is_refused(tmp_path, short_path_csv):
    root = tmp_path / "mine"
    root.mkdir()
    (root / "notes.txt").write_text("keep me")
    with pytest.raises(DatasetError) as exc:
        record_from_cfg(short_cfg(short_path_csv, root, "dataset.overwrite=true"), progress=False)
    assert str(exc.value) == (f"{root.absolute()} exists and is not a LeRobot dataset; choose another dataset.root "
                              "or remove it")
    assert listing(root) == ["notes.txt"] and (root / "notes.txt").read_text() == "keep me"


@pytest.mark.parametrize("override, message", [
    ("dataset.n_augmented=0", "dataset.n_augmented must be >= 1, got 0"),
    ("dataset.n_test=-1", "dataset.n_test must be >= 0, got -1"),
    ("dataset.fps=0", "dataset.fps must be >= 1, got 0"),
    ("dataset.workers=0", "dataset.workers must be >= 1, got 0"),
])
def test_bad_dataset_settings_fail_before_rendering(tmp_path, monkeypatch, short_path_csv, override, message):
    def no_render(*args):
        raise AssertionError("rendering started")

    monkeypatch.setattr(vds, "_init_worker", no_render)
    monkeypatch.setattr(vds, "_render_states", no_render)
    root = tmp_path / "ds"
    with pytest.raises(DatasetError) as exc:
        record_from_cfg(short_cfg(short_path_csv, root, override), progress=False)
    assert str(exc.value) == message
    assert list(tmp_path.iterdir()) == []


def test_unknown_path_in_config():
    cfg = make_cfg("camera=tiny")
    cfg.path.name = "nope"
    with pytest.raises(PathError, match=r"^unknown path 'nope'; registered paths: path1, path2, path3, path4"):
        resolve_path(cfg)


def test_custom_path_config_errors(tmp_path):
    with pytest.raises(ConfigError, match=r"^path=custom needs path.file=FILE \(a .csv or .yaml waypoint file\)$"):
        resolve_path(make_cfg("path=custom", "scene=blocks"))
    f = tmp_path / "p.csv"
    f.write_text("0,0\n10,0\n")
    with pytest.raises(ConfigError, match=rf"^{f}: no scene: add scene=NAME \(blocks, mountains\)$"):
        resolve_path(make_cfg("path=custom", f"path.file={f}"))
    with pytest.raises(PathError, match=rf"^{tmp_path / 'gone.csv'}: waypoint file not found$"):
        resolve_path(make_cfg("path=custom", f"path.file={tmp_path / 'gone.csv'}", "scene=blocks"))
    out = tmp_path / "out.csv"
    out.write_text("0,0\n0,500\n")
    with pytest.raises(PathError, match=rf"^{out}: waypoint 1 \(0.00, 500.00\) leaves scene 'blocks'"):
        resolve_path(make_cfg("path=custom", f"path.file={out}", "scene=blocks"))
    # A valid custom file with its own scene, altitude and heading.
    y = tmp_path / "ok.yaml"
    y.write_text("scene: blocks\naltitude: 3.0\nwaypoints:\n  - [-58.884, -24.554]\n  - [-44.217, -24.554]\n")
    p = resolve_path(make_cfg("path=custom", f"path.file={y}"))
    assert (p.name, p.scene, p.altitude) == ("ok", "blocks", 3.0)


def test_two_workers_record_the_same_data(tmp_path, short_path_csv, short_dataset):
    root = tmp_path / "w2"
    s = record_from_cfg(short_cfg(short_path_csv, root, "dataset.workers=2"), progress=False)
    assert s["config_hash"] == short_dataset.summary["config_hash"]
    pd.testing.assert_frame_equal(pd.read_parquet(root / "data/chunk-000/file-000.parquet"),
                                  pd.read_parquet(short_dataset.root / "data/chunk-000/file-000.parquet"))
    assert (root / "videos").is_dir()


# ---------------------------------------------------------------- console scripts (subprocesses)

def _exe(name):
    exe = BIN / name
    assert exe.is_file(), f"{exe} is not installed (pip install -e .)"
    return str(exe)


@pytest.fixture(scope="module")
def cli(tmp_path_factory, tiny_dataset, short_path_csv):
    """Run every console-script case at once (two cores: the startups overlap); tests read the
    results. The tiny dataset's files are snapshotted around the runs."""
    tmp = tmp_path_factory.mktemp("cli")
    runs = {
        "record": [_exe("vpf-record"), "camera=tiny", "dataset.n_augmented=1", "dataset.n_test=1",
                   f"dataset.root={tmp / 'ds'}", f"hydra.run.dir={tmp / 'run'}"],
        "nope": [_exe("vpf-record"), "path=nope", f"hydra.run.dir={tmp / 'run-nope'}"],
        "nofile": [_exe("vpf-record"), "path=custom", "scene=blocks", f"hydra.run.dir={tmp / 'run-nofile'}"],
        "zero": [_exe("vpf-record"), "camera=tiny", "dataset.n_augmented=0", f"dataset.root={tmp / 'zero'}",
                 f"hydra.run.dir={tmp / 'run-zero'}"],
        "paths": [_exe("vpf-data"), "paths"],
        "info": [_exe("vpf-data"), "info", tiny_dataset.repo_id, "--root", str(tiny_dataset.root)],
        "info-missing": [_exe("vpf-data"), "info", "vpf/none", "--root", str(tmp / "none")],
        "publish": [_exe("vpf-data"), "publish", tiny_dataset.repo_id, "--root", str(tiny_dataset.root)],
    }
    env = os.environ | {"HF_HUB_OFFLINE": "1", "PYTHONUNBUFFERED": "1"}
    before = tree_snapshot(tiny_dataset.root), listing(tiny_dataset.root)
    procs = {k: subprocess.Popen(cmd, cwd=tmp, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for k, cmd in runs.items()}
    results = {}
    for k, p in procs.items():
        out, err = p.communicate(timeout=300)
        results[k] = subprocess.CompletedProcess(runs[k], p.returncode, out, err)
    after = tree_snapshot(tiny_dataset.root), listing(tiny_dataset.root)
    return {"tmp": tmp, "results": results, "before": before, "after": after, "cwd_files": listing(tmp)}


def _error_lines(r):
    return [line for line in r.stderr.splitlines() if "error" in line.lower()]


def test_vpf_record_cli(cli):
    r, tmp = cli["results"]["record"], cli["tmp"]
    assert r.returncode == 0, r.stderr[-3000:]
    last = r.stdout.strip().splitlines()[-1]
    assert last == str(tmp / "run" / "summary.json")
    summary = json.loads((tmp / "run" / "summary.json").read_text())
    assert set(summary) == SUMMARY_KEYS
    assert summary["episodes"] == {"train": 1, "test": 1}
    assert summary["root"] == str(tmp / "ds") and summary["dataset_version"] == "v3.0"
    assert summary["frames"] == sum(summary["frames_per_split"].values()) > 1000
    assert vds.read_vpf_meta(tmp / "ds")["config_hash"] == summary["config_hash"]
    assert (tmp / "run" / ".hydra" / "config.yaml").is_file()


@pytest.mark.parametrize("case, message", [
    ("nofile", "vpf-record: error: path=custom needs path.file=FILE (a .csv or .yaml waypoint file)"),
    ("zero", "vpf-record: error: dataset.n_augmented must be >= 1, got 0"),
    ("info-missing", None),
])
def test_bad_input_gives_one_error_line(cli, case, message):
    r = cli["results"][case]
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "Traceback" not in r.stderr
    lines = _error_lines(r)
    assert len(lines) == 1, r.stderr
    if message:
        assert lines[0] == message
    else:
        assert lines[0] == (f"vpf-data info: error: no dataset at {cli['tmp'] / 'none'} (no meta/info.json); "
                            "record one with vpf-record")
    assert r.stdout.strip() == ""
    if case == "zero":
        assert not (cli["tmp"] / "zero").exists() and not (cli["tmp"] / ".zero.partial").exists()


def test_unknown_path_on_the_command_line(cli):
    """Hydra itself refuses the unknown config option (before vpf code runs): its message names
    the option and lists the choices, without a traceback."""
    r = cli["results"]["nope"]
    assert r.returncode != 0
    assert "Traceback" not in r.stderr
    assert "Could not find 'path/nope'" in r.stderr
    for choice in ("custom", "path1", "path2", "path3", "path4"):
        assert f"\t{choice}\n" in r.stderr


def test_vpf_data_paths(cli):
    r = cli["results"]["paths"]
    assert r.returncode == 0, r.stderr
    paths = json.loads(r.stdout)
    assert [p["name"] for p in paths] == ["path1", "path2", "path3", "path4"]
    for p in paths:
        assert {"name", "scene", "waypoints", "altitude_m", "distance_m", "sum_angle_change_rad"} <= set(p)
        assert p["altitude_m"] == 2.5 and len(p["waypoints"]) >= 2 and len(p["waypoints"][0]) == 2
    assert [p["scene"] for p in paths] == ["blocks", "blocks", "mountains", "mountains"]
    assert paths[0]["distance_m"] == pytest.approx(145.90, rel=0.02)


def test_vpf_data_info(cli, tiny_dataset):
    r = cli["results"]["info"]
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["repo_id"] == tiny_dataset.repo_id and info["episodes"] == 3
    assert info["splits"] == {"train": 2, "test": 1} and info["codebase_version"] == "v3.0"
    assert info["config_hash"] == tiny_dataset.summary["config_hash"]
    assert info["frames"] == tiny_dataset.summary["frames"]


def test_vpf_data_publish_offline_fails_at_once_and_changes_nothing(cli):
    r = cli["results"]["publish"]
    assert r.returncode == 2
    assert _error_lines(r) == ["vpf-data publish: error: cannot publish: HF_HUB_OFFLINE is set; unset it on a machine "
                               "with network access"]
    assert cli["before"][1] == cli["after"][1]
    assert cli["before"][0] == cli["after"][0]


def test_cli_runs_write_only_into_their_run_dirs(cli):
    # Nothing landed in the working directory besides the run dirs and datasets we named.
    top = {p.split(os.sep)[0] for p in cli["cwd_files"]}
    assert top <= {"ds", "run", "run-nope", "run-nofile", "run-zero"}, top


def test_python_m_vpf_data_record_works_too(tmp_path):
    r = subprocess.run([sys.executable, "-m", "vpf_data.record", "--help"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "Powered by Hydra" in r.stdout
