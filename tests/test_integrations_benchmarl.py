"""BenchMARL: the task class over macmarl env names (specs, limits, the ready key, errors).

BenchMARL is optional and pins torchrl < 0.12 (``pip install -e '.[benchmarl]'`` then
``pip install --no-deps benchmarl==1.5.2``); CI does not install it, so these tests skip there.
"""

from __future__ import annotations

import pytest

pytest.importorskip("benchmarl", reason="BenchMARL is optional: see the README, 'Use with other libraries'")
import torch  # noqa: E402
from torchrl.envs import TransformedEnv  # noqa: E402

from macmarl.integrations.benchmarl import macmarl_task  # noqa: E402
from macmarl.integrations.torchrl import MacroReady  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


@pytest.mark.parametrize("name, n_agents, max_steps", [("bp6", 2, 100), ("ovcA7", 3, 200)])
def test_task_builds_the_env_with_masks_and_the_ready_key(name: str, n_agents: int, max_steps: int):
    task = macmarl_task(name)
    env = task.get_env_fun(num_envs=1, continuous_actions=False, seed=0, device="cpu")()
    assert task.group_map(env) == {"agent": [f"agent_{i}" for i in range(n_agents)]}
    assert task.max_steps(env) == max_steps
    assert set(task.observation_spec(env)["agent"].keys()) == {"observation"}
    assert set(task.action_mask_spec(env)["agent"].keys()) == {"action_mask"}
    assert set(task.info_spec(env)["agent"].keys()) == {"info"}
    assert task.state_spec(env) is None
    transforms = task.get_env_transforms(env)
    assert [type(t) for t in transforms] == [MacroReady]
    td = TransformedEnv(env, transforms[0]).rollout(5)
    assert td["agent", "ready"].dtype == torch.bool and td["agent", "ready"][0].all()


def test_task_names_bad_input():
    with pytest.raises(ValueError, match="unknown env 'bp7'"):
        macmarl_task("bp7")
    task = macmarl_task("bp6")
    with pytest.raises(ValueError, match="discrete .*actions only"):
        task.get_env_fun(num_envs=1, continuous_actions=True, seed=0, device="cpu")
