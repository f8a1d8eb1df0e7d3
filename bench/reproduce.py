"""Reproduce the paper's tables on our worlds: a resumable harness over the real pipeline.

    .venv/bin/python bench/reproduce.py table1
    .venv/bin/python bench/reproduce.py table2 --configs default,vgg16_random --paths path1,path2,path3,path4
    .venv/bin/python bench/reproduce.py fig4 --configs default,vgg16_random
    .venv/bin/python bench/reproduce.py robustness --configs default --seeds 5
    .venv/bin/python bench/reproduce.py report          # bench/results/reproduce/tables.md

Every job calls the same functions as `vpf-run` / `vpf-eval` (record -> train -> eval) and writes
bench/results/reproduce/<job>.json, keyed by the hash of its resolved config; a job whose result
exists is skipped, so the harness can be completed across several sittings. `--camera tiny`
and small `--epochs` / `--copies` make a smoke run (the tests use that).
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

from common import RESULTS, write_result

from vpf_data.app import compose_config
from vpf_data.config import config_hash
from vpf_data.paths import REFERENCE_PATHS

OUT = RESULTS / "reproduce"
WORK = Path(__file__).resolve().parent / ".runs"
PAPER = {  # ../shared/reference/paper_results.json, Table 1 and Table 2
    "path1": {"train_images": 6824, "distance_m": 145.90, "sac": 5.00, "mwmd": 5.20, "mctd": 5.41},
    "path2": {"train_images": 19490, "distance_m": 239.39, "sac": 4.48, "mwmd": 4.85, "mctd": 3.70},
    "path3": {"train_images": 20993, "distance_m": 267.22, "sac": 4.23, "mwmd": 0.56, "mctd": 0.69},
    "path4": {"train_images": 32364, "distance_m": 412.61, "sac": 6.63, "mwmd": 1.14, "mctd": 1.72},
}
PAPER_FIG4_MSE = {1: 0.0122, 4: 0.0121, 8: 0.0116, 16: 0.01009}


def base_overrides(args, path: str, config: str) -> list[str]:
    ov = [f"path={path}", f"policy={config}", f"camera={args.camera}", "dataset.workers=2",
          f"train.output_dir={WORK / 'train'}", f"train.epochs={args.epochs}",
          f"train.lr_step_epochs={max(1, args.epochs // 4)}"]
    if args.copies is not None:
        ov += [f"dataset.n_augmented={args.copies}", f"dataset.n_test={max(1, args.copies // 4)}"]
    return ov + list(args.extra or [])


def job(name: str, overrides: list[str], fn):
    """Run fn(cfg, out_dir) unless bench/results/reproduce/<name>-<hash>.json exists."""
    from omegaconf import OmegaConf

    cfg = compose_config(overrides)
    key = config_hash(OmegaConf.to_container(cfg, resolve=True))[:10]
    out_file = OUT / f"{name}-{key}.json"
    if out_file.is_file():
        print(f"[skip] {out_file.name}")
        return json.loads(out_file.read_text())
    eval_dir = WORK / "eval" / f"{name}-{key}"
    shutil.rmtree(eval_dir, ignore_errors=True)
    eval_dir.mkdir(parents=True)
    result = {"job": name, "overrides": overrides, "config_hash": key, **fn(cfg, eval_dir)}
    OUT.mkdir(parents=True, exist_ok=True)
    out_file.write_text(json.dumps(result, indent=2, default=str))
    print(f"[done] {out_file}")
    return result


def _run(cfg, out):
    from vpf_policy.run import run_from_cfg

    s = run_from_cfg(cfg, out, progress=True)
    rec, tr, ev = s["stages"]["record"], s["stages"]["train"], s["stages"]["eval"]
    return {"metrics": s["metrics"], "rollout": ev["rollouts"][0], "train": {
        k: tr.get(k) for k in ("final_train_mse", "final_test_mse", "best_test_mse", "mean_epoch_seconds",
                               "epochs", "dataset", "checkpoint", "feature_cache", "wall_time_s")},
        "record": {k: rec.get(k) for k in ("frames", "frames_per_split", "wall_time_s", "frames_per_second",
                                           "size_on_disk_mb", "skipped")},
        "wall_time_s": s["wall_time_s"]}


def cmd_table1(args):
    rows = []
    for name, p in REFERENCE_PATHS.items():
        rows.append({"path": name, "scene": p.scene, "distance_m": round(p.distance, 2),
                     "sum_angle_change_rad": round(p.sum_angle_change, 3), "n_waypoints": len(p.waypoints),
                     "paper": PAPER[name]})
    write_result("reproduce/table1", {"rows": rows})


def cmd_table2(args):
    for config in args.configs.split(","):
        for path in args.paths.split(","):
            job(f"table2_{config}{args.tag}_{path}_{args.camera}", base_overrides(args, path, config), _run)


def cmd_fig4(args):
    for config in args.configs.split(","):
        for n in (1, 4, 8, 16):
            if args.copies is not None and n > args.copies:
                continue
            job(f"fig4_{config}_n{n}_{args.camera}",
                base_overrides(args, "path1", config) + [f"train.train_episodes={n}"], _run)


def cmd_robustness(args):
    def fn(cfg, out):
        from vpf_policy.evaluate import evaluate_from_cfg
        from vpf_policy.run import work_dir

        ckpt = work_dir(cfg) / "checkpoint" / "pretrained_model"
        if not ckpt.is_dir():
            _run(cfg, out)  # train it first (same config as table2)
        s = evaluate_from_cfg(cfg, out, policy_path=ckpt)
        return {"mean": s["mean"], "rollouts": s["rollouts"]}

    for config in args.configs.split(","):
        for path in args.paths.split(","):
            ov = base_overrides(args, path, config) + [f"eval.seeds=[{','.join(str(s) for s in range(args.seeds))}]",
                                                      "eval.start_jitter=[1.0,0.2]", "eval.rerun.save=false"]
            job(f"robust_{config}{args.tag}_{path}_{args.camera}", ov, fn)


def cmd_report(args):
    """Collect the results into markdown tables (pasted into BENCHMARKS.md)."""
    rows = [json.loads(f.read_text()) for f in sorted(OUT.glob("*.json")) if f.name != "table1.json"]
    lines = ["## Table 2 (closed loop)", "",
             "| config | path | MWMD (m) | paper | MCTD (m) | paper | completion | end | test MSE (rad²) | train frames |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["job"].startswith("table2_"):
            _, config, path, camera = r["job"].split("_", 3)
            ro, tr = r["rollout"], r["train"]
            lines.append(f"| {config} ({camera}) | {path} | {ro['mean_waypoints_min_distance_m']:.2f} | {PAPER[path]['mwmd']} | "
                         f"{ro['mean_cross_track_m']:.2f} | {PAPER[path]['mctd']} | {ro['completion']:.2f} | "
                         f"{ro['end_reason']} | {tr['final_test_mse']:.4f} | {tr['dataset']['train_frames']} |")
    lines += ["", "## Figure 4 (path1, n augmented copies)", "",
              "| config | n | test MSE (rad²) | paper | MWMD (m) | MCTD (m) | end |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["job"].startswith("fig4_"):
            parts = r["job"].split("_")
            n = int([p for p in parts if p.startswith("n") and p[1:].isdigit()][0][1:])
            ro = r["rollout"]
            lines.append(f"| {parts[1]} | {n} | {r['train']['final_test_mse']:.4f} | {PAPER_FIG4_MSE[n]} | "
                         f"{ro['mean_waypoints_min_distance_m']:.2f} | {ro['mean_cross_track_m']:.2f} | {ro['end_reason']} |")
    lines += ["", "## Robustness (perturbed starts: lateral U[-1,1] m, heading U[-0.2,0.2] rad)", "",
              "| config | path | rollouts | mean MCTD (m) | worst MCTD (m) | completion rate |", "|---|---|---|---|---|---|"]
    for r in rows:
        if r["job"].startswith("robust_"):
            _, config, path, _ = r["job"].split("_", 3)
            m = r["mean"]
            lines.append(f"| {config} | {path} | {len(r['rollouts'])} | {m['mean_cross_track_m']:.2f} | "
                         f"{m['worst_mean_cross_track_m']:.2f} | {m['completion_rate']:.2f} |")
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "tables.md").write_text("\n".join(lines) + "\n")
    print(OUT / "tables.md")


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("command", choices=["table1", "table2", "fig4", "robustness", "report"])
    ap.add_argument("--configs", default="default")
    ap.add_argument("--paths", default="path1,path2,path3,path4")
    ap.add_argument("--camera", default="cpu")
    ap.add_argument("--epochs", type=int, default=100)
    ap.add_argument("--copies", type=int, default=None, help="augmented copies (default: the paper's 16)")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--tag", default="", help="suffix for the config name in job names (with --extra)")
    ap.add_argument("--extra", nargs="*", default=[], help="more Hydra overrides, e.g. dataset.video=false")
    args = ap.parse_args(argv)
    globals()[f"cmd_{args.command}"](args)


if __name__ == "__main__":
    main()
