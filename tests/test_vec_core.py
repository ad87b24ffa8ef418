"""The batched core contract, for every registered env name.

Env copy ``b`` of ``make_vec(name, num_envs=B)`` reset with seed ``s`` must behave exactly
like ``make(name)`` reset with seed ``s + b``, auto-reset included; truncation comes at
``max_cycles``; no rule touches the global random generators.
"""

from __future__ import annotations

import random

import numpy as np
import pytest

import macmarl_envs
from env_helpers import assert_core_matches_parallel, random_valid_actions

# The native cores; the wrapped MPE env (``mpe_spread3``, an optional extra) has its own tests in
# test_integrations_mpe.py.
ENV_NAMES = macmarl_envs.list_envs("boxpushing") + macmarl_envs.list_envs("overcooked")
MAX_CYCLES = 25


@pytest.fixture(params=ENV_NAMES)
def name(request) -> str:
    return request.param


def test_batched_core_equals_parallel_envs(name: str):
    assert_core_matches_parallel(
        lambda B: macmarl_envs.make_vec(name, num_envs=B, max_cycles=MAX_CYCLES),
        lambda: macmarl_envs.make(name, max_cycles=MAX_CYCLES),
        n_steps=3 * MAX_CYCLES,
    )


def test_step_result_shapes_and_dtypes(name: str):
    B = 4
    core = macmarl_envs.make_vec(name, num_envs=B)
    obs, ready = core.reset(seed=0)
    N, D = core.n_agents, core.obs_dim
    assert obs.shape == (B, N, D) and obs.dtype == np.float32
    assert ready.shape == (B, N) and ready.dtype == bool
    assert core.state().shape == (B, core.state_dim) and core.state().dtype == np.float32
    assert core.action_mask().shape == (B, N, core.n_actions) and core.action_mask().dtype == np.int8
    res = core.step(random_valid_actions(core.action_mask(), np.random.default_rng(0)))
    assert res.reward.shape == (B,) and res.reward.dtype == np.float64
    for flags in (res.terminated, res.truncated):
        assert flags.shape == (B,) and flags.dtype == bool
    assert res.cur_macro.shape == (B, N) and res.cur_macro.dtype == np.int64
    assert res.final_obs.shape == res.obs.shape and res.final_ready.shape == res.ready.shape


def test_autoreset_keeps_the_final_step_apart(name: str):
    B = 6
    core = macmarl_envs.make_vec(name, num_envs=B, max_cycles=MAX_CYCLES)
    core.reset(seed=3)
    rng = np.random.default_rng(1)
    ended = 0
    for _ in range(2 * MAX_CYCLES):
        before = core.elapsed
        res = core.step(random_valid_actions(core.action_mask(), rng))
        done = res.done
        ended += int(done.sum())
        assert not (res.terminated & res.truncated).any()
        np.testing.assert_array_equal(res.obs[~done], res.final_obs[~done])
        np.testing.assert_array_equal(res.ready[~done], res.final_ready[~done])
        assert res.ready[done].all()
        np.testing.assert_array_equal(core.elapsed, np.where(done, 0, before + 1))
        held_obs, held_ready = core._obs.copy(), core.ready
        res.obs[:] = -1.0  # results are copies: scribbling on them leaves the core intact
        res.final_obs[:] = -1.0
        res.ready[:] = ~res.ready
        np.testing.assert_array_equal(core._obs, held_obs)
        np.testing.assert_array_equal(core.ready, held_ready)
    assert ended > 0


def test_manual_reset_mode_refuses_to_step_an_ended_copy(name: str):
    core = macmarl_envs.make_vec(name, num_envs=2, max_cycles=2, autoreset=False)
    core.reset(seed=0)
    rng = np.random.default_rng(0)
    res = None
    for _ in range(2):
        res = core.step(random_valid_actions(core.action_mask(), rng))
    assert res.done.all()
    np.testing.assert_array_equal(res.obs, res.final_obs)
    with pytest.raises(RuntimeError, match="reset"):
        core.step(random_valid_actions(core.action_mask(), rng))
    core.reset_envs([0, 1])
    assert core.ready.all() and (core.elapsed == 0).all()
    core.step(random_valid_actions(core.action_mask(), rng))


@pytest.mark.parametrize("max_cycles", [1, 3])
def test_truncation_at_max_cycles(name: str, max_cycles: int):
    B = 8
    core = macmarl_envs.make_vec(name, num_envs=B, max_cycles=max_cycles)
    core.reset(seed=0)
    rng = np.random.default_rng(2)
    steps_in_episode = np.zeros(B, dtype=int)
    truncations = 0
    for _ in range(4 * max_cycles):
        res = core.step(random_valid_actions(core.action_mask(), rng))
        steps_in_episode += 1
        assert (steps_in_episode <= max_cycles).all()
        np.testing.assert_array_equal(res.truncated, (steps_in_episode == max_cycles) & ~res.terminated)
        truncations += int(res.truncated.sum())
        steps_in_episode[res.done] = 0
    assert truncations > 0


def test_seeds_per_copy(name: str):
    core = macmarl_envs.make_vec(name, num_envs=3)
    obs_a, _ = core.reset(seed=[5, 6, 7])
    obs_b, _ = macmarl_envs.make_vec(name, num_envs=3).reset(seed=5)
    np.testing.assert_array_equal(obs_a, obs_b)
    with pytest.raises(ValueError, match="seeds"):
        core.reset(seed=[1, 2])


def test_no_global_random_state_is_used(name: str):
    np.random.seed(1234)
    random.seed(1234)
    np_state, py_state = np.random.get_state(), random.getstate()
    core = macmarl_envs.make_vec(name, num_envs=4, max_cycles=10)
    core.reset(seed=0)
    env = macmarl_envs.make(name, max_cycles=10)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(30):
        core.step(random_valid_actions(core.action_mask(), rng))
        if not env.agents:
            env.reset()
        env.step(_ready_actions(env, rng))
    after = np.random.get_state()
    assert after[0] == np_state[0] and np.array_equal(after[1], np_state[1]) and after[2:] == np_state[2:]
    assert random.getstate() == py_state


def _ready_actions(env, rng) -> dict[str, int]:
    mask = env.core.action_mask()[0]
    ready = env.core.ready[0]
    picks = random_valid_actions(mask, rng)
    return {a: int(picks[i]) for i, a in enumerate(env.possible_agents) if ready[i]}


def test_bad_constructor_arguments(name: str):
    with pytest.raises(ValueError, match="num_envs"):
        macmarl_envs.make_vec(name, num_envs=0)
    with pytest.raises(ValueError, match="max_cycles"):
        macmarl_envs.make_vec(name, num_envs=1, max_cycles=0)
    core = macmarl_envs.make_vec(name, num_envs=2)
    with pytest.raises(RuntimeError, match="reset"):
        core.step(np.zeros((2, core.n_agents), dtype=np.int64))
