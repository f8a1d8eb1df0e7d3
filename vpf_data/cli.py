"""vpf-data: look at paths and datasets, and publish datasets.

    vpf-data paths                                   # registered paths as JSON
    vpf-data maps --out docs/                        # top-down maps of the reference paths
    vpf-data info REPO_ID [--root DIR]               # episodes, frames, splits, version, hash, size
    vpf-data publish REPO_ID [--root DIR] [--private] [--branch B]
    vpf-data show REPO_ID [--root DIR] [--episode N] [--out DIR]   # episode + path as a Rerun .rrd
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path as FilePath


def cmd_paths(args) -> None:
    from vpf_data.paths import REFERENCE_PATHS

    print(json.dumps([p.to_dict() for p in REFERENCE_PATHS.values()], indent=2))


def cmd_maps(args) -> None:
    from vpf_data.plots import save_path_map
    from vpf_data.paths import REFERENCE_PATHS

    out = FilePath(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for p in REFERENCE_PATHS.values():
        print(save_path_map(p, out / f"map_{p.name}.png"))


def cmd_info(args) -> None:
    from vpf_data.dataset import dataset_info

    print(json.dumps(dataset_info(args.repo_id, args.root), indent=2))


def cmd_publish(args) -> None:
    from vpf_data.dataset import publish

    url = publish(args.repo_id, args.root, private=args.private, branch=args.branch)
    print(url)


def cmd_show(args) -> None:
    from vpf_data.viz import show_episode

    rrd = show_episode(args.repo_id, args.root, args.episode, args.out)
    print(f"{rrd}  (open it with: rerun {rrd})")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="vpf-data", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("paths", help="print the registered paths as JSON").set_defaults(fn=cmd_paths)
    p = sub.add_parser("maps", help="render top-down maps of the reference paths")
    p.add_argument("--out", default="docs")
    p.set_defaults(fn=cmd_maps)
    for name, fn, helptext in (("info", cmd_info, "describe a recorded dataset"),
                               ("publish", cmd_publish, "push a dataset to the Hugging Face Hub"),
                               ("show", cmd_show, "write a Rerun recording of one episode beside its path")):
        p = sub.add_parser(name, help=helptext)
        p.add_argument("repo_id")
        p.add_argument("--root", default=None, help="dataset folder (default: LeRobot's home for REPO_ID)")
        if name == "publish":
            p.add_argument("--private", action="store_true")
            p.add_argument("--branch", default=None)
        if name == "show":
            p.add_argument("--episode", type=int, default=0)
            p.add_argument("--out", default="outputs/show")
        p.set_defaults(fn=fn)
    args = parser.parse_args(argv)
    if args.command in ("info", "publish", "show") and args.root is None:
        from vpf_data.dataset import default_root

        args.root = str(default_root(args.repo_id))
    try:
        args.fn(args)
    except (ValueError, RuntimeError, OSError) as exc:
        print(f"vpf-data {args.command}: error: {exc}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
