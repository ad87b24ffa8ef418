"""Typed configuration schemas of the training app, registered in Hydra's ConfigStore.

``conf/config.yaml`` is validated against :class:`ExperimentConfig`: a misspelled key or a
wrong type fails at start-up with OmegaConf's message naming it. Precedence follows the
reference launcher: schema defaults <- ``algo/`` <- ``env/`` (per-env rows of the spec's
section 9, which hold the ACAC values) <- ``tuning/<algo>_<env>`` (optional per-pair rows,
e.g. the baselines') <- ``experiment/`` presets <- command line.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from hydra.core.config_store import ConfigStore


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
    total_timesteps: int = 500_000  # counted micro-steps of completed training episodes
    run_dir: str = ""  # empty: Hydra's output directory
    resume: bool = False
    overwrite: bool = False


def register_configs() -> None:
    """Register the schemas (idempotent)."""
    cs = ConfigStore.instance()
    cs.store(name="experiment_schema", node=ExperimentConfig)
