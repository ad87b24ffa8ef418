"""Run-directory outputs: ``metrics.csv`` (one flushed row per evaluation), ``status.json``,
optional wandb, and console progress (tqdm bar on a TTY, plain log lines otherwise)."""

from __future__ import annotations

import csv
import logging
import os
import re
import sys
import time
from functools import lru_cache
from pathlib import Path
from typing import Any, Sequence

from macmarl.atomic import atomic_open, atomic_write_json
from macmarl.provenance import code_version
from macmarl.rundir import RunRefused

log = logging.getLogger("macmarl")

METRIC_COLUMNS = (
    "timesteps", "env_steps", "episodes", "iteration",
    "eval/return_mean", "eval/return_std", "eval/disc_return_mean", "eval/episodes",
    "losses/value_loss", "losses/policy_loss", "losses/entropy", "losses/approx_kl", "losses/clipfrac",
    "charts/epsilon", "time/sps", "time/wall_s",
)


def write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    atomic_write_json(path, data)


def write_status(run_dir: Path, status: str, env: str, algo: str, seed: int, timesteps: int, wall_s: float,
                 error: str | None = None) -> None:
    write_json_atomic(run_dir / "status.json", {
        "status": status, "env": env, "algo": algo, "seed": seed, "timesteps": int(timesteps),
        "wall_s": round(float(wall_s), 3), "error": error, "code": _process_code(),
    })


@lru_cache(maxsize=1)
def _process_code() -> str:
    """The code version of this process (what ``status.json`` records: the code that trained the run)."""
    return code_version()


def read_metrics(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def read_history(path: Path, keep_rows: int) -> list[dict[str, str]]:
    """The first ``keep_rows`` rows of a resumed run's ``metrics.csv``: those its checkpoint had written.

    Rows after them were logged after the checkpoint, by the part of the run that the resume
    repeats; the resumed run writes them again. Fewer rows than ``keep_rows`` is refused.
    """
    rows = read_metrics(path) if keep_rows and path.exists() else []
    if len(rows) < keep_rows:
        raise RunRefused(f"{path} has {len(rows)} rows but the run's checkpoint had written {keep_rows}: the run "
                         "directory is inconsistent; refusing to resume (overwrite=true starts the run again)")
    return rows[:keep_rows]


class MetricsCSV:
    """Writes ``metrics.csv`` anew with the rows of ``history`` (see :func:`read_history`), then appends.

    Every row is also kept in memory, so a file replaced or removed under the running run (``git
    stash`` or ``git checkout`` of a tracked results directory, a sync tool) is written again whole,
    with every row, at the next append, instead of the rows going on into the unlinked old file.
    """

    def __init__(self, path: Path, history: Sequence[dict[str, str]] = ()):
        self.path = path
        self._rows: list[dict[str, Any]] = [dict(row) for row in history]
        self._open_anew()

    @property
    def rows(self) -> int:
        return len(self._rows)

    def _open_anew(self) -> None:
        with atomic_open(self.path, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=METRIC_COLUMNS, restval="")
            writer.writeheader()
            writer.writerows(self._rows)
        self._file = open(self.path, "a", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=METRIC_COLUMNS, restval="")

    def _still_ours(self) -> bool:
        """Whether ``path`` is still the file this writer appends to, with nothing cut from it."""
        try:
            on_disk = os.stat(self.path)
        except FileNotFoundError:
            return False
        mine = os.fstat(self._file.fileno())
        return (on_disk.st_dev, on_disk.st_ino) == (mine.st_dev, mine.st_ino) and on_disk.st_size == self._file.tell()

    def append(self, row: dict[str, Any]) -> None:
        missing = set(METRIC_COLUMNS) - set(row)
        if missing:
            raise ValueError(f"metrics row lacks columns {sorted(missing)}")
        self._rows.append({k: row[k] for k in METRIC_COLUMNS})
        if self._still_ours():
            self._writer.writerow(self._rows[-1])
            self._file.flush()
        else:
            self._file.close()
            self._open_anew()

    def close(self) -> None:
        self._file.close()


class Progress:
    """Console progress at each evaluation: a tqdm bar on an interactive terminal (or ``mode="bar"``),
    log lines otherwise (``"none"``: nothing).

    The rate and the time left are measured from the first evaluation this process logs, so
    start-up (imports, JIT compilation) and a resumed run's earlier work do not skew them; the
    first evaluation has no estimate yet (``eta ?``). The bar shows that one rate; a run that
    ends past its total (it stops at an evaluation) fills the bar to its real count.
    """

    def __init__(self, mode: str, total: int, initial: int, label: str):
        self.mode = mode if mode != "auto" else ("bar" if sys.stderr.isatty() else "lines")
        self.label = label
        self.total = int(total)
        self._first: tuple[float, int] | None = None  # (time, timesteps) of the first evaluation seen
        self._bar = None
        if self.mode == "bar":
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, initial=int(initial), desc=label, dynamic_ncols=True,
                             bar_format="{desc} {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} [{elapsed}{postfix}]")

    def update(self, row: dict[str, Any]) -> None:
        timesteps, ret = int(row["timesteps"]), row["eval/return_mean"]
        if self._first is None:
            self._first = (time.monotonic(), timesteps)
        if self._bar is not None:
            rate = self.rate(timesteps)
            self._bar.total = max(self.total, timesteps)
            self._bar.n = timesteps
            self._bar.set_postfix_str(f"return {ret:.2f}, {'?' if rate is None else f'{rate:.0f}'} steps/s, "
                                      f"eta {self.eta(timesteps)}", refresh=True)
        elif self.mode == "lines":
            log.info("%s it %d timesteps %d/%d return %.3f (disc %.3f) eps %.3f sps %.0f eta %s", self.label,
                     row["iteration"], timesteps, self.total, ret, row["eval/disc_return_mean"],
                     row["charts/epsilon"], row["time/sps"], self.eta(timesteps))

    def rate(self, timesteps: int) -> float | None:
        """Timesteps per second since the first evaluation; ``None`` before there is a measured interval."""
        if self._first is None:
            return None
        t0, done0 = self._first
        elapsed = time.monotonic() - t0
        return (timesteps - done0) / elapsed if elapsed > 0 and timesteps > done0 else None

    def eta(self, timesteps: int) -> str:
        """Time left at the measured rate, as ``1h02m`` or ``7m``; ``?`` while there is no rate."""
        rate = self.rate(timesteps)
        if rate is None:
            return "?"
        hours, minutes = divmod(int(round(max(0, self.total - timesteps) / rate / 60)), 60)
        return f"{hours}h{minutes:02d}m" if hours else f"{minutes}m"

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def _reinit(version: str) -> bool | str:
    """wandb's value for "a new run per init, ending the previous one": a string since 0.19.10, whose
    boolean form warns of its deprecation on every run."""
    numbers = tuple(int(part) for part in re.findall(r"\d+", version)[:3])
    return "finish_previous" if numbers >= (0, 19, 10) else True


class WandbLogger:
    """Thin wandb wrapper; ``mode="disabled"`` never imports wandb, and a failing init only warns."""

    def __init__(self, mode: str, project: str, group: str, name: str, run_dir: Path, config: dict[str, Any]):
        self.run = None
        if mode == "disabled":
            return
        try:
            import wandb

            self.run = wandb.init(project=project, group=group or None, name=name, dir=str(run_dir), mode=mode,
                                  config=config, reinit=_reinit(wandb.__version__))
        except Exception as exc:  # noqa: BLE001 - logging must never stop training
            log.warning("wandb disabled: %s", exc)

    def log(self, row: dict[str, Any]) -> None:
        if self.run is not None:
            self.run.log(row, step=int(row["timesteps"]))

    def close(self) -> None:
        if self.run is not None:
            self.run.finish()
