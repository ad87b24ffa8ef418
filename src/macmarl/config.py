"""Typed configuration schemas of the training app, registered in Hydra's ConfigStore.

``conf/config.yaml`` is validated against :class:`ExperimentConfig`: a misspelled key or a
wrong type fails at composition with OmegaConf's message naming it, and a key appended with
Hydra's ``+`` (which composition lets through) fails in :func:`validate_config`, as does a
target-critic period the training loop could not keep. Precedence: schema defaults <-
``env/`` (per-env rows of the spec's section 9, the ACAC values) <- ``algo/`` (an
algorithm's defining values, which therefore win on every env) <- ``tuning/<algo>_<env>``
(optional per-pair rows, e.g. the baselines' n-step length on bp10) <- ``experiment/``
presets <- command line. What each learner reads is checked when it is built
(:func:`macmarl.algorithms.factory.check_algo`).
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field, fields, is_dataclass
from enum import Enum
from typing import Any, Optional, get_type_hints

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf


class Collection(str, Enum):
    faithful = "faithful"
    continuous = "continuous"


class LambdaMode(str, Enum):
    macro = "macro"
    micro = "micro"


class WandbMode(str, Enum):
    offline = "offline"
    online = "online"
    disabled = "disabled"


class Progress(str, Enum):
    auto = "auto"
    bar = "bar"
    lines = "lines"
    none = "none"


@dataclass
class EnvConfig:
    name: str = "bp6"  # a name of macmarl_envs.list_envs()
    max_len: int = 100  # episode step limit (env_terminate_step)
    gamma: float = 0.98
    kwargs: dict[str, Any] = field(default_factory=dict)  # extra constructor arguments of the env
    # "module:function" returning a PettingZoo ParallelEnv (called with ``kwargs``) to train on
    # through the adapter instead of a macmarl_envs name; ``name`` then only labels the run.
    entry_point: Optional[str] = None


@dataclass
class AlgoConfig:
    name: str = "acac"
    critic: str = "agent_centric"  # key of macmarl.algorithms.CRITICS
    loss: str = "ppo"  # key of macmarl.algorithms.LOSSES
    return_target: str = "gae"  # key of macmarl.algorithms.RETURN_TARGETS
    gae_lambda: float = 0.95
    lambda_mode: LambdaMode = LambdaMode.macro
    faithful_last_target: bool = False  # reproduce the reference's last critic target (quirk 1)
    n_step_td: int = 5  # n of n-step return targets (unused by ACAC)
    advantage_at: str = "start"  # vanilla loss: joint segment where a macro-action starts or ends (NIACC)
    faithful_bootstrap_time: bool = False  # vanilla loss: reference's shifted bootstrap time indices (quirk 11)
    clip_ratio: float = 0.05
    n_epochs: int = 2
    n_minibatch: int = 1  # 1 = one full-batch step per epoch (the reference)
    a_lr: float = 3e-4
    c_lr: float = 3e-4
    grad_clip_norm: float = 0.0  # 0 = off
    ent_coef: float = 0.0  # entropy bonus of the PPO actor loss (0 in every reference config; MAPPO 0.01)
    # Whose entropy ent_coef rewards (and losses/entropy logs): "mixture", the eps-mixed behaviour policy,
    # or "softmax", the actor's own softmax, which the mixture hides while eps is large (acac_softmax_ent).
    entropy_of: str = "mixture"
    c_target_update_freq: int = 64  # counted episodes between hard target-critic copies
    eps_start: float = 1.0
    eps_end: float = 0.01
    eps_stable_at: int = 30000  # counted episodes of the linear epsilon schedule
    actor_mlp: list[int] = field(default_factory=lambda: [32, 32])
    actor_rnn: int = 32
    critic_mlp: list[int] = field(default_factory=lambda: [32, 32])
    critic_rnn: int = 32
    time_emb: bool = True
    time_emb_actor: bool = True
    time_emb_dim: int = 2
    use_actor_ln: bool = True
    # Xavier gain of the actor's output layer: 1.0 as in the reference; a small one (0.01, beyond the paper)
    # starts every agent near the uniform policy instead of a seed-dependent bias (acac_uniform_init).
    actor_out_gain: float = 1.0
    # Beyond the paper: coef / sqrt(visits) of the global state added to the training reward each micro-step
    # (macmarl.exploration; acac_novelty). 0 = off, as in the reference.
    novelty_coef: float = 0.0
    use_attention: bool = True
    n_heads: int = 2
    attn_dropout: float = 0.1
    attn_positions: int = 1024
    critic_dropout_always: bool = True  # dropout also in target / bootstrap passes (quirk 3)
    value_head: str = "mean_linear"
    use_popart: bool = True
    popart_beta: float = 0.99999
    duplicate: bool = False


@dataclass
class TrainConfig:
    n_env: int = 32
    train_freq: int = 16  # episodes per iteration
    collection: Collection = Collection.faithful
    eval_freq: int = 96  # counted episodes between evaluations (rounded down to train_freq)
    eval_num_epi: int = 10
    checkpoint_every: int = 100  # iterations; a checkpoint is also written at the end
    torch_threads: int = 1
    deterministic: bool = False  # torch.use_deterministic_algorithms; CPU ops here are deterministic anyway, and it costs ~7 s of imports
    max_iterations: int = 0  # 0 = no limit (stop on total_timesteps)
    precision: str = "fp32"  # fp32 | bf16: bf16 autocast of the critic passes (needs AVX512-BF16/AMX or a GPU)
    device: str = "cpu"  # cpu | cuda | auto: where the learner and its batch live (collection stays on the CPU)
    # The training runner samples its actions from a NumPy generator seeded with seed + this offset (0: the
    # seed itself). A diagnostic: another offset changes the sampling stream and keeps the initial weights.
    sampling_seed_offset: int = 0


PRECISIONS = ("fp32", "bf16")
DEVICES = ("cpu", "cuda", "auto")


@dataclass
class LoggerConfig:
    wandb_mode: WandbMode = WandbMode.offline
    wandb_project: str = "macmarl"
    wandb_group: str = ""
    progress: Progress = Progress.auto


@dataclass
class ExperimentConfig:
    env: EnvConfig = field(default_factory=EnvConfig)
    algo: AlgoConfig = field(default_factory=AlgoConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    experiment: str = "default"
    seed: int = 0
    # Counted micro-steps of completed training episodes. Training stops at the first evaluation at
    # or past it, so a run ends up to one evaluation interval (train.eval_freq episodes) beyond it.
    total_timesteps: int = 500_000
    run_dir: str = ""  # empty: Hydra's output directory
    resume: bool = False
    overwrite: bool = False


class ConfigError(ValueError):
    """A setting the run would not honour: unknown to the schema, or ignored by what it configures."""


def unknown_keys(cfg: Any, schema: type = ExperimentConfig, prefix: str = "") -> list[str]:
    """Dotted names of the keys of ``cfg`` that ``schema`` (a dataclass) does not declare.

    Hydra's ``+key=value`` appends a key even where the schema has none; nested schema nodes
    are walked, free-form ``dict`` fields (``env.kwargs``: the env's make names unknown ones) are not.
    """
    types = get_type_hints(schema)
    unknown = []
    for key in cfg:
        if key not in types:
            unknown.append(f"{prefix}{key}")
        elif is_dataclass(types[key]):
            unknown += unknown_keys(cfg[key], types[key], f"{prefix}{key}.")
    return unknown


def did_you_mean(name: str) -> str:
    """`` (did you mean algo.clip_ratio?)`` for the closest declared key of the same node, or ``""``."""
    *parents, leaf = name.split(".")
    schema = ExperimentConfig
    for part in parents:
        schema = get_type_hints(schema).get(part)
        if not is_dataclass(schema):
            return ""
    close = difflib.get_close_matches(leaf, [f.name for f in fields(schema)], n=1)
    return f" (did you mean {'.'.join(parents + close)}?)" if close else ""


def setting_type(key: str) -> Any:
    """The declared type of the dotted setting ``key`` (``Optional[X]`` as ``X``), ``None`` if undeclared."""
    node: Any = ExperimentConfig
    for part in key.split("."):
        if not is_dataclass(node):
            return None
        node = get_type_hints(node).get(part)
    args = [a for a in getattr(node, "__args__", ()) if a is not type(None)]
    return args[0] if getattr(node, "__origin__", None) is not list and len(args) == 1 else node


def expected_value(key: str) -> str | None:
    """What the setting ``key`` takes, in words (``an integer``, ``one of auto, bar``), ``None`` if unknown."""
    kind = setting_type(key)
    if isinstance(kind, type) and issubclass(kind, Enum):
        return "one of " + ", ".join(member.value for member in kind)
    if getattr(kind, "__origin__", None) is list:
        return "a list, like [32,32]"
    return {bool: "true or false", int: "an integer", float: "a number", str: "a string"}.get(kind)


def unknown_setting(key: str) -> str:
    """The refusal of a setting ``key`` that the schema does not declare, with the closest declared one."""
    return f"unknown setting {key}{did_you_mean(key)}: the schema has no such key, so the run would ignore it"


def validate_config(cfg: Any) -> None:
    """Refuse, naming the key, a composed config whose run would silently differ from it.

    * a key the schema does not declare (appended with ``+``, which composition accepts);
    * ``train.precision`` / ``train.device`` outside their choices (whether the machine has bf16
      units or a GPU is checked when the learner is built);
    * ``algo.c_target_update_freq`` that is not a multiple of ``train.train_freq``: the loop
      syncs the target critic after an iteration whose episode count (a multiple of
      ``train_freq``) is a multiple of the period, so any other period is not kept.
    """
    unknown = unknown_keys(cfg)
    if unknown:
        raise ConfigError("; ".join(unknown_setting(key) for key in unknown))
    for key, allowed in (("precision", PRECISIONS), ("device", DEVICES)):
        if cfg.train[key] not in allowed:
            raise ConfigError(f"train.{key}={cfg.train[key]!r} must be one of {', '.join(allowed)}")
    if not float(cfg.algo.novelty_coef) >= 0:
        raise ConfigError(f"algo.novelty_coef={cfg.algo.novelty_coef} must be >= 0 (0 turns the novelty bonus off)")
    if not float(cfg.algo.actor_out_gain) > 0:
        raise ConfigError(f"algo.actor_out_gain={cfg.algo.actor_out_gain} must be positive (the Xavier gain of the "
                          "actor's output layer)")
    period, every = int(cfg.algo.c_target_update_freq), int(cfg.train.train_freq)
    if every <= 0:
        raise ConfigError(f"train.train_freq={every} must be positive")
    if period <= 0 or period % every:
        kept = f"be synced every {math.lcm(period, every)} episodes" if period > 0 else "never be synced"
        raise ConfigError(f"algo.c_target_update_freq={period} must be a positive multiple of train.train_freq={every}: "
                          f"the target critic is synced between iterations, so it would {kept}")


def register_configs() -> None:
    """Register the schemas (idempotent)."""
    cs = ConfigStore.instance()
    cs.store(name="experiment_schema", node=ExperimentConfig)


def plain_config(cfg: DictConfig) -> dict[str, Any]:
    """``cfg`` resolved into plain dicts, lists and values (enums as their names), as checkpoints store it."""
    return OmegaConf.to_container(cfg, resolve=True, enum_to_str=True)
