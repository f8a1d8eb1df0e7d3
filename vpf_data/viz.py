"""Show a recorded episode in Rerun: LeRobot's dataset visualiser plus the desired path.

    vpf-data show REPO_ID --episode 0 [--root DIR] [--out DIR]     # writes an .rrd; `rerun FILE`

LeRobot's `visualize_dataset` logs the camera frames, `action` and `state` along `frame_index`.
Into the same recording we add, in 3-D, the desired path (`world/desired_path`,
`world/waypoints`) and the episode's jittered poses (`world/episode_poses`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from vpf_data.dataset import ACTION_KEY, NEXT_WAYPOINT_KEY, STATE_KEY, DatasetError, open_dataset, read_vpf_meta


class OneDimView(torch.utils.data.Dataset):
    """A dataset whose (1,) features come back 1-d: LeRobot returns them as 0-d tensors, which its
    own visualiser cannot iterate (huggingface/lerobot#3415)."""

    def __init__(self, ds):
        self.ds, self.repo_id, self.meta = ds, ds.repo_id, ds.meta

    def __len__(self):
        return len(self.ds)

    def __getitem__(self, i):
        item = self.ds[i]
        return item | {k: torch.atleast_1d(item[k]) for k in (ACTION_KEY, NEXT_WAYPOINT_KEY) if k in item}


def show_episode(repo_id: str, root, episode: int, out_dir) -> Path:
    import rerun as rr
    from lerobot.scripts.lerobot_dataset_viz import visualize_dataset

    ds = open_dataset(repo_id, root)
    if not 0 <= episode < ds.num_episodes:
        raise DatasetError(f"episode {episode} does not exist: the dataset has episodes 0..{ds.num_episodes - 1}")
    meta = read_vpf_meta(ds.root)
    one = open_dataset(repo_id, ds.root, episodes=[episode])
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rrd = visualize_dataset(OneDimView(one), episode_index=episode, mode="local", save=True, output_dir=out_dir)
    # visualize_dataset left its recording open with the file as sink: append the geometry.
    table = one.hf_dataset.with_format(None)
    states = np.asarray(table[STATE_KEY], dtype=np.float32)
    rr.log("world/episode_poses", rr.Points3D(states[:, :3], colors=[(255, 140, 0)], radii=0.08), static=True)
    if meta is not None:
        p = meta["config"]["path"]
        wp = np.asarray(p["waypoints"], dtype=np.float32)
        pts = np.column_stack([wp, np.full(len(wp), p["altitude_m"])])
        rr.log("world/desired_path", rr.LineStrips3D([pts], colors=[(40, 80, 255)]), static=True)
        rr.log("world/waypoints", rr.Points3D(pts, colors=[(40, 80, 255)], radii=0.25), static=True)
    rec = rr.get_global_data_recording()
    rec.flush()
    rr.disconnect()  # closes the file sink; a second rr.save would start the file afresh
    return Path(rrd)
