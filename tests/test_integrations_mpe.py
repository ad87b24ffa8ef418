"""MacroActionWrapper on MPE2's simple_spread (written elsewhere): PettingZoo's tests, the
landmark options against the simulator's positions, and ACAC training through the adapter.

MPE2 is an optional extra (``macmarl[mpe]``, installed in CI): these tests skip when it is absent.
"""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

pytest.importorskip("mpe2", reason="MPE2 is optional: pip install -e '.[mpe]'")
from pettingzoo.test import api_test, parallel_api_test, seed_test  # noqa: E402
from pettingzoo.utils.conversions import parallel_to_aec  # noqa: E402

from macmarl_envs.adapter import ParallelEnvCore  # noqa: E402
from macmarl_envs.wrappers import ready_aec  # noqa: E402
from macmarl_envs.wrappers.mpe import REACH, spread_macro_env  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


def test_pettingzoo_tests_pass_on_the_wrapped_mpe_env():
    parallel_api_test(spread_macro_env(), num_cycles=25)
    api_test(parallel_to_aec(spread_macro_env()), num_cycles=25)
    seed_test(lambda: parallel_to_aec(spread_macro_env()), num_cycles=25)
    api_test(ready_aec(spread_macro_env()), num_cycles=25)
    seed_test(lambda: ready_aec(spread_macro_env()), num_cycles=25)
    assert pickle.loads(pickle.dumps(spread_macro_env())).reset(seed=0)[1]["agent_0"]["macro_ready"]


def test_goto_landmark_ends_exactly_when_the_agent_reaches_it():
    env = spread_macro_env(max_cycles=60)
    _, infos = env.reset(seed=4)
    world = env.unwrapped.world
    distance = lambda i, k: float(np.linalg.norm(world.agents[i].state.p_pos - world.landmarks[k].state.p_pos))
    target = {a: i for i, a in enumerate(env.possible_agents)}  # agent i heads for landmark i
    arrivals, busy_checks = 0, 0
    while env.agents:
        actions = {a: (target[a] if infos[a]["action_mask"][target[a]] else 3)
                   for a in env.agents if infos[a]["macro_ready"]}
        _, _, _, _, infos = env.step(actions)
        for a, info in infos.items():
            i = target[a]
            if info["cur_macro"] != i:
                continue
            reached = distance(i, i) < REACH
            assert info["macro_ready"] == reached
            arrivals += reached
            busy_checks += not reached
    assert arrivals >= 2 and busy_checks > 10


def test_acac_trains_on_the_wrapped_mpe_env(tmp_path):
    from macmarl.trainer import run_training
    from train_config_helpers import TINY, compose_config

    cfg = compose_config(["env=bp6", *TINY, "env.name=mpe_spread3", "env.max_len=25", "env.gamma=0.99",
                          "total_timesteps=400"])
    result = run_training(cfg, tmp_path / "run", make_core=lambda n: ParallelEnvCore(spread_macro_env, n))
    status = json.loads((tmp_path / "run" / "status.json").read_text())
    assert status["status"] == "finished" and status["env"] == "mpe_spread3"
    assert result.timesteps >= 400 and np.isfinite(result.final_return)
    assert -80.0 < result.final_return < 0.0  # MPE's spread reward is a negative distance sum


def test_macmarl_train_reaches_the_wrapped_env_by_its_config_name(tmp_path):
    from macmarl.train import compose_config
    from macmarl.trainer import run_training

    cfg = compose_config(["env=mpe_spread3", "experiment=custom_env", "logger=disabled", "logger.progress=none",
                          "train.max_iterations=2", "train.n_env=2", "train.train_freq=2", "train.eval_freq=2",
                          "train.eval_num_epi=2"])
    res = run_training(cfg, tmp_path / "run")  # no make_core: env.entry_point builds the adapter's core
    assert res.iterations == 2 and res.env_steps == 2 * 2 * 25  # two copies, one 25-step episode each


def test_the_registry_makes_the_wrapped_env_by_name():
    import macmarl_envs

    env = macmarl_envs.make("mpe_spread3")
    _, infos = env.reset(seed=0)
    assert infos["agent_0"]["macro_ready"] and len(infos["agent_0"]["action_mask"]) == 4  # goto_0..2, stay
    core = macmarl_envs.make_vec("mpe_spread3", num_envs=2)
    obs, ready = core.reset(seed=0)
    assert obs.shape == (2, 3, core.obs_dim) and ready.all()
