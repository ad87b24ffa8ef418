"""The training loop (spec 1.1): collect, update, target sync, evaluate, log, checkpoint.

:func:`run_training` is what the Hydra app calls; it takes a resolved config (a DictConfig
of :class:`~macmarl.config.ExperimentConfig`) and a run directory. ``make_core`` lets tests
and users pass their own env cores (``lambda num_envs: VecEnvCore``). A start is checked
whole before anything is written (see :func:`run_training`); the run directory's rules are in
:mod:`macmarl.rundir`.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from macmarl.algorithms import build_learner
from macmarl.algorithms.precision import (cuda_rng_states, resolve_device, set_cuda_rng_states,
                                          use_deterministic_algorithms)
from macmarl.atomic import atomic_write
from macmarl.buffer import build_batch
from macmarl.checkpoint import (CheckpointError, config_differences, load_file, read_checkpoint, save_checkpoint,
                                saved_config)
from macmarl.config import ExperimentConfig, plain_config, validate_config
from macmarl.exploration import StateNoveltyBonus
from macmarl.interrupt import StopOnSignal, TrainingInterrupted
from macmarl.metrics import METRIC_COLUMNS, MetricsCSV, Progress, WandbLogger, read_history, read_metrics, write_status
from macmarl.policy import actor_checkpoint
from macmarl.rundir import CHECKPOINT, RunLock, RunRefused, clear_run_files, plan_start, read_status
from macmarl.runner import Runner
from macmarl_envs.core import VecEnvCore

log = logging.getLogger("macmarl")

EVAL_SEED_OFFSET = 1_000_003  # evaluation copies draw from generators disjoint from training copies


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
    """Cores of the env ``cfg.env.name``, or of the PettingZoo env that ``cfg.env.entry_point`` builds."""
    import macmarl_envs

    kwargs = OmegaConf.to_container(cfg.env.kwargs)
    if cfg.env.get("entry_point"):
        from functools import partial

        from macmarl_envs.adapter import ParallelEnvCore

        factory = partial(load_entry_point(cfg.env.entry_point), **kwargs)
        return lambda num_envs: ParallelEnvCore(factory, num_envs, max_cycles=int(cfg.env.max_len))

    def make(num_envs: int) -> VecEnvCore:
        return macmarl_envs.make_vec(cfg.env.name, num_envs=num_envs, max_cycles=cfg.env.max_len, **kwargs)

    return make


def load_entry_point(spec: str) -> Callable[..., Any]:
    """The callable named by ``"package.module:function"``; a clear error for a bad name."""
    import importlib

    module_name, sep, attr = spec.partition(":")
    if not sep or not module_name or not attr:
        raise ValueError(f"env.entry_point={spec!r} must look like 'package.module:function'")
    try:
        target = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"env.entry_point={spec!r} cannot be loaded: {exc}") from exc
    if not callable(target):
        raise ValueError(f"env.entry_point={spec!r} is not callable")
    return target


def _checkpoint_meta(cfg: DictConfig, core: VecEnvCore) -> dict[str, Any]:
    return {
        "env": cfg.env.name, "algo": cfg.algo.name, "seed": int(cfg.seed),
        "n_agents": core.n_agents, "obs_dim": core.obs_dim, "n_actions": core.n_actions,
        "algo_config": plain_config(cfg.algo),
        "env_config": plain_config(cfg.env),
        "train_shape": {k: _value(cfg.train[k]) for k in ("n_env", "train_freq", "collection", "eval_freq",
                                                           "eval_num_epi")},
    }


def _setup_torch(cfg: DictConfig) -> None:
    torch.set_num_threads(int(cfg.train.torch_threads))
    if cfg.train.deterministic:
        use_deterministic_algorithms(resolve_device(cfg.train.device))
    torch.manual_seed(int(cfg.seed))


def _budget_left(cfg: DictConfig, counters: dict[str, Any]) -> bool:
    """Whether the run has training left: below ``total_timesteps`` and ``train.max_iterations``."""
    max_it = int(cfg.train.max_iterations)
    return counters["timesteps"] < int(cfg.total_timesteps) and (max_it <= 0 or counters["iteration"] < max_it)


@lru_cache(maxsize=1)
def _schema_defaults() -> dict[str, Any]:
    return plain_config(OmegaConf.structured(ExperimentConfig))


def _resume_checkpoint(cfg: DictConfig, run_dir: Path) -> dict[str, Any]:
    """The run's checkpoint, refused when unreadable or written with settings ``cfg`` does not share."""
    path = run_dir / CHECKPOINT
    data = read_checkpoint(path)
    diffs = config_differences(saved_config(data), plain_config(cfg), _schema_defaults())
    if diffs:
        raise CheckpointError(f"checkpoint {path} was written with other settings ({'; '.join(diffs)}); resume with "
                              "the run's own settings, or start a new run (another run_dir or seed, or overwrite=true)")
    return data


def _finished_result(run_dir: Path, data: dict[str, Any] | None) -> TrainResult:
    """The result of a finished run, from its checkpoint or, lacking one, its last metrics row."""
    if data is not None:
        c = data["counters"]
        return TrainResult(run_dir, c["iteration"], c["timesteps"], c["env_steps"], c["wall_s"], c["last_return"])
    status = read_status(run_dir)
    rows = read_metrics(run_dir / "metrics.csv") if (run_dir / "metrics.csv").is_file() else []
    last = rows[-1] if rows else {}
    return TrainResult(run_dir, int(last.get("iteration", 0)), int(status.get("timesteps", 0)),
                       int(last.get("env_steps", 0)), float(status.get("wall_s", 0.0)),
                       float(last.get("eval/return_mean", "nan")))


def _load_run_state(data: dict[str, Any], path: Path, meta: dict[str, Any], learner: Any, runner: Runner,
                    evaluator: Runner) -> None:
    """Load a checkpoint's networks, runner and random states; :class:`CheckpointError` when they do not fit."""
    saved = data.get("meta", {})
    diffs = [f"{k}: checkpoint {saved.get(k)}, env core {meta[k]}" for k in ("n_agents", "obs_dim", "n_actions")
             if saved.get(k) != meta[k]]
    if diffs:
        raise CheckpointError(f"checkpoint {path} was written for another env ({'; '.join(diffs)})")
    try:
        learner.load_state_dict(data["learner"])
        runner.load_state_dict(data["runner"])
        evaluator.load_state_dict(data["evaluator"])
        torch.set_rng_state(data["torch_rng"])
        set_cuda_rng_states(data.get("cuda_rng", []))  # the dropout masks of a CUDA learner
    except (KeyError, RuntimeError, TypeError, ValueError) as exc:
        reason = (str(exc).strip().splitlines() or [""])[0]
        raise CheckpointError(f"checkpoint {path} does not fit this run ({type(exc).__name__}: {reason})") from exc


def run_training(cfg: DictConfig, run_dir: str | Path, make_core: Callable[[int], VecEnvCore] | None = None, *,
                 on_start: Callable[[Path], None] | None = None,
                 after_iteration: Callable[[dict[str, Any]], None] | None = None) -> TrainResult:
    """Train one (env, algo, seed) run into ``run_dir``; ``resume=true`` continues it from its checkpoint.

    Everything is checked before anything is written: the config
    (:func:`~macmarl.config.validate_config`), that no other process runs the directory (its
    :class:`~macmarl.rundir.RunLock`, held to the end of the run), the run directory
    (:func:`~macmarl.rundir.plan_start`), the checkpoint (readable, written with the same
    settings), the config, the env cores and the learner. A refused start raises
    :class:`~macmarl.rundir.RunRefused` (a bad value: its ``ValueError`` as the cause) and
    leaves every file of the run as it was (and creates none). Resuming a finished run whose
    budget is spent changes nothing and returns its result; one without a checkpoint, asked
    for more, is refused. ``on_start(run_dir)`` is called once the start is
    accepted (the app writes Hydra's files there); ``after_iteration(counters)`` after each
    iteration and its checkpoint, if any (an exception it raises ends the run like a crash).
    """
    run_dir = Path(run_dir)
    try:
        validate_config(cfg)
    except ValueError as exc:
        raise RunRefused(str(exc)) from exc
    with RunLock(run_dir):
        return _start(cfg, run_dir, make_core, on_start, after_iteration)


def _start(cfg: DictConfig, run_dir: Path, make_core: Callable[[int], VecEnvCore] | None,
           on_start: Callable[[Path], None] | None,
           after_iteration: Callable[[dict[str, Any]], None] | None) -> TrainResult:
    """:func:`run_training` once it holds the run directory's lock."""
    plan = plan_start(run_dir, bool(cfg.resume), bool(cfg.overwrite))
    data = _resume_checkpoint(cfg, run_dir) if plan.resume else None
    if plan.finished and (data is None or not _budget_left(cfg, data["counters"])):
        result = _finished_result(run_dir, data)
        if data is None and _budget_left(cfg, {"timesteps": result.timesteps, "iteration": result.iterations}):
            raise RunRefused(
                f"run directory {run_dir} holds a finished run ({result.timesteps} timesteps) without its checkpoint "
                f"({CHECKPOINT}), so resume=true cannot train it further: overwrite=true trains it again from step 0 "
                f"to total_timesteps={int(cfg.total_timesteps)}, or choose another run_dir or seed")
        log.info("%s is already finished (%d timesteps): nothing to do%s", run_dir, result.timesteps,
                 "; raise total_timesteps to train it further" if data is not None else "")
        return result
    env_name, algo_name, seed = cfg.env.name, cfg.algo.name, int(cfg.seed)
    started = False

    def begin() -> None:
        """The start is accepted: replace what it replaces, then write the run's first files."""
        nonlocal started
        started = True
        clear_run_files(run_dir, plan.clear)
        run_dir.mkdir(parents=True, exist_ok=True)
        if on_start is not None:
            on_start(run_dir)
        atomic_write(run_dir / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True))
        done = data["counters"] if data is not None else {"timesteps": 0, "wall_s": 0.0}
        write_status(run_dir, "running", env_name, algo_name, seed, done["timesteps"], done["wall_s"])
        if data is not None:
            log.info("resumed %s at iteration %d (timesteps %d)", run_dir, done["iteration"], done["timesteps"])

    try:
        return _train(cfg, run_dir, data, make_core or default_core_factory(cfg), begin, after_iteration)
    except ValueError as exc:
        if not started:
            raise RunRefused(str(exc)) from exc
        _record_end(run_dir, cfg, "failed", f"{type(exc).__name__}: {exc}")
        raise
    except TrainingInterrupted as exc:
        _record_end(run_dir, cfg, "interrupted", str(exc), exc.timesteps)
        raise
    except KeyboardInterrupt:  # a second Ctrl-C: stopped at once, the last checkpoint stands
        if started:
            _record_end(run_dir, cfg, "interrupted", "stopped at once by a second Ctrl-C; resume=true continues "
                                                     "from the last checkpoint (or starts again if there is none)")
        raise
    except BaseException as exc:
        if started:
            _record_end(run_dir, cfg, "failed", f"{type(exc).__name__}: {exc}")
        raise


def _best_return(best_path: Path, history: list[dict[str, str]]) -> float:
    """The evaluation a resumed run must beat to replace ``best.pt``: the one ``best.pt`` holds, or
    without a readable ``best.pt`` the best of the run's recorded curve (``-inf`` without either).

    Not the checkpoint's ``best_return``: a run may have written a better ``best.pt`` after its
    last checkpoint, and a resumed run that is not bit-exact (another device) would not meet that
    evaluation again.
    """
    if best_path.is_file():
        try:
            return float(load_file(best_path)["return_mean"])
        except (CheckpointError, KeyError, TypeError, ValueError) as exc:
            log.warning("%s is unreadable (%s); the resumed run replaces it once it beats the recorded curve",
                        best_path, exc)
    recorded = [float(row["eval/return_mean"]) for row in history if row.get("eval/return_mean")]
    return max(recorded, default=float("-inf"))


def _record_end(run_dir: Path, cfg: DictConfig, status: str, error: str, timesteps: int | None = None) -> None:
    """Write the final ``status.json`` of a run that stopped early, keeping its recorded progress."""
    last = read_status(run_dir)
    write_status(run_dir, status, cfg.env.name, cfg.algo.name, int(cfg.seed),
                 last.get("timesteps", 0) if timesteps is None else timesteps, last.get("wall_s", 0.0), error)


def _train(cfg: DictConfig, run_dir: Path, data: dict[str, Any] | None, make_core: Callable[[int], VecEnvCore],
           begin: Callable[[], None], after_iteration: Callable[[dict[str, Any]], None] | None) -> TrainResult:
    """Build, check, ``begin()``, train: nothing before ``begin()`` writes a file."""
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
                            int(cfg.env.max_len), gamma, precision=tc.precision, device=tc.device)
    novelty = StateNoveltyBonus(float(ac.novelty_coef)) if float(ac.novelty_coef) > 0 else None
    runner = Runner(train_core, learner.actor, np.random.default_rng(seed + int(tc.sampling_seed_offset)), gamma,
                    _value(tc.collection), novelty=novelty)
    evaluator = Runner(eval_core, learner.actor, np.random.default_rng(seed + EVAL_SEED_OFFSET), gamma,
                       "faithful", record=False)
    meta = _checkpoint_meta(cfg, train_core)
    ckpt_path = run_dir / CHECKPOINT
    best_path = run_dir / "checkpoints" / "best.pt"  # the actor at the best evaluation, for macmarl-eval
    counters = {"iteration": 0, "epi_count": 0, "counted_steps": 0, "timesteps": 0, "env_steps": 0,
                "episodes": 0, "wall_s": 0.0, "metric_rows": 0, "last_return": float("nan"),
                "best_return": float("-inf")}
    last_stats: dict[str, float] = {}
    history: list[dict[str, str]] = []
    if data is not None:
        _load_run_state(data, ckpt_path, meta, learner, runner, evaluator)
        counters.update(data["counters"])
        last_stats = data["last_stats"]
        history = read_history(run_dir / "metrics.csv", counters["metric_rows"])
        counters["best_return"] = _best_return(best_path, history)
    begin()
    metrics = MetricsCSV(run_dir / "metrics.csv", history)
    label = f"{cfg.env.name}/{cfg.algo.name}/seed{seed}"
    progress = Progress(_value(cfg.logger.progress), int(cfg.total_timesteps), int(counters["timesteps"]), label)
    resolved = plain_config(cfg)
    wandb = WandbLogger(_value(cfg.logger.wandb_mode), cfg.logger.wandb_project, cfg.logger.wandb_group, label,
                        run_dir, resolved)
    start = time.perf_counter()
    wall0 = counters["wall_s"]

    def save() -> None:
        counters["wall_s"] = wall0 + time.perf_counter() - start
        counters["metric_rows"] = metrics.rows
        save_checkpoint(ckpt_path, {
            "meta": meta, "config": resolved, "learner": learner.state_dict(), "runner": runner.state_dict(),
            "evaluator": evaluator.state_dict(), "torch_rng": torch.get_rng_state(),
            "cuda_rng": cuda_rng_states(),
            "counters": dict(counters), "last_stats": last_stats,
        })

    stop = StopOnSignal().install()
    try:
        while _budget_left(cfg, counters):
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
                    # A loss the algorithm does not have (approx_kl without PPO) is left out, not NaN.
                    **{f"losses/{k}": last_stats[k]
                       for k in ("value_loss", "policy_loss", "entropy", "approx_kl", "clipfrac") if k in last_stats},
                    "charts/epsilon": eps, "time/sps": counters["env_steps"] / max(wall, 1e-9), "time/wall_s": wall,
                }
                counters["last_return"] = row["eval/return_mean"]
                metrics.append({**dict.fromkeys(METRIC_COLUMNS, ""), **row})  # absent metrics: empty cells
                wandb.log(row)
                if row["eval/return_mean"] > counters["best_return"]:
                    counters["best_return"] = row["eval/return_mean"]
                    save_checkpoint(best_path, actor_checkpoint(
                        learner.actor, meta, plain_config(cfg), counters["timesteps"], res.returns))
                progress.update(row)
                write_status(run_dir, "running", cfg.env.name, cfg.algo.name, seed, counters["timesteps"], wall)
            if int(tc.checkpoint_every) > 0 and counters["iteration"] % int(tc.checkpoint_every) == 0:
                save()
            if after_iteration is not None:
                after_iteration(dict(counters))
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
