"""``macmarl-train`` / ``python -m macmarl.train``: the Hydra app over ``conf/`` at the repo root.

Examples::

    macmarl-train                                   # ACAC on bp6, paper settings
    macmarl-train env=bp10 algo=acac seed=3 total_timesteps=500000
    macmarl-train experiment=smoke                  # seconds; writes runs/smoke/acac/bp6/seed0
    macmarl-train env=bp10 seed=3 resume=true       # continue a killed run in its directory
    macmarl-train -m env=bp6,bp8,bp10 seed=0,1,2,3,4

A run writes everything into its own directory, ``runs/<algo>/<env>/seed<k>`` or ``run_dir=...``
(a sweep's job: ``multirun/<date>/<algo>/<env>/seed<k>``), and only once the trainer has
accepted the start: Hydra's ``.hydra/`` files and ``train.log`` included. A refused start
(a run already there, a corrupt or mismatched checkpoint, a bad value) prints one line and
exits 1, leaving every file as it was (in a sweep, Hydra names the job first);
``HYDRA_FULL_ERROR=1`` shows the whole traceback instead.
Ctrl-C (or SIGTERM) stops a run at the end of its current iteration with a checkpoint, so
``resume=true`` continues with nothing lost; a second Ctrl-C stops it at once.
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from hydra.errors import CompactHydraException
from omegaconf import DictConfig, OmegaConf

from macmarl.config import register_configs

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"
LOG_FORMAT = "[%(asctime)s][%(name)s][%(levelname)s] - %(message)s"  # Hydra's own


def _either(value: Any, fallback: Any) -> Any:
    return value if value not in (None, "") else fallback


def _episodes_in(total_timesteps: int, max_len: int, fraction: float) -> int:
    return max(1, int(float(fraction) * int(total_timesteps) / int(max_len)))


def register_resolvers() -> None:
    """The config's resolvers (idempotent).

    ``${macmarl.either:a,b}``: ``a`` unless it is empty, else ``b`` (the run directory);
    ``${macmarl.episodes_in:total_timesteps,max_len,fraction}``: how many episodes of
    ``max_len`` micro-steps ``fraction`` of the budget holds (a schedule that spans a fraction
    of the run, whatever its length).
    """
    for name, resolver in (("macmarl.either", _either), ("macmarl.episodes_in", _episodes_in)):
        if not OmegaConf.has_resolver(name):
            OmegaConf.register_new_resolver(name, resolver)


register_configs()
register_resolvers()


class StartRefused(CompactHydraException):
    """A sweep job's refused start, which Hydra prints as its message alone, without a traceback."""


def compose_config(overrides: list[str] | tuple[str, ...] = ()) -> DictConfig:
    """The config ``macmarl-train <overrides>`` would run, for programmatic use.

    >>> cfg = compose_config(["env=bp10", "seed=3"])   # then macmarl.trainer.run_training(cfg, run_dir)
    """
    from hydra import compose, initialize_config_dir

    register_configs()
    register_resolvers()
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=list(overrides))


def run_dir_of(cfg: DictConfig) -> Path:
    """``cfg.run_dir`` when given, else the directory Hydra made for this job."""
    if cfg.run_dir:
        return Path(cfg.run_dir)
    return Path(HydraConfig.get().runtime.output_dir)


class HydraRunFiles:
    """Writes what Hydra would have written into a run directory: ``.hydra/`` and ``train.log``.

    ``conf/config.yaml`` turns Hydra's own writing off (``hydra.output_subdir: null``, a console-only
    job logging), because Hydra writes before the task starts, into directories that may hold
    another run; the trainer calls this once it has accepted the start.
    """

    def __init__(self, cfg: DictConfig):
        self.cfg = cfg
        self.handler: logging.Handler | None = None

    def __call__(self, run_dir: Path) -> None:
        hydra_dir = run_dir / ".hydra"
        hydra_dir.mkdir(parents=True, exist_ok=True)
        hydra_cfg = HydraConfig.instance().cfg
        (hydra_dir / "config.yaml").write_text(OmegaConf.to_yaml(self.cfg))
        (hydra_dir / "hydra.yaml").write_text(OmegaConf.to_yaml(hydra_cfg))
        (hydra_dir / "overrides.yaml").write_text(OmegaConf.to_yaml(hydra_cfg.hydra.overrides.task))
        self.handler = logging.FileHandler(run_dir / "train.log")
        self.handler.setFormatter(logging.Formatter(LOG_FORMAT))
        logging.getLogger().addHandler(self.handler)

    def close(self) -> None:
        if self.handler is not None:
            logging.getLogger().removeHandler(self.handler)
            self.handler.close()
            self.handler = None


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> float:
    from macmarl.interrupt import TrainingInterrupted
    from macmarl.rundir import RunRefused
    from macmarl.trainer import run_training

    log = logging.getLogger("macmarl")
    log.setLevel(logging.INFO)
    run_dir = run_dir_of(cfg)
    files = HydraRunFiles(cfg)
    try:
        result = run_training(cfg, run_dir, on_start=files)
        log.info("finished %s: %d iterations, %d timesteps, %.1f s, final eval return %.3f",
                 result.run_dir, result.iterations, result.timesteps, result.wall_s, result.final_return)
        return result.final_return
    except RunRefused as refused:
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        if HydraConfig.get().mode == RunMode.RUN:
            print(f"macmarl-train: {refused}", file=sys.stderr)
            sys.exit(1)
        raise StartRefused(f"macmarl-train: {refused}") from None  # a sweep's job: Hydra names it, then this line
    except TrainingInterrupted as stop:
        log.warning("%s: %s", run_dir, stop)
        sys.exit(stop.exit_code)
    except KeyboardInterrupt:
        log.warning("%s: stopped at once by a second Ctrl-C; resume=true continues from the last checkpoint", run_dir)
        sys.exit(130)
    finally:
        files.close()


if __name__ == "__main__":
    main()
