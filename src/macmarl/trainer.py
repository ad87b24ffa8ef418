"""The training loop (spec 1.1): collect, update, target sync, evaluate, log, checkpoint.

:func:`run_training` is what the Hydra app calls; it takes a resolved config (a DictConfig
of :class:`~macmarl.config.ExperimentConfig`) and a run directory. ``make_core`` lets tests
and users pass their own env cores (``lambda num_envs: VecEnvCore``).
"""

from __future__ import annotations

import json
import logging
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from macmarl.algorithms import build_learner
from macmarl.buffer import build_batch
from macmarl.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from macmarl.interrupt import StopOnSignal, TrainingInterrupted
from macmarl.metrics import MetricsCSV, Progress, WandbLogger, write_status
from macmarl.runner import Runner
from macmarl_envs.core import VecEnvCore

log = logging.getLogger("macmarl")

RUN_FILES = ("metrics.csv", "status.json", "checkpoints", "config.yaml")
EVAL_SEED_OFFSET = 1_000_003  # evaluation copies draw from generators disjoint from training copies


class SimulatedKill(RuntimeError):
    """Raised by the ``kill_after_iterations`` test hook."""


@dataclass
class TrainResult:
    run_dir: Path
    iterations: int
    timesteps: int
    env_steps: int
    wall_s: float
    final_return: float


def linear_schedule(x: float, start: float, end: float, over: float) -> float:
    return start + min(x / over, 1.0) * (end - start) if over > 0 else end


def _value(x: Any) -> Any:
    return getattr(x, "value", x)


def default_core_factory(cfg: DictConfig) -> Callable[[int], VecEnvCore]:
    import macmarl_envs

    def make(num_envs: int) -> VecEnvCore:
        return macmarl_envs.make_vec(cfg.env.name, num_envs=num_envs, max_cycles=cfg.env.max_len,
                                     **OmegaConf.to_container(cfg.env.kwargs))

    return make


def prepare_run_dir(run_dir: Path, resume: bool, overwrite: bool) -> bool:
    """Create ``run_dir``; returns whether to resume. Refuses to clobber earlier work."""
    run_dir.mkdir(parents=True, exist_ok=True)
    existing = [name for name in RUN_FILES if (run_dir / name).exists()]
    ckpt = run_dir / "checkpoints" / "last.pt"
    if resume:
        if ckpt.exists():
            return True
        if _last_status(run_dir).get("status") == "finished":
            raise FileExistsError(f"{run_dir} is marked finished but has no checkpoint ({ckpt} missing); "
                                  "refusing to touch it: use overwrite=true to start again")
        # Killed before its first checkpoint (e.g. a preempted Slurm job): nothing finished is lost
        # by starting again, and the same seed reproduces the rows it had written.
        if existing:
            log.warning("%s has no checkpoint yet; resume=true starts the run from the beginning", run_dir)
        overwrite = True
    if existing and not overwrite:
        raise FileExistsError(f"run directory {run_dir} already holds {existing}; pass resume=true to continue "
                              "it, overwrite=true to replace it, or choose another run_dir/seed")
    for name in existing:
        path = run_dir / name
        shutil.rmtree(path) if path.is_dir() else path.unlink()
    return False


def _checkpoint_meta(cfg: DictConfig, core: VecEnvCore) -> dict[str, Any]:
    return {
        "env": cfg.env.name, "algo": cfg.algo.name, "seed": int(cfg.seed),
        "n_agents": core.n_agents, "obs_dim": core.obs_dim, "n_actions": core.n_actions,
        "algo_config": OmegaConf.to_container(cfg.algo, resolve=True, enum_to_str=True),
        "env_config": OmegaConf.to_container(cfg.env, resolve=True, enum_to_str=True),
        "train_shape": {k: _value(cfg.train[k]) for k in ("n_env", "train_freq", "collection", "eval_freq",
                                                           "eval_num_epi")},
    }


def _setup_torch(cfg: DictConfig) -> None:
    torch.set_num_threads(int(cfg.train.torch_threads))
    if cfg.train.deterministic:
        torch.use_deterministic_algorithms(True)
    torch.manual_seed(int(cfg.seed))


def run_training(cfg: DictConfig, run_dir: str | Path, make_core: Callable[[int], VecEnvCore] | None = None,
                 kill_after_iterations: int | None = None) -> TrainResult:
    """Train one (env, algo, seed) run into ``run_dir`` (see the module docstring)."""
    run_dir = Path(run_dir)
    resume = prepare_run_dir(run_dir, bool(cfg.resume), bool(cfg.overwrite))
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    env_name, algo_name, seed = cfg.env.name, cfg.algo.name, int(cfg.seed)
    write_status(run_dir, "running", env_name, algo_name, seed, 0, 0.0)
    try:
        return _train(cfg, run_dir, resume, make_core or default_core_factory(cfg), kill_after_iterations)
    except SimulatedKill:
        raise
    except TrainingInterrupted as exc:
        write_status(run_dir, "interrupted", env_name, algo_name, seed, exc.timesteps,
                     _last_status(run_dir).get("wall_s", 0.0), str(exc))
        raise
    except BaseException as exc:
        last = _last_status(run_dir)
        write_status(run_dir, "failed", env_name, algo_name, seed, last.get("timesteps", 0), last.get("wall_s", 0.0),
                     f"{type(exc).__name__}: {exc}")
        raise


def _last_status(run_dir: Path) -> dict[str, Any]:
    """The progress recorded in ``status.json`` (updated at every evaluation), or ``{}``."""
    try:
        return json.loads((run_dir / "status.json").read_text())
    except (OSError, ValueError):
        return {}


def _train(cfg: DictConfig, run_dir: Path, resume: bool, make_core: Callable[[int], VecEnvCore],
           kill_after: int | None) -> TrainResult:
    _setup_torch(cfg)
    tc, ac = cfg.train, cfg.algo
    eval_every = int(tc.eval_freq) - int(tc.eval_freq) % int(tc.train_freq)
    if eval_every <= 0:
        raise ValueError(f"train.eval_freq={tc.eval_freq} must be >= train.train_freq={tc.train_freq}")
    seed = int(cfg.seed)
    gamma = float(cfg.env.gamma)
    train_core, eval_core = make_core(int(tc.n_env)), make_core(int(tc.n_env))
    if train_core.max_cycles > int(cfg.env.max_len):
        raise ValueError(f"env core truncates at {train_core.max_cycles} steps, above env.max_len={cfg.env.max_len}")
    train_core.reset(seed=seed)
    eval_core.reset(seed=seed + EVAL_SEED_OFFSET)
    learner = build_learner(ac, train_core.n_agents, train_core.obs_dim, train_core.n_actions,
                            int(cfg.env.max_len), gamma)
    runner = Runner(train_core, learner.actor, np.random.default_rng(seed), gamma, _value(tc.collection))
    evaluator = Runner(eval_core, learner.actor, np.random.default_rng(seed + EVAL_SEED_OFFSET), gamma,
                       "faithful", record=False)
    meta = _checkpoint_meta(cfg, train_core)
    ckpt_path = run_dir / "checkpoints" / "last.pt"
    counters = {"iteration": 0, "epi_count": 0, "counted_steps": 0, "timesteps": 0, "env_steps": 0,
                "episodes": 0, "wall_s": 0.0, "metric_rows": 0, "last_return": float("nan")}
    last_stats: dict[str, float] = {}
    if resume:
        data = load_checkpoint(ckpt_path, meta)
        learner.load_state_dict(data["learner"])
        runner.load_state_dict(data["runner"])
        evaluator.load_state_dict(data["evaluator"])
        torch.set_rng_state(data["torch_rng"])
        counters.update(data["counters"])
        last_stats = data["last_stats"]
        log.info("resumed %s at iteration %d (timesteps %d)", run_dir, counters["iteration"], counters["timesteps"])
    metrics = MetricsCSV(run_dir / "metrics.csv", keep_rows=counters["metric_rows"] if resume else None)
    label = f"{cfg.env.name}/{cfg.algo.name}/seed{seed}"
    progress = Progress(_value(cfg.logger.progress), int(cfg.total_timesteps), int(counters["timesteps"]), label)
    wandb = WandbLogger(_value(cfg.logger.wandb_mode), cfg.logger.wandb_project, cfg.logger.wandb_group, label,
                        run_dir, OmegaConf.to_container(cfg, resolve=True, enum_to_str=True))
    start = time.perf_counter()
    wall0 = counters["wall_s"]

    def save() -> None:
        counters["wall_s"] = wall0 + time.perf_counter() - start
        counters["metric_rows"] = metrics.rows
        save_checkpoint(ckpt_path, {
            "meta": meta, "learner": learner.state_dict(), "runner": runner.state_dict(),
            "evaluator": evaluator.state_dict(), "torch_rng": torch.get_rng_state(),
            "counters": dict(counters), "last_stats": last_stats,
        })

    max_it = int(tc.max_iterations)
    stop = StopOnSignal().install()
    try:
        while counters["timesteps"] < int(cfg.total_timesteps) and (max_it <= 0 or counters["iteration"] < max_it):
            eps = linear_schedule(counters["epi_count"], ac.eps_start, ac.eps_end, ac.eps_stable_at)
            got = runner.collect(int(tc.train_freq), eps)
            counters["counted_steps"] += got.counted_steps
            counters["env_steps"] += got.executed_steps
            counters["episodes"] += got.completed
            batch = build_batch(got.episodes, gamma)
            last_stats = learner.update(batch, eps)
            counters["epi_count"] += int(tc.train_freq)
            counters["iteration"] += 1
            if counters["epi_count"] % int(ac.c_target_update_freq) == 0:
                learner.sync_target()
            if counters["epi_count"] % eval_every == 0:
                counters["timesteps"] = counters["counted_steps"]
                res = evaluator.evaluate(int(tc.eval_num_epi))
                wall = wall0 + time.perf_counter() - start
                row = {
                    "timesteps": counters["timesteps"], "env_steps": counters["env_steps"],
                    "episodes": counters["episodes"], "iteration": counters["iteration"],
                    "eval/return_mean": float(res.returns.mean()), "eval/return_std": float(res.returns.std()),
                    "eval/disc_return_mean": float(res.disc_returns.mean()), "eval/episodes": int(res.returns.size),
                    **{f"losses/{k}": last_stats.get(k, float("nan"))
                       for k in ("value_loss", "policy_loss", "entropy", "approx_kl", "clipfrac")},
                    "charts/epsilon": eps, "time/sps": counters["env_steps"] / max(wall, 1e-9), "time/wall_s": wall,
                }
                counters["last_return"] = row["eval/return_mean"]
                metrics.append(row)
                wandb.log(row)
                progress.update(row)
                write_status(run_dir, "running", cfg.env.name, cfg.algo.name, seed, counters["timesteps"], wall)
            if int(tc.checkpoint_every) > 0 and counters["iteration"] % int(tc.checkpoint_every) == 0:
                save()
            if kill_after is not None and counters["iteration"] >= kill_after:
                raise SimulatedKill(f"simulated kill after iteration {counters['iteration']}")
            if stop.requested:
                save()
                raise TrainingInterrupted(stop.signum, counters["timesteps"])
        save()
    finally:
        stop.restore()
        metrics.close()
        progress.close()
        wandb.close()
    wall = counters["wall_s"]
    write_status(run_dir, "finished", cfg.env.name, cfg.algo.name, seed, counters["timesteps"], wall)
    return TrainResult(run_dir, counters["iteration"], counters["timesteps"], counters["env_steps"], wall,
                       counters["last_return"])
