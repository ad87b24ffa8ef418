"""The env wrappers: ready-only views (parallel and AEC) and MacroActionWrapper.

The ready-only views are checked against the wrapped env run in lockstep (the oracle: who is
ready when, and the team rewards), the macro-action wrapper on a hand-built corridor env whose
every step is known, and both with PettingZoo's own tests where those apply.
"""

from __future__ import annotations

import pickle
from types import SimpleNamespace

import numpy as np
import pytest
from gymnasium import spaces
from pettingzoo import ParallelEnv
from pettingzoo.test import api_test, max_cycles_test, parallel_api_test, parallel_seed_test, render_test, seed_test
from pettingzoo.test import state_test
from pettingzoo.utils.conversions import parallel_to_aec

import macmarl_envs
from env_helpers import parallel_actions
from macmarl_envs.wrappers import MacroAction, MacroActionWrapper, ReadyOnlyParallelEnv, ready_aec

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")
NAMES = ["bp6", "ovcA7", "bp6_micro"]


# ---------------------------------------------------------------------- ready-only views
def _lockstep(name: str, seed: int):
    """Run the env and its ReadyOnly view side by side with the same actions; yield both results."""
    env, view = macmarl_envs.make(name), ReadyOnlyParallelEnv(macmarl_envs.make(name))
    rng = np.random.default_rng(seed)
    _, infos = env.reset(seed=seed)
    v_obs, v_infos = view.reset(seed=seed)
    yield None, (v_obs, None, None, None, v_infos), infos
    while env.agents:
        actions = parallel_actions(env, infos, rng)
        raw = env.step(actions)
        infos = raw[4]
        yield raw, view.step(actions), infos


@pytest.mark.parametrize("name", NAMES)
def test_ready_only_returns_only_ready_agents_and_the_env_returns(name: str):
    returns = dict.fromkeys(macmarl_envs.make(name).possible_agents, 0.0)
    delivered = dict.fromkeys(returns, 0.0)
    prev_ready = None
    steps = 0
    for raw, (obs, rew, term, trunc, infos), raw_infos in _lockstep(name, seed=3):
        ready = {a for a, i in raw_infos.items() if i["macro_ready"]}
        if raw is None:
            assert set(obs) == set(returns)  # everyone at reset
        else:
            steps += 1
            ended = any(raw[2].values()) or any(raw[3].values())
            assert set(obs) == (set(returns) if ended else ready)
            assert set(rew) == set(obs) == set(infos)
            assert set(term) == set(trunc) == set(returns)  # every live agent, every step
            for a, r in raw[1].items():
                returns[a] += r
            for a, r in rew.items():
                delivered[a] += r
                np.testing.assert_array_equal(obs[a], raw[0][a])
        prev_ready = ready
    assert steps > 1 and prev_ready is not None
    for a in returns:
        assert delivered[a] == pytest.approx(returns[a], rel=1e-12, abs=1e-12)


def test_ready_only_delivers_the_busy_steps_rewards_with_the_next_observation():
    pending = {}
    for raw, (obs, rew, *_), raw_infos in _lockstep("ovcA7", seed=1):
        if raw is None:
            pending = dict.fromkeys(obs, 0.0)
            continue
        for a, r in raw[1].items():
            pending[a] += r
        for a in obs:
            assert rew[a] == pytest.approx(pending[a], abs=1e-12)
            pending[a] = 0.0
    assert pending and all(v == 0.0 for v in pending.values())


@pytest.mark.parametrize("name", NAMES)
def test_ready_only_parallel_seed_test(name: str):
    parallel_seed_test(lambda: ReadyOnlyParallelEnv(macmarl_envs.make(name)), num_cycles=40)


@pytest.mark.parametrize("name", NAMES)
def test_ready_aec_pettingzoo_tests(name: str, capsys):
    api_test(ready_aec(macmarl_envs.make(name)), num_cycles=40)
    seed_test(lambda: ready_aec(macmarl_envs.make(name)), num_cycles=40)
    state_test(ready_aec(macmarl_envs.make(name)), macmarl_envs.make(name))
    render_test(lambda render_mode=None: ready_aec(macmarl_envs.make(name, render_mode=render_mode)))
    assert capsys.readouterr().out.strip()


def test_ready_aec_max_cycles_on_a_micro_env():
    module = SimpleNamespace(parallel_env=lambda **kw: macmarl_envs.make("bp6_micro", **kw),
                             env=lambda **kw: ready_aec(macmarl_envs.make("bp6_micro", **kw)))
    max_cycles_test(module)


def test_ready_aec_turns_are_the_macro_decisions_and_returns_match():
    seed = 5
    env = macmarl_envs.make("ovcA7")
    rng = np.random.default_rng(seed)
    _, infos = env.reset(seed=seed)
    decisions = {a: 1 for a in env.agents}  # reset counts as a decision
    ret, log = 0.0, []
    while env.agents:
        actions = parallel_actions(env, infos, rng)
        log.append(actions)
        _, rewards, _, _, infos = env.step(actions)
        ret += rewards["agent_0"]
        if env.agents:
            for a, i in infos.items():
                decisions[a] += i["macro_ready"]

    aec = ready_aec(macmarl_envs.make("ovcA7"))
    aec.reset(seed=seed)
    turns = dict.fromkeys(decisions, 0)
    got = dict.fromkeys(decisions, 0.0)
    queue = [dict(step) for step in log]
    for agent in aec.agent_iter():
        obs, reward, term, trunc, info = aec.last()
        got[agent] += reward
        if term or trunc:
            aec.step(None)
            continue
        turns[agent] += 1
        while agent not in queue[0]:  # the micro-steps where this agent was busy
            queue.pop(0)
        aec.step(queue[0].pop(agent))
        if not queue[0]:
            queue.pop(0)
    assert turns == decisions
    for a in got:
        assert got[a] == pytest.approx(ret, abs=1e-9)


class _NoContractEnv(ParallelEnv):
    metadata = {"name": "plain"}
    possible_agents = ["agent_0"]

    def reset(self, seed=None, options=None):
        self.agents = ["agent_0"]
        return {"agent_0": np.zeros(1, np.float32)}, {"agent_0": {}}

    def step(self, actions):
        return {}, {}, {}, {}, {}

    def observation_space(self, agent):
        return spaces.Box(-1, 1, (1,))

    def action_space(self, agent):
        return spaces.Discrete(2)


def test_views_name_what_is_missing_from_the_contract():
    with pytest.raises(ValueError, match=r"infos\['agent_0'\] has no 'macro_ready'.*MacroActionWrapper"):
        ReadyOnlyParallelEnv(_NoContractEnv()).reset()
    with pytest.raises(ValueError, match="macro_ready"):
        ready_aec(_NoContractEnv()).reset()
    with pytest.raises(TypeError, match="needs a PettingZoo ParallelEnv; int has no possible_agents"):
        ReadyOnlyParallelEnv(3)


def test_ready_only_names_a_ready_agent_without_action():
    view = ReadyOnlyParallelEnv(macmarl_envs.make("bp6"))
    view.reset(seed=0)
    with pytest.raises(ValueError, match="agent_1 is ready"):
        view.step({"agent_0": 0})


def test_render_accepts_and_ignores_a_mode_argument():
    env = macmarl_envs.make("bp6", render_mode="ansi")
    env.reset(seed=0)
    assert env.render("rgb_array") == env.render()


# ---------------------------------------------------------------------- MacroActionWrapper
class _Corridor(ParallelEnv):
    """Two agents on a line of cells 0..9; micro-actions 0 stay, 1 right, 2 left; reward -|x - 5| each."""

    metadata = {"name": "corridor"}
    possible_agents = ["agent_0", "agent_1"]

    def __init__(self, max_cycles: int = 12):
        self.max_cycles = max_cycles
        self._obs_space = spaces.Box(0, 9, (1,), np.float32)
        self._act_space = spaces.Discrete(3)

    def observation_space(self, agent):
        return self._obs_space

    def action_space(self, agent):
        return self._act_space

    def reset(self, seed=None, options=None):
        self.agents = list(self.possible_agents)
        self.x = {"agent_0": 0, "agent_1": 2}
        self.t = 0
        return self._obs(), {a: {"x": self.x[a]} for a in self.agents}

    def _obs(self):
        return {a: np.array([self.x[a]], np.float32) for a in self.agents}

    def step(self, actions):
        for a, u in actions.items():
            self.x[a] = int(np.clip(self.x[a] + {0: 0, 1: 1, 2: -1}[int(u)], 0, 9))
        self.t += 1
        rewards = {a: -abs(self.x[a] - 5) for a in self.agents}
        trunc = self.t >= self.max_cycles
        out = self._obs(), rewards, dict.fromkeys(self.agents, False), dict.fromkeys(self.agents, trunc), \
            {a: {"x": self.x[a]} for a in self.agents}
        if trunc:
            self.agents = []
        return out

    def state(self):
        return np.array([self.x["agent_0"], self.x["agent_1"]], np.float32)


def _right(ctx):
    return 1


def _at_goal(ctx):
    return ctx.obs[0] >= 4


def _below_goal(ctx):
    return ctx.obs[0] < 4


def _never(ctx):
    return False


def _wait(ctx):
    return 0


MACROS = [MacroAction("to_4", _right, done=_at_goal, can_start=_below_goal), MacroAction("wait", _wait)]


def test_macro_wrapper_steps_the_options_with_held_observations():
    env = MacroActionWrapper(_Corridor(), MACROS)
    obs, infos = env.reset(seed=0)
    assert env.action_space("agent_0") == spaces.Discrete(2)
    assert {a: i["macro_ready"] for a, i in infos.items()} == {"agent_0": True, "agent_1": True}
    assert [i["cur_macro"] for i in infos.values()] == [-1, -1]
    np.testing.assert_array_equal(infos["agent_0"]["action_mask"], [1, 1])
    # agent_0 walks 0 -> 4 (4 micro-steps), agent_1 walks 2 -> 4 (2 micro-steps), then waits.
    ready_log, obs_log, reward_log = [], [], []
    actions = {"agent_0": 0, "agent_1": 0}
    for _ in range(4):
        obs, rewards, _, _, infos = env.step(actions)
        ready_log.append([infos[a]["macro_ready"] for a in env.possible_agents])
        obs_log.append([float(obs[a][0]) for a in env.possible_agents])
        reward_log.append(rewards["agent_0"])
        assert rewards["agent_0"] == rewards["agent_1"]
        assert infos["agent_0"]["x"] == env.env.x["agent_0"]  # the wrapped env's info keys stay
        actions = {a: 1 for a in env.possible_agents if infos[a]["macro_ready"]}
    assert ready_log == [[False, False], [False, True], [False, True], [True, True]]
    assert obs_log == [[0, 2], [0, 4], [0, 4], [4, 4]]  # busy agents hold their last macro-observation
    # micro-step team rewards: mean of -|x-5| for x = (1,3), (2,4), (3,4), (4,4)
    assert reward_log == [-3.0, -2.0, -1.5, -1.0]
    assert infos["agent_1"]["cur_macro"] == 1
    np.testing.assert_array_equal(infos["agent_0"]["action_mask"], [0, 1])  # at the goal: to_4 cannot start


def test_macro_wrapper_bad_choices_name_the_agent_and_macro_action():
    env = MacroActionWrapper(_Corridor(), MACROS)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="agent_0 got macro-action 7, outside 0..1"):
        env.step({"agent_0": 7, "agent_1": 0})
    with pytest.raises(ValueError, match="agent_1 is ready"):
        env.step({"agent_0": 0})
    env = MacroActionWrapper(_Corridor(), MACROS)
    env.reset(seed=0)
    for _ in range(4):
        env.step({"agent_0": 0, "agent_1": 1})
    with pytest.raises(ValueError, match=r"agent_0 chose macro-action 0 \('to_4'\), whose initiation test is False"):
        env.step({"agent_0": 0, "agent_1": 1})
    with pytest.raises(ValueError, match="no macro-action of agent_0 can start"):
        MacroActionWrapper(_Corridor(), [MacroAction("never", _wait, can_start=_never)]).reset()


def test_macro_wrapper_truncates_an_option_that_never_terminates():
    stuck = [MacroAction("forever", _wait, done=_never, max_steps=3)]
    env = MacroActionWrapper(_Corridor(), stuck)
    env.reset(seed=0)
    with pytest.warns(RuntimeWarning, match="agent_0's macro-action 'forever' did not terminate within 3 micro-steps"):
        flags = [env.step({"agent_0": 0, "agent_1": 0})[4]["agent_0"] for _ in range(3)]
    assert [f["macro_ready"] for f in flags] == [False, False, True]
    assert flags[2]["macro_truncated"] is True and "macro_truncated" not in flags[1]
    env = MacroActionWrapper(_Corridor(), stuck, on_limit="raise")
    env.reset(seed=0)
    env.step({"agent_0": 0, "agent_1": 0})
    env.step({})
    with pytest.raises(RuntimeError, match="agent_0's macro-action 'forever' did not terminate within 3"):
        env.step({})


def test_macro_wrapper_pettingzoo_tests_and_pickle():
    parallel_api_test(MacroActionWrapper(_Corridor(), MACROS), num_cycles=12)
    api_test(parallel_to_aec(MacroActionWrapper(_Corridor(), MACROS)), num_cycles=12)
    seed_test(lambda: parallel_to_aec(MacroActionWrapper(_Corridor(), MACROS)), num_cycles=12)
    # parallel_seed_test samples without the mask: it applies where every option can always start.
    always = [MacroAction("to_4", _right, done=_at_goal), MacroAction("wait", _wait)]
    parallel_seed_test(lambda: MacroActionWrapper(_Corridor(), always), num_cycles=12)
    env = pickle.loads(pickle.dumps(MacroActionWrapper(_Corridor(), MACROS)))
    assert env.reset(seed=0)[1]["agent_0"]["macro_ready"] is True


def test_macro_wrapper_output_feeds_the_ready_only_view_and_the_adapter():
    from macmarl_envs.adapter import ParallelEnvCore

    view = ReadyOnlyParallelEnv(MacroActionWrapper(_Corridor(), MACROS))
    view.reset(seed=0)
    obs, rew, *_ = view.step({"agent_0": 0, "agent_1": 0})
    assert obs == {}
    obs, rew, *_ = view.step({})
    assert set(obs) == {"agent_1"} and rew["agent_1"] == -5.0  # -3 + -2, summed over its macro-action
    core = ParallelEnvCore(lambda: MacroActionWrapper(_Corridor(), MACROS), num_envs=2)
    core.reset(seed=0)
    res = core.step(np.zeros((2, 2), np.int64))
    assert core.asynchronous and res.ready.tolist() == [[False, False], [False, False]]
    assert res.reward.tolist() == [-3.0, -3.0]
