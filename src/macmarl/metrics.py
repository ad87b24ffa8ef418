"""Run-directory outputs: ``metrics.csv`` (one flushed row per evaluation), ``status.json``,
optional wandb, and console progress (tqdm bar on a TTY, plain log lines otherwise)."""

from __future__ import annotations

import csv
import json
import logging
import os
import sys
import time
from pathlib import Path
from typing import Any

log = logging.getLogger("macmarl")

METRIC_COLUMNS = (
    "timesteps", "env_steps", "episodes", "iteration",
    "eval/return_mean", "eval/return_std", "eval/disc_return_mean", "eval/episodes",
    "losses/value_loss", "losses/policy_loss", "losses/entropy", "losses/approx_kl", "losses/clipfrac",
    "charts/epsilon", "time/sps", "time/wall_s",
)


def write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2))
    os.replace(tmp, path)


def write_status(run_dir: Path, status: str, env: str, algo: str, seed: int, timesteps: int, wall_s: float,
                 error: str | None = None) -> None:
    write_json_atomic(run_dir / "status.json", {
        "status": status, "env": env, "algo": algo, "seed": seed, "timesteps": int(timesteps),
        "wall_s": round(float(wall_s), 3), "error": error,
    })


def read_metrics(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


class MetricsCSV:
    """Appends rows to ``metrics.csv``; on resume keeps only the first ``keep_rows`` rows."""

    def __init__(self, path: Path, keep_rows: int | None = None):
        self.path = path
        rows = []
        if keep_rows is not None and path.exists():
            rows = read_metrics(path)
            if len(rows) < keep_rows:
                raise RuntimeError(f"{path} has {len(rows)} rows but the checkpoint expects {keep_rows}; "
                                   "the run directory is inconsistent")
            rows = rows[:keep_rows]
        self.rows = len(rows)
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=METRIC_COLUMNS)
            writer.writeheader()
            writer.writerows(rows)
        os.replace(tmp, path)
        self._file = open(path, "a", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=METRIC_COLUMNS)

    def append(self, row: dict[str, Any]) -> None:
        missing = set(METRIC_COLUMNS) - set(row)
        if missing:
            raise ValueError(f"metrics row lacks columns {sorted(missing)}")
        self._writer.writerow({k: row[k] for k in METRIC_COLUMNS})
        self._file.flush()
        self.rows += 1

    def close(self) -> None:
        self._file.close()


class Progress:
    """tqdm bar on an interactive terminal (or ``mode="bar"``), log lines otherwise."""

    def __init__(self, mode: str, total: int, initial: int, label: str):
        self.mode = mode if mode != "auto" else ("bar" if sys.stderr.isatty() else "lines")
        self.label = label
        self.total, self.initial, self._start = int(total), int(initial), time.monotonic()
        self._bar = None
        if self.mode == "bar":
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=initial, unit="step", desc=label, dynamic_ncols=True)

    def update(self, row: dict[str, Any]) -> None:
        ret = row["eval/return_mean"]
        if self._bar is not None:
            self._bar.n = min(int(row["timesteps"]), self._bar.total)
            self._bar.set_postfix(ret=f"{ret:.2f}", sps=f"{row['time/sps']:.0f}", refresh=True)
        elif self.mode == "lines":
            log.info("%s it %d timesteps %d/%d return %.3f (disc %.3f) eps %.3f sps %.0f eta %s", self.label,
                     row["iteration"], row["timesteps"], self.total, ret, row["eval/disc_return_mean"],
                     row["charts/epsilon"], row["time/sps"], self.eta(int(row["timesteps"])))

    def eta(self, timesteps: int) -> str:
        """Time left at this process's pace so far (a resumed run counts from its resume), as ``1h02m``."""
        done, elapsed = timesteps - self.initial, time.monotonic() - self._start
        if done <= 0 or elapsed <= 0:
            return "?"
        left_s = max(0, self.total - timesteps) * elapsed / done
        hours, minutes = divmod(int(round(left_s / 60)), 60)
        return f"{hours}h{minutes:02d}m" if hours else f"{minutes}m"

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


class WandbLogger:
    """Thin wandb wrapper; ``mode="disabled"`` never imports wandb, and a failing init only warns."""

    def __init__(self, mode: str, project: str, group: str, name: str, run_dir: Path, config: dict[str, Any]):
        self.run = None
        if mode == "disabled":
            return
        try:
            import wandb

            self.run = wandb.init(project=project, group=group or None, name=name, dir=str(run_dir), mode=mode,
                                  config=config, reinit=True)
        except Exception as exc:  # noqa: BLE001 - logging must never stop training
            log.warning("wandb disabled: %s", exc)

    def log(self, row: dict[str, Any]) -> None:
        if self.run is not None:
            self.run.log(row, step=int(row["timesteps"]))

    def close(self) -> None:
        if self.run is not None:
            self.run.finish()
