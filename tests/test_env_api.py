"""The PettingZoo API suite and the env contract, for every registered env name.

Parametrized over ``macmarl_envs.list_envs()``, so every env family gets these tests as soon
as it registers. Cycles are kept short: this file runs over every name.
"""

from __future__ import annotations

import pickle
from types import SimpleNamespace

import numpy as np
import pettingzoo
import pytest
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
    seed_test,
    state_test,
)
from pettingzoo.utils.conversions import parallel_to_aec

import macmarl_envs
from env_helpers import parallel_actions

# The native cores; the wrapped MPE env (``mpe_spread3``, an optional extra) has its own tests in
# test_integrations_mpe.py.
ENV_NAMES = macmarl_envs.list_envs("boxpushing") + macmarl_envs.list_envs("overcooked")
INFO_KEYS = {"macro_ready", "cur_macro", "action_mask"}

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


@pytest.fixture(params=ENV_NAMES)
def name(request) -> str:
    return request.param


def test_boxpushing_names_are_registered():
    assert {"bp6", "bp8", "bp10", "bp6_micro", "bp8_micro", "bp10_micro"} <= set(ENV_NAMES)


def test_every_env_that_macmarl_train_takes_is_listed():
    """``env=NAME`` presets (without a leading ``_``) and the registry name the same envs."""
    from importlib.resources import files

    presets = {p.name[:-5] for p in (files("macmarl.conf") / "env").iterdir()
               if p.name.endswith(".yaml") and not p.name.startswith("_")}
    assert presets == set(macmarl_envs.list_envs())
    assert macmarl_envs.list_envs("mpe") == ["mpe_spread3"]
    assert set(macmarl_envs.list_envs()) == set(ENV_NAMES) | {"mpe_spread3"}


def test_parallel_api(name: str):
    parallel_api_test(macmarl_envs.make(name), num_cycles=40)


def test_parallel_seed(name: str):
    parallel_seed_test(lambda: macmarl_envs.make(name), num_cycles=20)


def test_aec_api(name: str):
    api_test(parallel_to_aec(macmarl_envs.make(name)), num_cycles=20)


def test_aec_seed(name: str):
    seed_test(lambda: parallel_to_aec(macmarl_envs.make(name)), num_cycles=20)


def test_max_cycles(name: str):
    module = SimpleNamespace(
        parallel_env=lambda **kw: macmarl_envs.make(name, **kw),
        env=lambda **kw: parallel_to_aec(macmarl_envs.make(name, **kw)),
    )
    max_cycles_test(module)


def test_render(name: str, capsys):
    render_test(lambda render_mode=None: parallel_to_aec(macmarl_envs.make(name, render_mode=render_mode)))
    assert capsys.readouterr().out.strip()  # "human" printed the text map


def test_render_outputs(name: str):
    text = macmarl_envs.make(name, render_mode="ansi")
    text.reset(seed=0)
    lines = text.render().splitlines()
    assert lines and all(len(line) == len(lines[0]) for line in lines)  # one character per cell
    picture = macmarl_envs.make(name, render_mode="rgb_array")
    picture.reset(seed=0)
    frame = picture.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[0] >= 4 * len(lines) and frame.std() > 0
    assert macmarl_envs.make(name).render() is None


def test_state(name: str):
    state_test(parallel_to_aec(macmarl_envs.make(name)), macmarl_envs.make(name), num_cycles=10)


def test_pettingzoo_make(name: str):
    env = pettingzoo.make("parallel", f"macmarl/{name}-v0")
    assert type(env) is type(macmarl_envs.make(name))
    assert env.core.max_cycles == macmarl_envs.get_entry(name).max_cycles
    short = pettingzoo.make("parallel", f"macmarl/{name}-v0", max_cycles=3)
    rng = np.random.default_rng(0)
    _, infos = short.reset(seed=0)
    steps = 0
    while short.agents:
        _, _, terms, truncs, infos = short.step(parallel_actions(short, infos, rng))
        steps += 1
    assert steps <= 3
    assert all(terms.values()) or (steps == 3 and all(truncs.values()))


def rollout(env, seed: int, n_steps: int) -> list:
    """Random valid play (own generator) across episode ends; returns everything returned."""
    rng = np.random.default_rng(seed)
    obs, infos = env.reset(seed=seed)
    trace = [(obs, infos)]
    for _ in range(n_steps):
        if not env.agents:
            obs, infos = env.reset()
            trace.append((obs, infos))
        out = env.step(parallel_actions(env, infos, rng))
        infos = out[4]
        trace.append(out + (env.state(),))
    return trace


def assert_same(a, b):
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            assert_same(a[k], b[k])
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            assert_same(x, y)
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype
        np.testing.assert_array_equal(a, b)
    else:
        assert a == b and type(a) is type(b)


def test_multi_step_determinism(name: str):
    n_steps = 3 * macmarl_envs.get_entry(name).max_cycles // 2
    assert_same(rollout(macmarl_envs.make(name), 5, n_steps), rollout(macmarl_envs.make(name), 5, n_steps))


def test_pickle_round_trip(name: str):
    env = macmarl_envs.make(name)
    rng = np.random.default_rng(0)
    _, infos = env.reset(seed=2)
    for _ in range(5):
        _, _, _, _, infos = env.step(parallel_actions(env, infos, rng))
    clone = pickle.loads(pickle.dumps(env))
    assert clone.agents == env.agents
    np.testing.assert_array_equal(clone.state(), env.state())
    for _ in range(10):
        if not env.agents:
            break
        actions = parallel_actions(env, infos, rng)
        out, out_clone = env.step(actions), clone.step(actions)
        assert_same(out, out_clone)
        infos = out[4]


def check_step_outputs(env, obs, infos, rewards=None, terms=None, truncs=None):
    agents = list(obs)
    assert agents == env.possible_agents
    n_actions = env.action_space(agents[0]).n
    for a in agents:
        assert INFO_KEYS <= set(infos[a]), a
        assert type(infos[a]["macro_ready"]) is bool
        assert type(infos[a]["cur_macro"]) is int
        mask = infos[a]["action_mask"]
        assert isinstance(mask, np.ndarray) and mask.dtype == np.int8 and mask.shape == (n_actions,)
        assert mask.any()
        assert obs[a].dtype == np.float32 and np.isfinite(obs[a]).all()
        assert env.observation_space(a).contains(obs[a])
        if not env.core.is_macro:
            assert infos[a]["macro_ready"]
        if rewards is not None:
            assert type(rewards[a]) is float and np.isfinite(rewards[a])
            assert type(terms[a]) is bool and type(truncs[a]) is bool
    if rewards is not None:
        assert len(set(rewards.values())) == 1  # one shared team reward


def test_infos_keys_and_dtypes_from_reset_on(name: str):
    env = macmarl_envs.make(name, max_cycles=25)
    rng = np.random.default_rng(1)
    obs, infos = env.reset(seed=1)
    check_step_outputs(env, obs, infos)
    assert all(infos[a]["macro_ready"] for a in env.agents)
    for _ in range(60):
        if not env.agents:
            obs, infos = env.reset()
            check_step_outputs(env, obs, infos)
        obs, rewards, terms, truncs, infos = env.step(parallel_actions(env, infos, rng))
        check_step_outputs(env, obs, infos, rewards, terms, truncs)


def test_out_of_range_action_names_agent_and_value(name: str):
    env = macmarl_envs.make(name)
    env.reset(seed=0)
    n = env.action_space("agent_0").n
    for bad in (n, -1, n + 7):
        actions = {a: 0 for a in env.agents}
        actions[env.agents[-1]] = bad
        with pytest.raises(ValueError, match=rf"{env.agents[-1]}.*{bad}"):
            env.step(actions)
    with pytest.raises(ValueError, match="agent_0.*not an integer"):
        env.step({a: 0.5 for a in env.agents})


def test_missing_action_of_a_ready_agent(name: str):
    env = macmarl_envs.make(name)
    env.reset(seed=0)
    actions = {a: 0 for a in env.agents[1:]}
    with pytest.raises(ValueError, match=rf"{env.agents[0]}.*no action"):
        env.step(actions)
    with pytest.raises(ValueError, match="unknown agent"):
        env.step({**{a: 0 for a in env.agents}, "agent_99": 0})


def test_unknown_env_name_is_helpful():
    with pytest.raises(ValueError, match=r"unknown env 'bp10x'.*did you mean.*bp10"):
        macmarl_envs.make("bp10x")
    with pytest.raises(ValueError, match="Known envs: .*bp6"):
        macmarl_envs.make_vec("nope", num_envs=2)


def test_unknown_env_option_names_env_and_option():
    with pytest.raises(TypeError, match=r"env 'bp6' takes no option 'seed' \(seeding is reset\(seed=\.\.\.\)"):
        macmarl_envs.make_vec("bp6", 2, seed=0)
    with pytest.raises(TypeError, match=r"'max_cycle': did you mean 'max_cycles'\?.*options are: .*map_type"):
        macmarl_envs.make("ovcA7", max_cycle=3)
    assert macmarl_envs.make("ovcA7", max_cycles=3).max_cycles == 3
