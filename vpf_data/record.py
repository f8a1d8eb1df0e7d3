"""vpf-record: fly a path's augmented copies in its scene and write a LeRobot dataset.

    vpf-record path=path1 camera=cpu
    vpf-record path=custom path.file=my_path.csv scene=blocks dataset.n_augmented=8 dataset.workers=2

Writes <run dir>/summary.json (repo id, root, episodes, frames, rates, config hash).
"""

from __future__ import annotations

from pathlib import Path as FilePath

from vpf_data.app import vpf_app
from vpf_data.config import (camera_from_cfg, config_hash, dataset_identity, default_repo_id, flight_from_cfg,
                             jitter_from_cfg, resolve_path)


def dataset_location(cfg) -> tuple[str, FilePath]:
    """(repo_id, root) that a config records to."""
    from vpf_data.dataset import default_root

    repo_id = cfg.dataset.repo_id or default_repo_id(cfg)
    root = FilePath(cfg.dataset.root).expanduser() if cfg.dataset.root else default_root(repo_id)
    return repo_id, root


def expert_max_turn(cfg) -> float | None:
    m = cfg.flight.get("expert_max_turn")
    if m is not None and not float(m) > 0:
        raise ValueError(f"flight.expert_max_turn must be > 0 rad (or null), got {m}")
    return None if m is None else float(m)


def record_from_cfg(cfg, progress: bool = True) -> dict:
    from vpf_data.dataset import record

    path = resolve_path(cfg)  # validates the path against its scene before anything renders
    ident = dataset_identity(cfg)
    repo_id, root = dataset_location(cfg)
    d = cfg.dataset
    return record(
        path, int(cfg.scene.seed), camera_from_cfg(cfg), repo_id, root, seed=int(cfg.seed),
        n_augmented=int(d.n_augmented), n_test=int(d.n_test), fps=int(d.fps), video=bool(d.video),
        vcodec=str(d.vcodec), workers=int(d.workers), overwrite=bool(d.overwrite),
        jitter=jitter_from_cfg(cfg), flight=flight_from_cfg(cfg, max_turn=expert_max_turn(cfg)),
        provenance={"config": ident, "config_hash": config_hash(ident)}, progress=progress,
    )


@vpf_app("vpf-record")
def main(cfg) -> dict:
    return record_from_cfg(cfg)


if __name__ == "__main__":
    main()
