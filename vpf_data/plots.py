"""Top-down figures in the paper's style: the scene's map, the desired waypoints as blue dots,
the start as a red dot, and flown paths as lines.

    vpf-data maps --out docs/
    from vpf_data.plots import save_path_map; save_path_map(path, "map.png", flown=[xy])
"""

from __future__ import annotations

from pathlib import Path as FilePath

import numpy as np


def save_path_map(path, out, flown: list[np.ndarray] | None = None, labels: list[str] | None = None,
                  title: str | None = None, scene_seed: int = 0, size: int = 768) -> FilePath:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from vpf_data.camera import get_camera

    view = get_camera(path.scene, "tiny", scene_seed).render_map(size)
    wp, pad = path.waypoints, 12.0
    xlim = (wp[:, 0].min() - pad, wp[:, 0].max() + pad)
    ylim = (wp[:, 1].min() - pad, wp[:, 1].max() + pad)
    aspect = (ylim[1] - ylim[0]) / (xlim[1] - xlim[0])
    fig, ax = plt.subplots(figsize=(8, max(3.5, 8 * aspect + 0.8)), dpi=110)
    ax.imshow(view.image, extent=view.axis_extent, origin="upper")
    colors = ["#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2"]
    for k, xy in enumerate(flown or []):
        xy = np.asarray(xy)
        ax.plot(xy[:, 0], xy[:, 1], "-", color=colors[k % len(colors)], lw=1.6,
                label=(labels[k] if labels else "flown"))
    ax.plot(wp[:, 0], wp[:, 1], "o", color="#1f4fff", ms=3.5, label="desired waypoints")
    ax.plot(wp[0, 0], wp[0, 1], "o", color="red", ms=8, label="start")
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"{path.name} in {path.scene}: {path.distance:.1f} m, "
                          f"Sum of Angle Change {path.sum_angle_change:.2f} rad")
    ax.legend(loc="upper right", fontsize=8, framealpha=0.85)
    fig.tight_layout()
    out = FilePath(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
