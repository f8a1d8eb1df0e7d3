"""What every Hydra app shares: config location, the run directory, summary.json, clean errors.

    @vpf_app("vpf-record")
    def main(cfg) -> dict: ...   # returns the summary; written to <run dir>/summary.json
"""

from __future__ import annotations

import functools
import json
import sys
from pathlib import Path

# Configs ship inside the wheel as the package `vpf_conf` (the repository's conf/ folder).
CONFIG_PATH = "pkg://vpf_conf"
CONFIG_NAME = "vpf"

# Errors that are the user's input, not our bug: one clear line, no traceback.
USER_ERRORS: tuple[type[BaseException], ...] = (ValueError, FileNotFoundError, RuntimeError)


def run_dir() -> Path:
    from hydra.core.hydra_config import HydraConfig

    return Path(HydraConfig.get().runtime.output_dir)


def write_summary(summary: dict, directory: Path | None = None) -> Path:
    directory = directory or run_dir()
    out = directory / "summary.json"
    out.write_text(json.dumps(summary, indent=2, default=str))
    return out


def vpf_app(name: str):
    """Wrap `fn(cfg) -> summary` as a Hydra app that writes and prints summary.json last."""

    def decorate(fn):
        import hydra

        @hydra.main(version_base="1.3", config_path=CONFIG_PATH, config_name=CONFIG_NAME)
        @functools.wraps(fn)
        def task(cfg):
            try:
                summary = fn(cfg)
            except KeyboardInterrupt as exc:
                print(f"{name}: {exc or 'interrupted'}", file=sys.stderr)
                sys.exit(130)
            except USER_ERRORS as exc:
                print(f"{name}: error: {exc}", file=sys.stderr)
                sys.exit(2)
            out = write_summary(summary)
            print(out)
            return summary

        return task

    return decorate


def compose_config(overrides: list[str] | None = None):
    """The config an app would see for these command-line overrides (for scripts and tests)."""
    from hydra import compose, initialize_config_module

    with initialize_config_module(config_module="vpf_conf", version_base="1.3"):
        return compose(config_name=CONFIG_NAME, overrides=list(overrides or []))
