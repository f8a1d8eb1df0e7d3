"""Reproduce the paper's tables on our worlds: a resumable harness over the real pipeline.

    .venv/bin/python bench/reproduce.py table1
    .venv/bin/python bench/reproduce.py table2 --configs default,vgg16_random --paths path1,path2,path3,path4
    .venv/bin/python bench/reproduce.py table2 --configs default --tag=-wide-smooth --extra augment=wide_smooth
    .venv/bin/python bench/reproduce.py fig4 --configs default,vgg16_random
    .venv/bin/python bench/reproduce.py robustness --configs default --seeds 5
    .venv/bin/python bench/reproduce.py report          # bench/results/reproduce/tables.md, targets.json

`bash bench/run_all.sh` runs what BENCHMARKS.md reports, in order. `--extra` takes Hydra overrides
(here the training-data recipe, conf/augment/) and `--tag` names the variant in the job name.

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

OUT = RESULTS / "reproduce"  # --out: one JSON per job, and tables.md
WORK = Path(__file__).resolve().parent / ".runs"  # --work: checkpoints and eval outputs (gitignored)
PATHS = ("path1", "path2", "path3", "path4")
PAPER = {  # ../shared/reference/paper_results.json, Table 1 and Table 2
    "path1": {"train_images": 6824, "distance_m": 145.90, "sac": 5.00, "mwmd": 5.20, "mctd": 5.41},
    "path2": {"train_images": 19490, "distance_m": 239.39, "sac": 4.48, "mwmd": 4.85, "mctd": 3.70},
    "path3": {"train_images": 20993, "distance_m": 267.22, "sac": 4.23, "mwmd": 0.56, "mctd": 0.69},
    "path4": {"train_images": 32364, "distance_m": 412.61, "sac": 6.63, "mwmd": 1.14, "mctd": 1.72},
}
PAPER_FIG4_MSE = {1: 0.0122, 4: 0.0121, 8: 0.0116, 16: 0.01009}


def base_overrides(args, path: str, config: str) -> list[str]:
    ov = [f"path={path}", f"policy={config}", f"camera={args.camera}", f"dataset.workers={args.workers}",
          f"train.output_dir={WORK / 'train'}", f"train.epochs={args.epochs}",
          f"train.lr_step_epochs={max(1, args.epochs // 4)}"]
    if args.copies is not None:
        ov += [f"dataset.n_augmented={args.copies}", f"dataset.n_test={max(1, args.copies // 4)}"]
    return ov + list(args.extra or [])


def job(name: str, overrides: list[str], fn, **fields):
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
    result = {"job": name, **fields, "overrides": overrides, "config_hash": key, **fn(cfg, eval_dir)}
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
            job(f"table2_{config}{args.tag}_{path}_{args.camera}", base_overrides(args, path, config), _run,
                config=config + args.tag, path=path, camera=args.camera)


def cmd_fig4(args):
    for config in args.configs.split(","):
        for n in (1, 4, 8, 16):
            if args.copies is not None and n > args.copies:
                continue
            job(f"fig4_{config}{args.tag}_n{n}_{args.camera}",
                base_overrides(args, "path1", config) + [f"train.train_episodes={n}"], _run,
                config=config + args.tag, path="path1", camera=args.camera, copies=n)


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
            job(f"robust_{config}{args.tag}_{path}_{args.camera}", ov, fn,
                config=config + args.tag, path=path, camera=args.camera)


def _fields(r: dict) -> dict:
    """config / path / camera of a result (older results only have them inside the job name)."""
    if "config" in r:
        return r
    head, path, camera = r["job"].rsplit("_", 2)  # "<kind>_<config><tag>_<path>_<camera>"
    kind, config = head.split("_", 1)
    out = {"config": config, "path": path, "camera": camera}
    if kind == "fig4":  # "fig4_<config>_n<N>_<camera>": the path is always path1
        out = {"config": config, "path": "path1", "camera": camera, "copies": int(path[1:])}
    return r | out


def _order(r):
    return (r["config"], r["camera"], r.get("copies", 0), r["path"])


def cmd_report(args):
    """Collect the results into markdown tables (pasted into BENCHMARKS.md), with the targets checked."""
    rows = sorted((_fields(json.loads(f.read_text())) for f in OUT.glob("*.json")
                   if f.name not in ("table1.json", "targets.json")), key=_order)
    table2 = [r for r in rows if r["job"].startswith("table2_")]
    lines = ["## Table 2 (closed loop)", "",
             "| config | path | MWMD (m) | paper | MCTD (m) | paper | completion | end | test MSE (rad²) | train frames | run (s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    targets = {}
    for (config, camera) in dict.fromkeys((r["config"], r["camera"]) for r in table2):
        group = [r for r in table2 if (r["config"], r["camera"]) == (config, camera)]
        for r in group:
            ro, tr, p = r["rollout"], r["train"], PAPER[r["path"]] if r["path"] in PAPER else {}
            lines.append(f"| {config} ({camera}) | {r['path']} | {ro['mean_waypoints_min_distance_m']:.2f} | "
                         f"{p.get('mwmd', '')} | {ro['mean_cross_track_m']:.2f} | {p.get('mctd', '')} | "
                         f"{ro['completion']:.2f} | {ro['end_reason']} | {tr['final_test_mse']:.4f} | "
                         f"{tr['dataset']['train_frames']} | {r['wall_time_s']:.0f} |")
        if len(group) > 1:
            mw = sum(r["rollout"]["mean_waypoints_min_distance_m"] for r in group) / len(group)
            mc = sum(r["rollout"]["mean_cross_track_m"] for r in group) / len(group)
            names = [r["path"] for r in group]
            paper_mw, paper_mc = (f"{sum(PAPER[n][k] for n in names) / len(names):.2f}" if set(names) <= set(PAPER)
                                  else "" for k in ("mwmd", "mctd"))
            done = sum(r["rollout"]["end_reason"] == "completed" for r in group)
            lines.append(f"| **{config} ({camera}): average over {', '.join(names)}** | | **{mw:.2f}** | {paper_mw} | "
                         f"**{mc:.2f}** | {paper_mc} | {done}/{len(group)} completed | | | | |")
        if {r["path"] for r in group} >= set(PATHS):
            by = {r["path"]: r["rollout"] for r in group}
            mctd = [by[p]["mean_cross_track_m"] for p in PATHS]
            targets[f"{config} ({camera})"] = {
                "every path completed": all(by[p]["end_reason"] == "completed" for p in PATHS),
                "both metrics below the paper's on every path": all(
                    by[p]["mean_waypoints_min_distance_m"] < PAPER[p]["mwmd"] and by[p]["mean_cross_track_m"] < PAPER[p]["mctd"]
                    for p in PATHS),
                "average MCTD <= 0.5 m": sum(mctd) / len(mctd) <= 0.5,
                "MCTD <= 1.0 m on each path": max(mctd) <= 1.0,
            }
    lines += ["", "## Speed (per table2 job: record, feature extraction, head training, closed loop, whole job)", "",
              "| config | path | frames | record (s) | record (frames/s) | features (s) | features (img/s) | "
              "epoch (s, cached) | control rate (Hz) | run (s) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in table2:
        rec, tr, ro = r["record"], r["train"], r["rollout"]
        fc = tr.get("feature_cache") or {}
        feat = (f"{fc['seconds']:.0f} | {fc['images_per_second']:.0f}" if fc.get("cache") == "miss"
                else f"({fc.get('cache', 'n/a')}) | ")
        recs = ("(reused) | " if rec.get("skipped") else f"{rec['wall_time_s']:.0f} | {rec['frames_per_second']:.0f}")
        lines.append(f"| {r['config']} | {r['path']} | {rec.get('frames') or tr['dataset']['train_frames'] + tr['dataset']['test_frames']} | "
                     f"{recs} | {feat} | {tr['mean_epoch_seconds']:.2f} | {ro['control_rate_hz']:.1f} | {r['wall_time_s']:.0f} |")
    lines += ["", "## Figure 4 (path1, n augmented copies)", "",
              "| config | n | test MSE (rad²) | paper | MWMD (m) | MCTD (m) | completion | end |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["job"].startswith("fig4_"):
            ro, n = r["rollout"], r["copies"]
            lines.append(f"| {r['config']} | {n} | {r['train']['final_test_mse']:.4f} | {PAPER_FIG4_MSE[n]} | "
                         f"{ro['mean_waypoints_min_distance_m']:.2f} | {ro['mean_cross_track_m']:.2f} | "
                         f"{ro['completion']:.2f} | {ro['end_reason']} |")
    lines += ["", "## Robustness (perturbed starts: lateral U[-1,1] m, heading U[-0.2,0.2] rad)", "",
              "| config | path | rollouts | mean MCTD (m) | worst MCTD (m) | mean MWMD (m) | completion rate | ends |",
              "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["job"].startswith("robust_"):
            m, ends = r["mean"], ", ".join(ro["end_reason"] for ro in r["rollouts"])
            lines.append(f"| {r['config']} | {r['path']} | {len(r['rollouts'])} | {m['mean_cross_track_m']:.2f} | "
                         f"{m['worst_mean_cross_track_m']:.2f} | {m['mean_waypoints_min_distance_m']:.2f} | "
                         f"{m['completion_rate']:.2f} | {ends} |")
    if targets:
        lines += ["", "## Targets (configs run on all four reference paths)", "",
                  "| config | " + " | ".join(next(iter(targets.values()))) + " |",
                  "|---|" + "---|" * len(next(iter(targets.values())))]
        for config, t in targets.items():
            lines.append(f"| {config} | " + " | ".join("met" if v else "**missed**" for v in t.values()) + " |")
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "tables.md").write_text("\n".join(lines) + "\n")
    (OUT / "targets.json").write_text(json.dumps(targets, indent=2))
    print(OUT / "tables.md")


def main(argv=None):
    global OUT, WORK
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
    ap.add_argument("--workers", type=int, default=2, help="rendering processes while recording")
    ap.add_argument("--out", type=Path, default=OUT, help="where the result JSON files go")
    ap.add_argument("--work", type=Path, default=WORK, help="where checkpoints and eval outputs go")
    args = ap.parse_args(argv)
    OUT, WORK = args.out, args.work
    globals()[f"cmd_{args.command}"](args)


if __name__ == "__main__":
    main()
