"""Overcooked behaviour: scripted solutions (spec 14, test vector A1), the spec's other test
vectors (A2 phantom agent, A3 large "chopped" start, A4 no timeout), the micro env, state,
rendering and the example script."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import macmarl_envs
from macmarl_envs.overcooked.scripts import PLAN_A as SCRIPT_A
from macmarl_envs.overcooked.scripts import PLAN_BC as SCRIPT_BC
from macmarl_envs.overcooked.scripts import ScriptedTeam

ROOT = Path(__file__).resolve().parents[1]


def play(name: str, queues, max_steps: int | None = None, **kwargs):
    """Plays the agents' queues of macro-actions (:class:`ScriptedTeam`). Returns (env, log,
    return, T, delivered); ``log[t]`` lists (agent, macro name, position) of the macro-actions
    that ended at step t+1."""
    env = macmarl_envs.make(name, **kwargs)
    names = env.core.action_names
    team = ScriptedTeam(env, queues)
    obs, infos = env.reset(seed=0)
    log, total, t = [], 0.0, 0
    a0 = env.core.family.agent0
    while env.agents and (max_steps is None or t < max_steps):
        obs, rewards, terms, _, infos = env.step(team.act(obs, infos))
        t += 1
        total += rewards["agent_0"]
        pos = env.core.kitchen.pos[0]
        log.append([(i, names[infos[a]["cur_macro"]], tuple(int(v) for v in pos[a0 + i]), rewards[a])
                    for i, a in enumerate(env.possible_agents) if infos[a]["macro_ready"]])
        if terms["agent_0"]:
            return env, log, total, t, True
    return env, log, total, t, False


def test_spec_a1_scripted_solution_on_map_a():
    env, log, total, T, delivered = play("ovcA7", SCRIPT_A)
    assert delivered and T == 28
    assert total == pytest.approx(230 - 0.1 * T) and round(total, 6) == 227.2
    ends = {t + 1: {(i, m, p) for i, m, p, _ in entries if m != "stay"} for t, entries in enumerate(log)}
    expected = {
        2: {(2, "get tomato", (1, 5))},
        4: {(0, "get lettuce", (1, 5)), (1, "get plate 1", (5, 5))},
        8: {(2, "go to knife 2", (2, 1))},
        9: {(0, "go to knife 1", (1, 1))},
        11: {(2, "chop", (2, 1))},
        12: {(0, "chop", (1, 1))},
        13: {(1, "go to knife 2", (2, 1)), (0, "down", (1, 1))},
        14: {(0, "down", (1, 1))},
        15: {(0, "down", (1, 1))},
        16: {(0, "right", (1, 2)), (2, "get onion", (2, 5))},
        17: {(1, "go to knife 1", (1, 1))},
        21: {(2, "go to knife 2", (2, 1))},
        24: {(2, "chop", (2, 1))},
        25: {(2, "down", (3, 1))},
        26: {(1, "go to knife 2", (2, 1)), (2, "down", (4, 1))},
        28: {(1, "deliver", (3, 1))},
    }
    assert {t: e for t, e in ends.items() if e} == expected
    rewards = [entries[0][3] if entries else None for entries in log]
    step_rewards = [env_r for env_r in rewards if env_r is not None]
    assert sorted(set(step_rewards)) == [-0.1, 9.9, 199.9]
    assert [t + 1 for t, e in enumerate(log) if e and e[0][3] == 9.9] == [11, 12, 24]


@pytest.mark.parametrize("name, steps", [("ovcB7", 53), ("ovcC7", 54)])
def test_scripted_solution_on_maps_b_and_c(name: str, steps: int):
    _, log, total, T, delivered = play(name, SCRIPT_BC)
    assert delivered and T == steps
    assert total == pytest.approx(230 - 0.1 * T)  # three chops, one correct delivery (spec 14)
    chops = [t + 1 for t, e in enumerate(log) if e and e[0][3] == pytest.approx(9.9)]
    assert len(chops) == 3


def test_spec_a2_phantom_agent():
    queues = [["stay"] * 4 + ["right"] * 3, ["stay"] * 7, ["down"] * 4 + ["stay"] * 3]
    env = macmarl_envs.make("ovcA7")
    index = {n: i for i, n in enumerate(env.core.action_names)}
    obs, _ = env.reset(seed=0)
    a0, S = env.core.family.agent0, env.core.kitchen
    agent2_path, agent0_path = [], []
    for t in range(7):
        _, _, _, _, infos = env.step({a: index[queues[i][t]] for i, a in enumerate(env.agents)})
        assert all(infos[a]["macro_ready"] for a in env.agents)  # every macro lasts one step
        agent2_path.append(tuple(int(v) for v in S.pos[0, a0 + 2]))
        agent0_path.append(tuple(int(v) for v in S.pos[0, a0]))
        if t >= 2:  # from agent 2's third move on it is out of agent 0's 5x5 window
            assert (env.core._obs[0, 0, 23:25] == 0).all()
    assert agent2_path[:4] == [(2, 4), (3, 4), (4, 4), (5, 4)]
    # agent 0 believes agent 2 stands on its start cell (1,4) (a phantom) and will not enter it
    assert tuple(S.belief[0, 0, a0 + 2]) == (1, 4)
    assert agent0_path[4:] == [(1, 3), (1, 3), (1, 3)]


def test_spec_a3_large_ingredients_start_chopped():
    agent1 = ["stay"] * 3 + ["get A", "go to knife 1", "chop", "get A", "deliver", "get A", "go to knife 1", "chop",
                             "get A", "deliver"]
    queues = [["down"] * 6, agent1, ["down"] * 6, [], [], []]
    env, log, total, T, _ = play("ovcA11_N6", queues, max_steps=60)
    ends = {}
    for t, entries in enumerate(log):
        for i, m, p, r in entries:
            if i == 1 and m != "stay":
                ends.setdefault(m, []).append((t + 1, p, r))
    assert ends["get A"][0][:2] == (7, (1, 9))
    assert ends["go to knife 1"][0][:2] == (16, (1, 1))
    assert ends["chop"][0] == (17, (1, 1), pytest.approx(-0.1))  # a no-op: A counts as chopped (Q1)
    assert ends["get A"][1][0] == 18
    assert ends["deliver"][0] == (23, (5, 1), pytest.approx(-5.1))  # wrong delivery refreshes A
    rewards = [e[0][3] for e in log if e]
    assert pytest.approx(9.9) in rewards  # the refreshed A is genuinely unchopped: +10 on the third chop
    assert ends["deliver"][1][2] == pytest.approx(-5.1)
    fixed = macmarl_envs.make("ovcA11_N6", unchopped_start=True)
    fixed.reset(seed=0)
    assert not fixed.core.kitchen.chopped.any()


def test_spec_a4_no_macro_timeout():
    env, log, _, _, _ = play("ovcA11_N6", [["get A"], [], [], [], [], []], max_steps=40)
    a0 = env.core.family.agent0
    assert tuple(env.core.kitchen.pos[0, a0]) == (1, 5)
    assert not env.core.ready[0, 0]  # still waiting in front of agent 1 at (1,6)
    assert all(i != 0 for entries in log for i, *_ in entries)


def test_micro_env_observes_beliefs_and_chops_by_bumping():
    env = macmarl_envs.make("ovcA7_micro")
    assert env.action_space("agent_0").n == 5 and env.core.obs_dim == 32
    obs, _ = env.reset(seed=0)
    # The belief vector: remembered positions of everything (tomato at (0,5) out of agent 0's view).
    assert obs["agent_0"][0:2].tolist() == pytest.approx([0.0, 5 / 7])
    right, down, left, up, stay = range(5)
    plan = [(stay, stay, right), (stay, stay, up)]  # agent 2 picks up the tomato
    plan += [(stay, stay, down), (stay, stay, left), (stay, stay, left), (stay, stay, left)]
    for actions in plan:
        _, rewards, _, _, infos = env.step(dict(zip(env.agents, actions)))
        assert all(infos[a]["macro_ready"] for a in env.agents)
        assert [infos[a]["cur_macro"] for a in env.agents] == list(actions)
    S, a0 = env.core.kitchen, env.core.family.agent0
    assert tuple(S.pos[0, a0 + 2]) == (2, 2) and S.holding[0, 2] == 0  # carrying the tomato


def test_global_state_is_the_truth():
    for name, dim in (("ovcA7", 25), ("ovcA11_N6", 48)):
        env = macmarl_envs.make(name)
        env.reset(seed=0)
        state = env.state()
        assert state.shape == (dim,)
        pos = env.core.kitchen.pos[0]
        n_ing = env.core.family.n_ingredients
        assert state[0:2].tolist() == pytest.approx((pos[0] / env.core.family.size).tolist())
        assert state[3 * n_ing : 3 * n_ing + 2].tolist() == pytest.approx((pos[n_ing] / env.core.family.size).tolist())


def test_rgb_frames_show_the_kitchen_changing():
    env = macmarl_envs.make("ovcA7", render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (7 * 40, 7 * 40, 3) and first.dtype == np.uint8
    colours = {tuple(first[row, col]) for row in range(0, 280, 5) for col in range(0, 280, 5)}
    assert len(colours) > 8
    right = env.core.action_names.index("right")
    env.step({"agent_0": right, "agent_1": right, "agent_2": right})
    assert (env.render() != first).any()


def test_example_script_writes_a_gif_and_a_strip(tmp_path: Path):
    spec = importlib.util.spec_from_file_location("render_episode", ROOT / "examples" / "render_episode.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    frames, total = module.play("ovcA7", "scripted", 200, 0)
    assert len(frames) == 29 and round(total, 6) == 227.2
    module.main(["--env", "ovcBR7", "--policy", "random", "--steps", "8", "--out", str(tmp_path / "e.gif")])
    module.main(["--steps", "6", "--every", "2", "--out", str(tmp_path / "s.png")])
    assert (tmp_path / "e.gif").stat().st_size > 0 and (tmp_path / "s.png").stat().st_size > 0


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"family": "medium"}, "family"),
        ({"map_type": "D"}, "map_type"),
        ({"family": "large", "micro": True}, "micro-action version exists for the small"),
        ({"task": 9}, "task must be in 0..6"),
        ({"rewards": {"bonus": 1.0}}, "unknown reward entries"),
        ({"layout": ["#"]}, "1x1"),
    ],
)
def test_bad_constructor_arguments_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        macmarl_envs.overcooked.OvercookedCore(**kwargs)


def test_reward_table_and_task_are_parameters():
    _, _, total, T, delivered = play("ovcA7", SCRIPT_A, rewards={"correct delivery": 100.0, "step penalty": -1.0})
    assert delivered and T == 28 and total == pytest.approx(100 + 30 - 28)
    # task 0 (tomato salad): only the tomato's chop pays, and the three-ingredient dish is wrong
    _, log, total, _, delivered = play("ovcA7", SCRIPT_A, max_steps=40, task=0)
    assert not delivered and [t + 1 for t, e in enumerate(log) if e and e[0][3] == pytest.approx(9.9)] == [11]


def test_micro_env_chop_reward_and_decaying_memory_q8():
    env = macmarl_envs.make("ovcA7_micro")
    env.reset(seed=0)
    right, down, left, up, stay = range(5)
    # agent 2: fetch the tomato, put it on knife 2, chop it three times, walk away
    moves = [right, up, down, left, left, left, left, left, left, left, left, right, right, right]
    rewards, progress = [], []
    for a in moves:
        obs, r, _, _, _ = env.step({"agent_0": stay, "agent_1": stay, "agent_2": a})
        rewards.append(r["agent_2"])
        progress.append(float(obs["agent_2"][2]))
    assert rewards[10] == pytest.approx(9.9) and rewards.count(pytest.approx(9.9)) == 1
    assert progress[8:11] == pytest.approx([1 / 3, 2 / 3, 1.0])
    # out of view the remembered progress is divided by 3 every step (Q8)
    assert progress[11:] == pytest.approx([1.0, 1 / 3, 1 / 9])


def test_every_overcooked_name_is_registered():
    small = {f"ovc{m}{r}7" for m in "ABC" for r in ("", "R")}
    large = {f"ovc{m}{r}11_N6" for m in "ABC" for r in ("", "R")}
    micro = {f"{n}_micro" for n in small}
    names = {n for n in macmarl_envs.list_envs() if n.startswith("ovc")}
    assert names == small | large | micro
    for name in names:
        core = macmarl_envs.make_vec(name, num_envs=1)
        assert core.max_cycles == (400 if name in large else 200)
        assert core.n_agents == (6 if name in large else 3)
        if name in micro:
            assert core.n_actions == 5
        else:  # spec 8.1: 14 / 21 macro-actions, one more ("go to counter") on maps B and C
            assert core.n_actions == (21 if name in large else 14) + (name[3] != "A")
