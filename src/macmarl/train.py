"""``macmarl-train`` / ``python -m macmarl.train``: the Hydra app over ``conf/`` at the repo root.

Examples::

    macmarl-train                                   # ACAC on bp6, paper settings
    macmarl-train env=bp10 algo=acac seed=3 total_timesteps=500000
    macmarl-train experiment=smoke logger=disabled
    macmarl-train env=bp10 seed=3 resume=true       # continue a killed run in its directory
    macmarl-train -m env=bp6,bp8,bp10 seed=0,1,2,3,4

Ctrl-C (or SIGTERM) stops a run at the end of its current iteration with a checkpoint, so
``resume=true`` continues with nothing lost; a second Ctrl-C stops it at once.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from macmarl.config import register_configs

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"

register_configs()


def compose_config(overrides: list[str] | tuple[str, ...] = ()) -> DictConfig:
    """The config ``macmarl-train <overrides>`` would run, for programmatic use.

    >>> cfg = compose_config(["env=bp10", "seed=3"])   # then macmarl.trainer.run_training(cfg, run_dir)
    """
    from hydra import compose, initialize_config_dir

    register_configs()
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=list(overrides))


def run_dir_of(cfg: DictConfig) -> Path:
    """``cfg.run_dir`` when given, else the directory Hydra made for this job."""
    if cfg.run_dir:
        return Path(cfg.run_dir)
    return Path(HydraConfig.get().runtime.output_dir)


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> float:
    from macmarl.interrupt import TrainingInterrupted
    from macmarl.trainer import run_training

    logging.getLogger("macmarl").setLevel(logging.INFO)
    try:
        result = run_training(cfg, run_dir_of(cfg))
    except TrainingInterrupted as stop:
        logging.getLogger("macmarl").warning("%s: %s", run_dir_of(cfg), stop)
        sys.exit(stop.exit_code)
    logging.getLogger("macmarl").info(
        "finished %s: %d iterations, %d timesteps, %.1f s, final eval return %.3f",
        result.run_dir, result.iterations, result.timesteps, result.wall_s, result.final_return)
    return result.final_return


if __name__ == "__main__":
    main()
