"""Recording benchmark: end-to-end frames/s (render + encode + write) for each scene at the
cpu and paper cameras with 1 and 2 workers, plus the wall time of recording path1 in full.

    .venv/bin/python bench/bench_record.py [--copies 2] [--full-path1]

Short recordings (a few copies of each scene's first reference path) measure rates; --full-path1
records path1 with 16 + 4 copies at the cpu camera (the issue's 5-minute target).
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
from pathlib import Path

from common import write_result

from vpf_data.app import compose_config
from vpf_data.record import record_from_cfg


def run(overrides: list[str]) -> dict:
    tmp = Path(tempfile.mkdtemp(prefix="vpf_bench_rec_"))
    try:
        return record_from_cfg(compose_config(overrides + [f"dataset.root={tmp / 'ds'}"]), progress=False)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--copies", type=int, default=2)
    ap.add_argument("--full-path1", action="store_true")
    args = ap.parse_args()
    rows = []
    for path in ("path1", "path3"):
        for camera in ("cpu", "paper"):
            for workers in (1, 2):
                s = run([f"path={path}", f"camera={camera}", f"dataset.workers={workers}",
                         f"dataset.n_augmented={args.copies}", "dataset.n_test=0"])
                rows.append({"path": path, "scene": "blocks" if path == "path1" else "mountains", "camera": camera,
                             "workers": workers, "frames": s["frames"], "wall_time_s": s["wall_time_s"],
                             "frames_per_second": s["frames_per_second"],
                             "mb_per_1000_frames": round(1000 * s["size_on_disk_mb"] / s["frames"], 2)})
                print(rows[-1], flush=True)
    full = None
    if args.full_path1:
        s = run(["path=path1", "camera=cpu", "dataset.workers=2"])
        full = {k: s[k] for k in ("frames", "episodes", "wall_time_s", "frames_per_second", "size_on_disk_mb")}
        print(full)
    write_result("record", {"copies": args.copies, "rows": rows, "full_path1_cpu": full})


if __name__ == "__main__":
    main()
