"""BenchMARL: a task class for every macmarl env name.

BenchMARL builds its environments from :class:`benchmarl.environments.TaskClass` objects;
:func:`macmarl_task` returns one for any name of ``macmarl_envs.list_envs()``::

    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig
    from macmarl.integrations.benchmarl import macmarl_task

    Experiment(task=macmarl_task("bp6"), algorithm_config=MappoConfig.get_from_yaml(),
               model_config=MlpConfig.get_from_yaml(), critic_model_config=MlpConfig.get_from_yaml(),
               seed=0, config=ExperimentConfig.get_from_yaml()).run()

The env is TorchRL's ``PettingZooWrapper`` over ``macmarl_envs.make(name)`` with action masks,
plus the :class:`~macmarl.integrations.torchrl.MacroReady` transform: every batch holds the bool
``("agent", "ready")``. BenchMARL's own losses do not read it (MAPPO trains on busy agent-steps
too); ``examples/torchrl_masked_ppo.py`` shows the masked loss. No global state: the task
reports the env's episode limit and uses the team reward of each micro-step.
"""

from __future__ import annotations

from typing import Any, Callable, Dict, List, Optional

from benchmarl.environments.common import TaskClass
from torchrl.data import Composite
from torchrl.envs import EnvBase, PettingZooWrapper, Transform

import macmarl_envs
from macmarl.integrations.torchrl import MacroReady


def _keep(spec: Composite, groups: List[str], key: str) -> Optional[Composite]:
    """``spec`` with only ``(group, key)`` kept in each group (None if nothing is left)."""
    spec = spec.clone()
    for group in groups:
        for k in list(spec[group].keys()):
            if k != key:
                del spec[group][k]
        if spec[group].is_empty():
            del spec[group]
    for k in list(spec.keys()):
        if k not in groups:
            del spec[k]
    return None if spec.is_empty() else spec


class MacmarlTaskClass(TaskClass):
    """BenchMARL task over macmarl env ``config["name"]`` (other config keys go to ``make``)."""

    def get_env_fun(self, num_envs: int, continuous_actions: bool, seed: Optional[int],
                    device: Any) -> Callable[[], EnvBase]:
        if continuous_actions:
            raise ValueError(f"macmarl env {self.env_id!r} has discrete (macro-)actions only; "
                             "set prefer_continuous_actions=False")
        options = {k: v for k, v in self.config.items() if k != "name"}
        env_id = self.env_id

        def make() -> EnvBase:
            env = PettingZooWrapper(env=macmarl_envs.make(env_id, **options), use_mask=True,
                                    categorical_actions=True, device=device, seed=seed)
            return env

        return make

    @property
    def env_id(self) -> str:
        return str(self.config.get("name", self.name))

    def supports_continuous_actions(self) -> bool:
        return False

    def supports_discrete_actions(self) -> bool:
        return True

    def max_steps(self, env: EnvBase) -> int:
        return int(self.config.get("max_cycles", macmarl_envs.get_entry(self.env_id).max_cycles))

    def has_render(self, env: EnvBase) -> bool:
        return True

    def group_map(self, env: EnvBase) -> Dict[str, List[str]]:
        return env.group_map

    def observation_spec(self, env: EnvBase) -> Composite:
        return _keep(env.observation_spec, list(self.group_map(env)), "observation")

    def info_spec(self, env: EnvBase) -> Optional[Composite]:
        return _keep(env.observation_spec, list(self.group_map(env)), "info")

    def state_spec(self, env: EnvBase) -> Optional[Composite]:
        return None

    def action_spec(self, env: EnvBase) -> Composite:
        return env.full_action_spec

    def action_mask_spec(self, env: EnvBase) -> Optional[Composite]:
        return _keep(env.observation_spec, list(self.group_map(env)), "action_mask")

    def get_env_transforms(self, env: EnvBase) -> List[Transform]:
        return [MacroReady(group) for group in self.group_map(env)]

    @staticmethod
    def env_name() -> str:
        return "macmarl"


def macmarl_task(name: str, **env_kwargs: Any) -> MacmarlTaskClass:
    """The BenchMARL task for macmarl env ``name`` (``env_kwargs`` go to ``macmarl_envs.make``)."""
    macmarl_envs.get_entry(name)  # an unknown name fails here, naming the valid ones
    return MacmarlTaskClass(name=name.upper(), config={"name": name, **env_kwargs})
