"""Helpers shared by the env tests: random valid actions, batched core vs ParallelEnv replay."""

from __future__ import annotations

from typing import Any, Callable

import numpy as np


def random_valid_actions(mask: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One uniformly random available action per row of ``mask [..., A]`` (int64 ``[...]``)."""
    scores = rng.random(mask.shape) * (np.asarray(mask) > 0)
    return scores.argmax(axis=-1).astype(np.int64)


def parallel_actions(env: Any, infos: dict[str, dict], rng: np.random.Generator) -> dict[str, int]:
    """Random valid actions for the live agents of a ParallelEnv whose macro-action ended."""
    actions = {}
    for agent in env.agents:
        if infos[agent]["macro_ready"]:
            actions[agent] = int(random_valid_actions(infos[agent]["action_mask"], rng))
    return actions


def stacked(per_agent: dict, agents: list[str]) -> np.ndarray:
    return np.stack([np.asarray(per_agent[a]) for a in agents])


def assert_core_matches_parallel(
    make_core: Callable[[int], Any], make_env: Callable[[], Any], n_steps: int, B: int = 3, seed: int = 11
) -> None:
    """Copy ``b`` of ``make_core(B)`` reset with ``seed`` equals ``make_env()`` reset with ``seed + b``.

    Both are driven by the same random valid actions for ``n_steps`` micro-steps; the
    ParallelEnvs are reset (without seed) whenever their episode ends, which must match the
    core's auto-reset. Every returned field and the state are compared exactly.
    """
    core = make_core(B)
    envs = [make_env() for _ in range(B)]
    agents = envs[0].possible_agents
    obs, ready = core.reset(seed=seed)
    infos = []
    for b, env in enumerate(envs):
        env_obs, env_infos = env.reset(seed=seed + b)
        np.testing.assert_array_equal(obs[b], stacked(env_obs, agents))
        infos.append(env_infos)
    assert ready.all()
    rng = np.random.default_rng(0)
    episodes_ended = 0
    for t in range(n_steps):
        mask = core.action_mask()
        state = core.state()
        for b in range(B):
            np.testing.assert_array_equal(mask[b], stacked({a: infos[b][a]["action_mask"] for a in agents}, agents))
            np.testing.assert_array_equal(state[b], envs[b].state())
        actions = random_valid_actions(mask, rng)
        res = core.step(np.where(core.ready, actions, -1))
        for b, env in enumerate(envs):
            joint = {a: int(actions[b, i]) for i, a in enumerate(agents) if infos[b][a]["macro_ready"]}
            env_obs, rewards, terms, truncs, infos[b] = env.step(joint)
            where = f"copy {b} step {t}"
            np.testing.assert_array_equal(res.final_obs[b], stacked(env_obs, agents), err_msg=where)
            assert res.reward[b] == rewards[agents[0]], where
            assert res.terminated[b] == terms[agents[0]] and res.truncated[b] == truncs[agents[0]], where
            assert res.final_ready[b].tolist() == [infos[b][a]["macro_ready"] for a in agents], where
            assert res.cur_macro[b].tolist() == [infos[b][a]["cur_macro"] for a in agents], where
            if not env.agents:
                episodes_ended += 1
                env_obs, infos[b] = env.reset()
            np.testing.assert_array_equal(res.obs[b], stacked(env_obs, agents), err_msg=where)
            assert res.ready[b].tolist() == [infos[b][a]["macro_ready"] for a in agents], where
    assert episodes_ended >= B, "auto-reset was not exercised; use more steps or a shorter max_cycles"
