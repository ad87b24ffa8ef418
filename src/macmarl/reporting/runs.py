"""Find the run directories below a sweep directory and load each one.

A run directory is what ``macmarl-train`` writes for one (env, algorithm, seed): ``metrics.csv``
(one row per evaluation), ``config.yaml`` (the resolved config), ``status.json`` and
``checkpoints/``. A Hydra job that died before the trainer wrote anything still has Hydra's
``.hydra/`` folder, so that counts as a run directory too: no run of a sweep is dropped
silently. Every run gets one of these statuses:

* ``finished``: ``status.json`` says so (the only status whose curve enters the table);
* ``failed``: ``status.json`` says so (its ``error`` is kept);
* ``interrupted``: stopped by Ctrl-C/SIGTERM after a checkpoint (``resume=true`` continues it);
* ``running``: ``status.json`` says so and a file of the run changed recently;
* ``stale``: says ``running`` but nothing changed for ``stale_after_s`` (probably killed);
* ``no-status``: no ``status.json`` (died before the trainer started, or not a trainer run);
* ``broken``: ``status.json`` or ``config.yaml`` is unreadable, or ``status`` is unknown;
* ``unidentified``: env, algorithm or seed cannot be found in any of the files;
* ``duplicate``: another run of the same (env, algorithm, seed) was used instead;
* ``smoke``: an ``experiment=smoke`` run (a check of an install, not a result): skipped, and
  named as skipped.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from macmarl.reporting.csvio import read_columns

METRICS_FILE = "metrics.csv"
STATUS_FILE = "status.json"
CONFIG_FILE = "config.yaml"
HYDRA_DIR = ".hydra"
RUN_MARKERS = (METRICS_FILE, STATUS_FILE, CONFIG_FILE)

TIMESTEPS = "timesteps"
RETURN_MEAN = "eval/return_mean"
DEFAULT_STALE_AFTER_S = 3600.0

KNOWN_STATUSES = ("running", "finished", "failed", "interrupted")
SMOKE = "smoke"  # the experiment preset, and the status of its runs: checks of an install, never results
# Never used, not even with include_unfinished: no trustworthy identity or data, or not a result.
UNUSABLE_STATUSES = ("broken", "unidentified", "duplicate", SMOKE)


@dataclass(frozen=True)
class Run:
    """One run directory of a sweep, with its identity, status and evaluation metrics."""

    path: Path
    name: str  # path relative to the sweep directory, how the run is named in every listing
    env: str | None
    algo: str | None
    seed: int | None
    status: str
    detail: str = ""  # the error of a failed run, or why a run is not usable
    metrics: dict[str, np.ndarray] = field(default_factory=dict)
    total_timesteps: float | None = None
    notes: tuple[str, ...] = ()

    @property
    def finished(self) -> bool:
        return self.status == "finished"

    @property
    def key(self) -> tuple[str, str]:
        return (str(self.env), str(self.algo))

    @property
    def n_evals(self) -> int:
        return len(self.metrics.get(RETURN_MEAN, ()))

    @property
    def timesteps(self) -> np.ndarray:
        return self.metrics.get(TIMESTEPS, np.zeros(0))

    @property
    def returns(self) -> np.ndarray:
        return self.metrics.get(RETURN_MEAN, np.zeros(0))

    @property
    def stands_for_seed(self) -> bool:
        """False for a run that belongs to no (env, algo, seed) cell: unidentified, superseded or smoke."""
        return self.status not in ("unidentified", "duplicate", SMOKE)

    @property
    def skipped(self) -> bool:
        """A smoke run: not a result, left out of every count and only named as skipped."""
        return self.status == SMOKE

    @property
    def unfinished_with_curve(self) -> bool:
        """Not finished, but identified and with evaluations: comparable where it stands."""
        return not self.finished and self.status not in UNUSABLE_STATUSES and self.n_evals > 0

    def usable(self, include_unfinished: bool = False) -> bool:
        """Whether this run's curve enters the table and the plot."""
        if self.status in UNUSABLE_STATUSES or not self.n_evals:
            return False
        return self.finished or include_unfinished

    def describe(self) -> str:
        """``name: status (detail)``, the line a listing of unusable runs shows."""
        text = f"{self.name}: {self.status}"
        return f"{text} ({self.detail})" if self.detail else text


def _is_run_dir(path: Path) -> bool:
    return any((path / marker).is_file() for marker in RUN_MARKERS) or (path / HYDRA_DIR).is_dir()


def find_run_dirs(sweep_dir: Path) -> list[Path]:
    """Every run directory at or below ``sweep_dir``; the search stops at a run directory."""
    found: list[Path] = []
    for root, dirs, _files in os.walk(sweep_dir):
        here = Path(root)
        if _is_run_dir(here):
            found.append(here)
            dirs[:] = []  # checkpoints/ and other run sub-folders are not runs
            continue
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))  # .submitit/, .hydra/ ...
    return sorted(found)


def _read_yaml(path: Path) -> dict[str, Any]:
    with path.open(encoding="utf-8") as handle:
        data = yaml.safe_load(handle)
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping at the top level")
    return data


def _dig(config: dict[str, Any], dotted: str) -> Any:
    node: Any = config
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _identity_from_config(config: dict[str, Any]) -> dict[str, Any]:
    return {
        "env": _dig(config, "env.name"),
        "algo": _dig(config, "algo.name"),
        "seed": _dig(config, "seed"),
        "total_timesteps": _dig(config, "total_timesteps"),
        "experiment": _dig(config, "experiment"),
    }


def _latest_mtime(path: Path) -> float:
    stamps = [(path / name).stat().st_mtime for name in RUN_MARKERS if (path / name).is_file()]
    return max(stamps, default=path.stat().st_mtime)


def _load_metrics(path: Path, notes: list[str]) -> dict[str, np.ndarray]:
    table = read_columns(
        path,
        required_numeric=(TIMESTEPS, RETURN_MEAN),
        optional_numeric="*",
        tolerate_partial_last_line=True,
    )
    if table.dropped_partial_last_line:
        notes.append("dropped a cut-off last line of metrics.csv")
    metrics = table.numeric
    # The trainer keeps metrics.csv a single history (a resume drops the rows logged after its
    # checkpoint: macmarl.metrics.read_history), so timesteps only grow.
    back = np.flatnonzero(np.diff(metrics[TIMESTEPS]) <= 0)
    if back.size:
        raise ValueError(f"{path}: timesteps do not increase at data row {int(back[0]) + 2}; "
                         "not a metrics.csv that macmarl-train writes")
    return metrics


def _read_config_identities(path: Path) -> tuple[dict[str, dict[str, Any]], str]:
    """Identity fields from ``config.yaml`` and ``.hydra/config.yaml``, and a problem if one is unreadable."""
    found: dict[str, dict[str, Any]] = {}
    problem = ""
    for label, config_path in (("config", path / CONFIG_FILE), ("hydra", path / HYDRA_DIR / CONFIG_FILE)):
        if config_path.is_file():
            try:
                found[label] = _identity_from_config(_read_yaml(config_path))
            except (yaml.YAMLError, ValueError) as exc:
                problem = f"unreadable {config_path.relative_to(path)}: {exc}"
    return found, problem


def _read_status(path: Path) -> tuple[str, str, dict[str, Any]]:
    """(status, detail, identity fields) from ``status.json``; ``no-status`` when it is absent."""
    status_path = path / STATUS_FILE
    if not status_path.is_file():
        return "no-status", "no status.json: the job died before training started, or this is not a trainer run", {}
    try:
        payload = json.loads(status_path.read_text(encoding="utf-8"))
        if not isinstance(payload, dict):
            raise ValueError("expected a JSON object")
    except (json.JSONDecodeError, ValueError) as exc:
        return "broken", f"unreadable status.json: {exc}", {}
    identity = {key: payload.get(key) for key in ("env", "algo", "seed")}
    reported = payload.get("status")
    if reported not in KNOWN_STATUSES:
        return "broken", f"status.json has unknown status {reported!r}", identity
    has_error = reported in ("failed", "interrupted")
    detail = str(payload.get("error") or "no error message recorded") if has_error else ""
    return str(reported), detail, identity


def _running_or_stale(path: Path, *, stale_after_s: float, now: float) -> tuple[str, str]:
    idle_s = now - _latest_mtime(path)
    if idle_s > stale_after_s:
        return "stale", f"says running but nothing changed for {idle_s / 3600:.1f} h; probably killed"
    return "running", f"still running, last update {idle_s / 60:.0f} min ago"


def load_run(path: Path, sweep_dir: Path, *, stale_after_s: float, now: float, include_smoke: bool = False) -> Run:
    """Load one run directory (metrics, identity, status); CSV problems raise ValueError. A smoke run
    gets the status ``smoke`` unless ``include_smoke`` (a check of the report itself on a smoke sweep)."""
    name = path.relative_to(sweep_dir).as_posix() if path != sweep_dir else path.name
    configs, config_problem = _read_config_identities(path)
    status, detail, status_identity = _read_status(path)
    if config_problem:
        status, detail = "broken", config_problem

    # Identity: the trainer's resolved config first, then status.json, then Hydra's own copy.
    identity: dict[str, Any] = {"env": None, "algo": None, "seed": None, "total_timesteps": None, "experiment": None}
    for source in (configs.get("config", {}), status_identity, configs.get("hydra", {})):
        for key, value in source.items():
            if identity.get(key) is None and value is not None:
                identity[key] = value

    notes: list[str] = []
    metrics = _load_metrics(path / METRICS_FILE, notes) if (path / METRICS_FILE).is_file() else {}
    if status == "running":
        status, detail = _running_or_stale(path, stale_after_s=stale_after_s, now=now)
    elif status == "finished" and not len(metrics.get(RETURN_MEAN, ())):
        status, detail = "broken", "finished but metrics.csv has no evaluation rows"

    missing = [key for key in ("env", "algo", "seed") if identity[key] is None]
    seed = identity["seed"]
    if missing:
        status, detail = "unidentified", f"no {', '.join(missing)} in config.yaml, status.json or .hydra/config.yaml"
    elif not isinstance(seed, int) or isinstance(seed, bool):
        status, detail, seed = "unidentified", f"seed {seed!r} is not an integer", None
    if identity["experiment"] == SMOKE and not include_smoke:
        status, detail = SMOKE, "experiment=smoke checks an install; its curve is not a result"
    total = identity["total_timesteps"]
    return Run(
        path=path,
        name=name,
        env=None if identity["env"] is None else str(identity["env"]),
        algo=None if identity["algo"] is None else str(identity["algo"]),
        seed=seed,
        status=status,
        detail=detail,
        metrics=metrics,
        total_timesteps=float(total) if isinstance(total, (int, float)) else None,
        notes=tuple(notes),
    )


def _mark_duplicates(runs: list[Run]) -> list[Run]:
    """Keep one run per (env, algo, seed): the finished one; two finished ones are an error."""
    by_identity: dict[tuple[str, str, int], list[int]] = {}
    for i, run in enumerate(runs):
        if run.stands_for_seed:
            by_identity.setdefault((run.key[0], run.key[1], int(run.seed)), []).append(i)  # type: ignore[arg-type]
    result = list(runs)
    for (env, algo, seed), indices in by_identity.items():
        if len(indices) < 2:
            continue
        finished = [i for i in indices if runs[i].finished]
        if len(finished) > 1:
            names = ", ".join(runs[i].name for i in finished)
            raise ValueError(
                f"env={env} algo={algo} seed={seed} finished in more than one run directory ({names}); "
                "point macmarl-report at a directory holding one copy of each run"
            )
        # The finished run wins; otherwise the most recently changed one stands for the seed.
        winner = finished[0] if finished else max(indices, key=lambda i: _latest_mtime(runs[i].path))
        for i in indices:
            if i != winner:
                result[i] = replace(runs[i], status="duplicate", detail=f"superseded by {runs[winner].name}")
    return result


def load_runs(
    sweep_dir: str | Path,
    *,
    stale_after_s: float = DEFAULT_STALE_AFTER_S,
    now: float | None = None,
    include_smoke: bool = False,
) -> list[Run]:
    """Every run below ``sweep_dir``, sorted by name (smoke runs as ``smoke`` unless ``include_smoke``);
    raises ValueError when there is none."""
    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        raise FileNotFoundError(f"sweep directory {sweep_dir} does not exist or is not a directory")
    if stale_after_s <= 0:
        raise ValueError(f"stale_after_s must be positive, got {stale_after_s!r}")
    paths = find_run_dirs(sweep_dir)
    if not paths:
        raise ValueError(
            f"no run directories found below {sweep_dir} (a run directory holds "
            f"{', '.join(RUN_MARKERS)} or a .hydra/ folder)"
        )
    now = time.time() if now is None else now
    runs = [load_run(p, sweep_dir, stale_after_s=stale_after_s, now=now, include_smoke=include_smoke) for p in paths]
    return _mark_duplicates(runs)
