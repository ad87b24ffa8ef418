"""TorchRL: the MacroReady transform, the env builder, and the masked-loss example on a tiny budget.

TorchRL is an optional extra (``macmarl[torchrl]``, installed in CI): these tests skip when it
is absent.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("torchrl", reason="TorchRL is optional: pip install -e '.[torchrl]'")
import torch  # noqa: E402
from torchrl.envs import PettingZooWrapper, TransformedEnv  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

import macmarl_envs  # noqa: E402
from macmarl.integrations.torchrl import MacroReady, make_torchrl_env  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")
ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name", ["bp6", "ovcA7"])
def test_ready_key_is_bool_and_equals_the_envs_macro_ready(name: str):
    env = make_torchrl_env(name)
    check_env_specs(env)
    assert env.observation_spec["agent", "ready"].dtype == torch.bool
    raw = env.base_env._env  # the wrapped PettingZoo env: its ready flags are the oracle
    n_agents = len(raw.possible_agents)
    td = env.reset()
    assert td["agent", "ready"].tolist() == [True] * n_agents
    n_busy = 0
    for _ in range(30):
        td = env.step(td.update(env.full_action_spec.rand()))
        expected = raw.core.ready[0].tolist()
        assert td["next", "agent", "ready"].dtype == torch.bool
        assert td["next", "agent", "ready"].tolist() == expected
        n_busy += expected.count(False)
        if td["next", "done"].item():
            break
        td = td["next"]
    assert n_busy > 0  # macro-actions made some agents busy


def test_macro_ready_names_the_missing_key():
    base = PettingZooWrapper(env=macmarl_envs.make("bp6"), use_mask=True, categorical_actions=True)
    with pytest.raises(KeyError, match=r"MacroReady: the env has no \('agents', 'info', 'macro_ready'\) key"):
        TransformedEnv(base, MacroReady(group="agents")).observation_spec


def _example():
    path = ROOT / "examples" / "torchrl_masked_ppo.py"
    spec = importlib.util.spec_from_file_location("torchrl_masked_ppo", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def test_masked_mean_averages_over_ready_agent_steps_only():
    example = _example()
    x = torch.tensor([[1.0, 10.0], [3.0, 100.0]])
    ready = torch.tensor([[True, False], [True, False]])
    assert example.masked_mean(x, ready).item() == 2.0
    assert example.masked_mean(x, torch.zeros_like(ready)).item() == 0.0


@pytest.mark.parametrize("mask", [False, True])
def test_masked_ppo_example_runs(mask: bool):
    curve = _example().train("bp6", frames=400, mask=mask, seed=0, batch=200, epochs=1, minibatch=100, hidden=8)
    assert [frames for frames, _ in curve] == [200, 400]
    assert all(np.isfinite(r) for _, r in curve)  # 200 frames of bp6 end at least two episodes
