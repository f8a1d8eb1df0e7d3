"""vpf-eval: fly a trained policy closed-loop on its path and measure how well it follows it.

    vpf-eval path=path1 eval.policy_path=outputs/train/<run>/checkpoint/pretrained_model
    vpf-eval path=path3 eval.policy_path=DIR eval.seeds=[0,1,2] eval.start_jitter=[1.0,0.2]

Writes into its run directory: summary.json (every metric of every rollout and their mean),
metrics.md (a markdown table), flight_<path>_<seed>.png (top-down figure in the paper's style)
and rollout_<path>_<seed>.rrd (a Rerun recording: `rerun FILE`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from vpf_data.app import vpf_app
from vpf_data.camera import OnboardCamera
from vpf_data.config import camera_from_cfg, flight_from_cfg, resolve_path
from vpf_data.scenes import make_scene
from vpf_policy.checkpoint import CheckpointError, load_policy

METRIC_COLUMNS = [
    ("mean_waypoints_min_distance_m", "MWMD (m)"),
    ("mean_cross_track_m", "MCTD (m)"),
    ("max_cross_track_m", "max XTD (m)"),
    ("completion", "completion"),
    ("steps", "steps"),
    ("distance_flown_m", "flown (m)"),
    ("end_reason", "end"),
    ("control_rate_hz", "rate (Hz)"),
]


def markdown_table(rows: list[dict], key_cols=(("path", "path"), ("seed", "seed"))) -> str:
    cols = list(key_cols) + METRIC_COLUMNS
    lines = ["| " + " | ".join(h for _, h in cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        cells = []
        for k, _ in cols:
            v = r.get(k, "")
            cells.append(f"{v:.3f}" if isinstance(v, float) else str(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def mean_metrics(rows: list[dict]) -> dict:
    out = {}
    for k, _ in METRIC_COLUMNS:
        vals = [r[k] for r in rows if isinstance(r.get(k), (int, float)) and not isinstance(r.get(k), bool)]
        if vals:
            out[k] = float(np.mean(vals))
    out["completion_rate"] = float(np.mean([r["end_reason"] == "completed" for r in rows]))
    out["worst_mean_cross_track_m"] = float(max(r["mean_cross_track_m"] for r in rows))
    return out


def check_camera(policy, spec) -> None:
    _, h, w = policy.config.image_shape
    if (h, w) != (spec.height, spec.width):
        raise CheckpointError(f"the checkpoint was trained on {w}x{h} frames but the camera is "
                              f"{spec.width}x{spec.height}; pass the camera it was trained with (e.g. camera=...)")


def evaluate_from_cfg(cfg, out_dir: Path, policy_path=None, progress: bool = True) -> dict:
    from vpf_data.plots import save_path_map
    from vpf_policy.rerun_log import RolloutLogger
    from vpf_policy.rollout import policy_fn_from, rollout

    e = cfg.eval
    policy_path = policy_path or e.policy_path
    if not policy_path:
        raise CheckpointError("no policy: pass eval.policy_path=DIR (a pretrained_model folder or a vpf-train run)")
    path = resolve_path(cfg)
    spec = camera_from_cfg(cfg)
    policy, pre, post = load_policy(policy_path)
    check_camera(policy, spec)
    camera = OnboardCamera(make_scene(path.scene, int(cfg.scene.seed)), spec)
    map_view = camera.render_map(768) if e.rerun.save or e.rerun.spawn or e.rerun.serve else None
    flight = flight_from_cfg(cfg, max_turn=None if e.max_turn is None else float(e.max_turn))
    fn = policy_fn_from(policy, pre, post)
    rows, files = [], []
    for seed in list(e.seeds):
        rng = np.random.default_rng([int(cfg.seed), int(seed)])
        lateral_j, heading_j = (float(v) for v in e.start_jitter)
        along, lateral = (float(v) for v in e.start_offset)
        lateral += rng.uniform(-lateral_j, lateral_j) if lateral_j > 0 else 0.0
        heading = float(e.start_heading_offset) + (rng.uniform(-heading_j, heading_j) if heading_j > 0 else 0.0)
        tag = f"{path.name}_{seed}"
        rrd = out_dir / f"rollout_{tag}.rrd"
        logger = (RolloutLogger(path, map_view, rrd if e.rerun.save else None, spawn=bool(e.rerun.spawn),
                                serve=bool(e.rerun.serve), log_every=5)
                  if (e.rerun.save or e.rerun.spawn or e.rerun.serve) else None)
        res = rollout(fn, path, camera, flight, start_offset=(along, lateral), start_heading_offset=heading,
                      budget_factor=float(e.budget_factor), lost_distance=float(e.lost_distance), logger=logger)
        if logger is not None:
            logger.close()
        fig = save_path_map(path, out_dir / f"flight_{tag}.png", flown=[res.states[:, :2]], labels=["flown"],
                            title=f"{path.name} ({path.scene}): MWMD {res.metrics['mean_waypoints_min_distance_m']:.2f} m, "
                                  f"MCTD {res.metrics['mean_cross_track_m']:.2f} m, {res.end_reason}",
                            scene_seed=int(cfg.scene.seed))
        np.savez_compressed(out_dir / f"rollout_{tag}.npz", states=res.states, predictions=res.predictions,
                            labels=res.labels)
        row = {"path": path.name, "scene": path.scene, "seed": int(seed), "start_lateral_m": lateral,
               "start_heading_offset_rad": heading, **res.metrics,
               "figure": str(fig), "rrd": str(rrd) if e.rerun.save else None}
        rows.append(row)
        if progress:
            print(f"{path.name} seed {seed}: MWMD {row['mean_waypoints_min_distance_m']:.3f} m, "
                  f"MCTD {row['mean_cross_track_m']:.3f} m, {row['end_reason']}, "
                  f"{row['steps']} steps at {row['control_rate_hz']:.1f} Hz")
    table = markdown_table(rows)
    (out_dir / "metrics.md").write_text(table)
    return {"path": path.name, "scene": path.scene, "policy_path": str(policy_path), "camera": cfg.camera.name,
            "rollouts": rows, "mean": mean_metrics(rows), "table": str(out_dir / "metrics.md")}


@vpf_app("vpf-eval")
def main(cfg) -> dict:
    from vpf_data.app import run_dir

    out = run_dir()
    summary = evaluate_from_cfg(cfg, out)
    print(Path(summary["table"]).read_text())
    return summary


if __name__ == "__main__":
    main()
