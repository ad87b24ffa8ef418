"""BoxPushing fidelity: golden replays, the spec's traces and optimal returns, quirks, errors.

The golden files (copied from shared/golden/boxpushing/) were recorded from the reference
implementation; every recorded field must be reproduced exactly, through the PettingZoo
view and through one batched core replaying all trajectories of a file side by side.
"""

from __future__ import annotations

import gzip
import json
import pickle
from pathlib import Path

import numpy as np
import pytest

import macmarl_envs
from env_helpers import assert_core_matches_parallel, stacked
from macmarl_envs.boxpushing import BoxPushingCore, BoxPushingEnv

GOLDEN_DIR = Path(__file__).parent / "data" / "golden" / "boxpushing"
GOLDEN_FILES = sorted(GOLDEN_DIR.glob("*.json.gz"))
AGENTS = ["agent_0", "agent_1"]
GT_SB0, GT_SB1, GT_BB0, GT_BB1, PUSH, T_L, T_R, STAY = range(8)
FORWARD, TURN_L, TURN_R, M_STAY = range(4)
NORTH, EAST, SOUTH, WEST = range(4)
# Spec 9: the optimal primitive sequence on bp6 (the joint move starts at step 5).
MICRO_OPTIMAL_BP6 = [(FORWARD, FORWARD)] * 2 + [(TURN_L, TURN_R)] + [(FORWARD, FORWARD)] * 3


def load_golden(path: Path) -> dict:
    with gzip.open(path, "rt") as fh:
        return json.load(fh)


def golden_env_name(data: dict) -> str:
    return f"bp{data['grid']}" + ("_micro" if data["env_id"] == "BP-v0" else "")


def raw_internals(core: BoxPushingCore) -> dict:
    """The golden files' debugging record: agents [x, y, o, last WP, pushing], boxes [x, y]."""
    snap = core.snapshot(0)
    flags = zip(snap["agent_orientations"], snap["last_waypoint"], snap["pushing"])
    cells = snap["agent_cells"].tolist()
    agents = [[c + 0.5, r + 0.5, int(o), int(w), int(p)] for (c, r), (o, w, p) in zip(cells, flags)]
    boxes = [[c + (1.0 if j == 2 else 0.5), r + 0.5] for j, (c, r) in enumerate(snap["box_cells"].tolist())]
    return {"agents": agents, "boxes": boxes}


def test_golden_files_are_all_present():
    names = sorted(p.name for p in GOLDEN_FILES)
    expected = sorted(f"bp{n}_{kind}_n5_seed0_scripted.json.gz" for n in (6, 8, 10) for kind in ("ma", "micro"))
    assert names == expected


# ---------------------------------------------------------------------------------- golden
@pytest.mark.parametrize("path", GOLDEN_FILES, ids=lambda p: p.name.split("_n5")[0])
def test_golden_replay_parallel_env(path: Path):
    data = load_golden(path)
    name = golden_env_name(data)
    for traj in data["trajectories"]:
        env = macmarl_envs.make(name)
        obs, infos = env.reset(seed=0)
        np.testing.assert_array_equal(stacked(obs, AGENTS), np.array(traj["reset"]["obs"], dtype=np.float32))
        assert [infos[a]["macro_ready"] for a in AGENTS] == [bool(x) for x in traj["reset"]["ready"]]
        assert env.core.state(np.float64)[0].tolist() == traj["reset"]["state"]
        ret = 0.0
        for step in traj["steps"]:
            where = f"{path.name} {traj['policy']} seed={traj['seed']} t={step['t']}"
            actions = {a: step["actions"][i] for i, a in enumerate(AGENTS) if step["actions"][i] >= 0}
            obs, rewards, terms, truncs, infos = env.step(actions)
            np.testing.assert_array_equal(stacked(obs, AGENTS), np.array(step["obs"], dtype=np.float32), err_msg=where)
            assert rewards == {a: step["reward"] for a in AGENTS}, where
            assert terms == {a: bool(step["done"]) for a in AGENTS}, where
            assert [infos[a]["macro_ready"] for a in AGENTS] == [bool(x) for x in step["ready"]], where
            assert [infos[a]["cur_macro"] for a in AGENTS] == step["cur_mac"], where
            assert env.core.state(np.float64)[0].tolist() == step["state"], where
            assert raw_internals(env.core) == step["raw"], where
            np.testing.assert_array_equal(env.state(), np.array(step["state"], dtype=np.float32), err_msg=where)
            ret += rewards["agent_0"]
        assert ret == traj["return"]
        assert len(traj["steps"]) == traj["length"]
        assert all(truncs.values()) == (traj["end"] == "truncated")
        assert env.agents == []


@pytest.mark.parametrize("autoreset", [True, False], ids=["autoreset", "manual_reset"])
@pytest.mark.parametrize("path", GOLDEN_FILES, ids=lambda p: p.name.split("_n5")[0])
def test_golden_replay_batched_core(path: Path, autoreset: bool):
    """All trajectories of a file at once; copies that ended keep stepping on filler actions."""
    data = load_golden(path)
    trajs = data["trajectories"]
    core = macmarl_envs.make_vec(golden_env_name(data), num_envs=len(trajs), autoreset=autoreset)
    reset_obs = np.array([t["reset"]["obs"] for t in trajs], dtype=np.float32)
    obs, ready = core.reset(seed=0)
    np.testing.assert_array_equal(obs, reset_obs)
    assert ready.all()
    assert core.state(np.float64).tolist() == [t["reset"]["state"] for t in trajs]
    filler = np.random.default_rng(0)
    longest = max(t["length"] for t in trajs)
    for t in range(longest):
        live = [k for k, tr in enumerate(trajs) if t < tr["length"]]
        actions = filler.integers(0, core.n_actions, size=(len(trajs), 2))
        actions = np.where(core.ready, actions, -1)
        for k in live:
            actions[k] = trajs[k]["steps"][t]["actions"]
        res = core.step(actions)
        for k in live:
            step = trajs[k]["steps"][t]
            where = f"{path.name} traj {k} t={step['t']}"
            np.testing.assert_array_equal(res.final_obs[k], np.array(step["obs"], dtype=np.float32), err_msg=where)
            assert res.reward[k] == step["reward"], where
            assert res.terminated[k] == bool(step["done"]), where
            assert res.final_ready[k].tolist() == [bool(x) for x in step["ready"]], where
            assert res.cur_macro[k].tolist() == step["cur_mac"], where
            last = t + 1 == trajs[k]["length"]
            assert res.truncated[k] == (last and trajs[k]["end"] == "truncated"), where
            if not last:
                np.testing.assert_array_equal(res.obs[k], res.final_obs[k])
                assert res.ready[k].tolist() == res.final_ready[k].tolist()
                assert core.state(np.float64)[k].tolist() == step["state"], where
            elif autoreset:  # already the first state of the next episode
                np.testing.assert_array_equal(res.obs[k], reset_obs[k])
                assert res.ready[k].all()
                assert core.state(np.float64)[k].tolist() == trajs[k]["reset"]["state"], where
            else:  # the ended copy waits for an explicit reset
                assert core.state(np.float64)[k].tolist() == step["state"], where
        if not autoreset and res.done.any():
            core.reset_envs(np.flatnonzero(res.done))


def test_busy_agents_inputs_are_ignored_whatever_their_value():
    data = load_golden(GOLDEN_DIR / "bp10_ma_n5_seed0_scripted.json.gz")
    noise = np.random.default_rng(1)
    for traj in data["trajectories"]:
        env = macmarl_envs.make("bp10")
        env.reset()
        for step in traj["steps"]:
            actions = {
                a: (step["actions"][i] if step["actions"][i] >= 0 else int(noise.integers(-5, 20)))
                for i, a in enumerate(AGENTS)
            }
            obs, rewards, _, _, infos = env.step(actions)
            np.testing.assert_array_equal(stacked(obs, AGENTS), np.array(step["obs"], dtype=np.float32))
            assert rewards["agent_0"] == step["reward"]
            assert [infos[a]["cur_macro"] for a in AGENTS] == step["cur_mac"]


# ---------------------------------------------------------------------------------- spec traces
def run_script(env: BoxPushingEnv, script) -> tuple[float, int, list]:
    """Step ``script(t, ready) -> (a0, a1)`` until the episode ends; returns (return, steps, log)."""
    _, infos = env.reset(seed=0)
    ret, log = 0.0, []
    while env.agents:
        ready = [infos[a]["macro_ready"] for a in AGENTS]
        joint = script(len(log), ready)
        actions = {a: joint[i] for i, a in enumerate(AGENTS) if ready[i]}
        obs, rewards, terms, truncs, infos = env.step(actions)
        ret += rewards["agent_0"]
        log.append((env.core.snapshot(0), stacked(obs, AGENTS), rewards["agent_0"], terms["agent_0"], infos))
    return ret, len(log), log


def optimal_macro(t: int, ready: list[bool]) -> tuple[int, int]:
    if t == 0:
        return GT_BB0, GT_BB1
    return (PUSH, PUSH) if all(ready) else (STAY, STAY)


def test_optimal_bp6_trace_matches_spec_table():
    ret, steps, log = run_script(BoxPushingEnv(size=6), optimal_macro)
    expected = [  # agent 0 (c, r, o), agent 1 (c, r, o), big box row, flags, reward, term
        ((1, 1, EAST), (4, 1, WEST), 3, (0, 0), -0.1, False),
        ((2, 1, EAST), (3, 1, WEST), 3, (0, 0), -0.1, False),
        ((2, 1, NORTH), (3, 1, NORTH), 3, (0, 0), -0.1, False),
        ((2, 2, NORTH), (3, 2, NORTH), 3, (1, 1), -0.1, False),
        ((2, 3, NORTH), (3, 3, NORTH), 4, (0, 0), -0.1, False),
        ((2, 4, NORTH), (3, 4, NORTH), 5, (1, 1), 299.9, True),
    ]
    assert steps == 6
    assert ret == pytest.approx(299.4, abs=1e-9)
    for (snap, obs, reward, term, infos), (a0, a1, big_row, flags, exp_reward, exp_term) in zip(log, expected):
        cells = snap["agent_cells"].tolist()
        oris = snap["agent_orientations"].tolist()
        assert (*cells[0], oris[0]) == a0 and (*cells[1], oris[1]) == a1
        assert snap["box_cells"][2, 1] == big_row
        assert tuple(int(infos[a]["macro_ready"]) for a in AGENTS) == flags
        assert reward == exp_reward and term == exp_term
    for t in (0, 1, 2):  # busy agents keep the reset observation 00100
        np.testing.assert_array_equal(log[t][1], [[0, 0, 1, 0, 0]] * 2)
    np.testing.assert_array_equal(log[3][1], [[0, 1, 0, 0, 0]] * 2)
    np.testing.assert_array_equal(log[5][1], [[0, 1, 0, 0, 0]] * 2)
    assert [[log[t][4][a]["cur_macro"] for a in AGENTS] for t in range(6)] == [[2, 3]] * 4 + [[4, 4]] * 2


@pytest.mark.parametrize(
    ("size", "optimal_steps", "optimal_return"), [(6, 6, 299.4), (8, 8, 299.2), (10, 11, 298.9)]
)
def test_optimal_returns(size: int, optimal_steps: int, optimal_return: float):
    ret, steps, log = run_script(BoxPushingEnv(size=size), optimal_macro)
    assert steps == optimal_steps
    assert ret == pytest.approx(optimal_return, abs=1e-9)
    assert log[-1][3]  # terminated by the big box
    assert log[-1][0]["box_cells"][2, 1] == size - 1


def test_optimal_micro_bp6():
    ret, steps, log = run_script(BoxPushingEnv(size=6, micro=True), lambda t, ready: MICRO_OPTIMAL_BP6[t])
    assert (steps, log[-1][3]) == (6, True)
    assert ret == pytest.approx(299.4, abs=1e-9)
    assert all(infos[a]["macro_ready"] for *_, infos in log for a in AGENTS)


def stale_waypoint_script(t: int, ready: list[bool]) -> tuple[int, int]:
    a0 = [GT_BB0, -1, -1, -1, T_L, PUSH, -1, T_R, PUSH][t] if t < 9 else STAY
    a1 = [GT_BB1, -1, -1, -1, STAY, STAY, STAY, STAY, PUSH][t] if t < 9 else STAY
    return a0, a1


def test_stale_waypoint_joint_push_q3_q4():
    ret, steps, log = run_script(BoxPushingEnv(size=6), stale_waypoint_script)
    assert steps == 10 and log[-1][3]
    assert ret == pytest.approx(299.0, abs=1e-9)
    snap = log[6][0]  # after step 7 agent 0 stands at the west wall, still labelled w2
    assert snap["agent_cells"][0].tolist() == [0, 2] and snap["last_waypoint"][0] == 2
    after_joint = log[8][0]  # step 9: agent 0 walks into s0's cell without moving it
    assert after_joint["agent_cells"][0].tolist() == [0, 3]
    assert after_joint["box_cells"][0].tolist() == [0, 3]
    assert after_joint["pushing"].all()


def test_stale_waypoint_fix_requires_standing_on_the_spots():
    ret, steps, log = run_script(BoxPushingEnv(size=6, fix_joint_push_position=True), stale_waypoint_script)
    assert not log[8][0]["pushing"].any()
    assert log[8][2] == -10.1  # agent 1 pushes the big box alone; agent 0 pushes s0 north
    assert log[8][0]["box_cells"][0].tolist() == [0, 4]
    assert steps == 10 and log[-1][2] == 19.9  # s0 delivered instead of the big box


def test_small_box_race():
    script = lambda t, ready: [(GT_SB0, GT_SB1), (-1, -1), (PUSH, PUSH), (-1, -1)][t]  # noqa: E731
    ret, steps, log = run_script(BoxPushingEnv(size=6), script)
    assert [int(log[1][4][a]["macro_ready"]) for a in AGENTS] == [1, 1]
    np.testing.assert_array_equal(log[1][1], [[1, 0, 0, 0, 0]] * 2)
    assert steps == 4 and log[-1][2] == 39.9
    assert ret == pytest.approx(39.6, abs=1e-9)


@pytest.mark.parametrize(
    ("size", "durations"),
    [(4, (2, 5, 3, 4)), (6, (2, 7, 4, 5)), (8, (3, 8, 5, 6)), (10, (4, 11, 7, 8))],
)
def test_waypoint_durations_from_the_start(size: int, durations: tuple[int, ...]):
    mirror = {GT_SB0: GT_SB1, GT_SB1: GT_SB0, GT_BB0: GT_BB1, GT_BB1: GT_BB0}
    for gt, expected in enumerate(durations):
        for agent in (0, 1):
            env = BoxPushingEnv(size=size)
            env.reset()
            target = gt if agent == 0 else mirror[gt]
            actions = {AGENTS[agent]: target, AGENTS[1 - agent]: STAY}
            steps = 0
            while True:
                _, _, _, _, infos = env.step(actions)
                steps += 1
                actions = {AGENTS[1 - agent]: STAY}
                if infos[AGENTS[agent]]["macro_ready"]:
                    break
            assert steps == expected, (size, agent, target)
            snap = env.core.snapshot(0)
            assert snap["last_waypoint"][agent] == target
            assert snap["agent_orientations"][agent] == NORTH


def test_reset_state_example_bp6():
    env = BoxPushingEnv(size=6)
    env.reset()
    agents = [0.5 / 6, 1.5 / 6, 0, 1, 0, 0, 5.5 / 6, 1.5 / 6, 0, 0, 0, 1]
    expected = agents + [0.5 / 6, 3.5 / 6, 5.5 / 6, 3.5 / 6, 3.0 / 6, 3.5 / 6]
    assert env.core.state(np.float64)[0].tolist() == expected
    assert env.state().dtype == np.float32 and env.state_space.contains(env.state())


# ---------------------------------------------------------------------------------- quirks
def core_at(size: int, **kw) -> BoxPushingCore:
    core = BoxPushingCore(num_envs=1, size=size, autoreset=False, **kw)
    core.reset(seed=0)
    return core


def place_agent(core: BoxPushingCore, agent: int, cell: tuple[int, int], orientation: int) -> None:
    core._pos[0, agent] = cell
    core._ori[0, agent] = orientation


def test_planner_sees_only_s0_row_q1():
    # s0 already pushed one row north: the big box's row is no longer an obstacle row.
    for fixed, expected_cell in ((False, [4, 4]), (True, [4, 5])):
        core = core_at(8, fix_planner_obstacles=fixed)
        core._box[0, 0, 1] = 5
        place_agent(core, 1, (4, 5), SOUTH)
        core.step([[STAY, GT_BB1]])
        # Faithful: walks south into the big box's right cell; fixed: turns east instead.
        assert core.snapshot()["agent_cells"][1].tolist() == expected_cell
        assert core.snapshot()["agent_orientations"][1] == (SOUTH if not fixed else EAST)


def test_planner_walks_outside_the_grid_q2_and_push_outward_never_ends():
    core = core_at(6)
    place_agent(core, 0, (0, 4), WEST)
    core.step([[GT_SB0, STAY]])  # s0 blocks the way south; west is free of charge
    assert core.snapshot()["agent_cells"][0].tolist() == [-1, 4]
    core = core_at(6)
    place_agent(core, 0, (-1, 4), WEST)
    core.step([[PUSH, STAY]])
    for _ in range(20):
        res = core.step([[-1, STAY]])
        assert not res.final_ready[0, 0]
    assert core.snapshot()["agent_cells"][0].tolist() == [-22, 4]
    assert core._obs[0, 0].tolist() == [0, 0, 1, 0, 0]  # its held observation is never refreshed


def test_lone_push_under_the_big_box_bumps_q6():
    core = core_at(6)
    place_agent(core, 0, (2, 2), NORTH)
    res = core.step([[PUSH, STAY]])
    assert res.reward[0] == -10.1 and res.final_ready[0].all()
    assert core.snapshot()["agent_cells"][0].tolist() == [2, 2]


def test_goto_current_waypoint_turns_north_for_free_q7():
    core = core_at(6)
    place_agent(core, 0, (2, 2), SOUTH)
    res = core.step([[GT_BB0, STAY]])
    assert res.final_ready[0, 0] and core.snapshot()["agent_orientations"][0] == NORTH
    assert core.snapshot()["last_waypoint"][0] == GT_BB0


def test_push_sideways_into_a_box_and_into_a_wall_costs_the_penalty():
    core = core_at(6)
    place_agent(core, 0, (1, 3), WEST)  # s0 is at (0, 3)
    place_agent(core, 1, (5, 1), EAST)  # facing the east wall
    res = core.step([[PUSH, PUSH]])
    assert res.reward[0] == -20.1 and res.final_ready[0].all()
    assert core.snapshot()["box_cells"][0].tolist() == [0, 3]


def test_micro_push_flags_are_sticky_q14():
    for fixed in (False, True):
        core = core_at(6, micro=True, fix_sticky_micro_push=fixed)
        for joint in MICRO_OPTIMAL_BP6[:5]:  # up to and including the first joint move
            core.step([joint])
        assert core.snapshot()["box_cells"][2].tolist() == [2, 4]
        res = core.step([[M_STAY, M_STAY]])  # deviating after one joint move
        cells = core.snapshot()["agent_cells"]
        if fixed:
            assert cells[:, 1].tolist() == [3, 3]
        else:
            assert cells[:, 1].tolist() == [4, 4]  # walked north into the big box's cells
        assert core.snapshot()["box_cells"][2].tolist() == [2, 4] and not res.terminated[0]


def test_agents_share_cells_and_do_not_see_each_other_there_q20():
    core = core_at(6)
    for _ in range(8):
        core.step(np.where(core.ready, [[GT_BB1, GT_BB1]], -1))
    cells = core.snapshot()["agent_cells"]
    assert cells[0].tolist() == cells[1].tolist() == [3, 2]
    assert core._obs[0, :, 4].tolist() == [0, 0]


def test_teammate_ahead_bit():
    core = core_at(6)
    place_agent(core, 0, (2, 1), EAST)
    place_agent(core, 1, (3, 1), WEST)
    core.step([[STAY, STAY]])
    assert core._obs[0].tolist() == [[0, 0, 0, 0, 1], [0, 0, 0, 0, 1]]


def test_observations_are_copies_q17():
    env = BoxPushingEnv(size=6)
    obs, _ = env.reset()
    obs["agent_0"][:] = 7.0
    obs2, *_ = env.step({"agent_0": GT_BB0, "agent_1": GT_BB1})
    assert obs2["agent_0"].tolist() == [0, 0, 1, 0, 0]


def test_random_init_uses_the_env_generator_and_is_reproducible():
    np.random.seed(7)
    global_state = np.random.get_state()[1].copy()
    a, b = BoxPushingEnv(size=8, random_init=True), BoxPushingEnv(size=8, random_init=True)
    starts = set()
    for seed in range(6):
        a.reset(seed=seed)
        b.reset(seed=seed)
        np.testing.assert_array_equal(a.state(), b.state())
        cells = a.core.snapshot()["agent_cells"]
        assert (cells[:, 1] <= 8 // 2 - 2).all()
        starts.add(a.state().tobytes())
    assert len(starts) > 1
    np.testing.assert_array_equal(np.random.get_state()[1], global_state)


@pytest.mark.parametrize(
    "options",
    [
        {"size": 8, "random_init": True},
        {"size": 6, "fix_planner_obstacles": True, "fix_joint_push_position": True},
        {"size": 6, "micro": True, "random_init": True, "fix_sticky_micro_push": True},
    ],
    ids=["random_init", "macro_fixes", "micro_fixes"],
)
def test_batched_core_equals_parallel_env_with_options(options: dict):
    assert_core_matches_parallel(
        lambda B: BoxPushingCore(num_envs=B, max_cycles=20, **options),
        lambda: BoxPushingEnv(max_cycles=20, **options),
        n_steps=60,
    )


def test_stepping_after_the_end_raises_q9():
    env = BoxPushingEnv(size=6, max_cycles=2)
    env.reset()
    env.step({"agent_0": STAY, "agent_1": STAY})
    *_, truncs, _ = env.step({"agent_0": STAY, "agent_1": STAY})
    assert all(truncs.values()) and env.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        env.step({"agent_0": STAY, "agent_1": STAY})


# ---------------------------------------------------------------------------------- errors
@pytest.mark.parametrize("size", [5, 7, 2, 0, -4, 6.0, "6", True])
def test_bad_sizes_are_rejected_q15_q16(size):
    with pytest.raises(ValueError, match="size"):
        BoxPushingEnv(size=size)


@pytest.mark.parametrize("value", [-1, 8, 100])
def test_out_of_range_macro_action_names_agent_and_value(value: int):
    env = BoxPushingEnv(size=6)
    env.reset()
    with pytest.raises(ValueError, match=rf"agent_1.*{value}"):
        env.step({"agent_0": STAY, "agent_1": value})


def test_out_of_range_micro_action_and_batched_core_errors():
    env = BoxPushingEnv(size=6, micro=True)
    env.reset()
    with pytest.raises(ValueError, match=r"agent_0.*4"):
        env.step({"agent_0": 4, "agent_1": 0})
    core = macmarl_envs.make_vec("bp6", num_envs=3)
    core.reset(seed=0)
    with pytest.raises(ValueError, match=r"env 2 agent_0.*-1"):
        core.step([[7, 7], [7, 7], [-1, 7]])
    with pytest.raises(ValueError, match="shape"):
        core.step([[7, 7]])


@pytest.mark.parametrize("name", ["big_box_reward", "penalty", "step_reward", "small_box_reward"])
def test_bad_reward_parameters_are_rejected(name: str):
    with pytest.raises(ValueError, match=name):
        BoxPushingEnv(size=6, **{name: float("nan")})
    with pytest.raises(ValueError, match=name):
        BoxPushingEnv(size=6, **{name: "lots"})


def test_reward_parameters_are_used():
    env = BoxPushingEnv(size=6, small_box_reward=5.0, step_reward=-1.0)
    script = lambda t, ready: [(GT_SB0, GT_SB1), (-1, -1), (PUSH, PUSH), (-1, -1)][t]  # noqa: E731
    ret, steps, log = run_script(env, script)
    assert log[-1][2] == -1.0 + 5.0 + 5.0 and ret == 6.0


def test_pickle_mid_episode_continues_identically():
    env = BoxPushingEnv(size=8)
    env.reset(seed=3)
    env.step({"agent_0": GT_SB0, "agent_1": GT_BB1})
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(5):
        acts = {a: STAY for a, i in zip(AGENTS, env.core.ready[0]) if i}
        out1, out2 = env.step(acts), clone.step(acts)
        np.testing.assert_array_equal(stacked(out1[0], AGENTS), stacked(out2[0], AGENTS))
        assert out1[1] == out2[1]


def test_render_modes_draw_the_layout():
    env = BoxPushingEnv(size=6, render_mode="ansi")
    env.reset()
    assert env.render() == "\n".join(["......", "......", "s.BB.s", "w.ww.w", "0....1", "......"])
    micro = BoxPushingEnv(size=6, micro=True, render_mode="ansi")
    micro.reset()
    assert micro.render().splitlines()[3] == "......"
    img = BoxPushingEnv(size=6, render_mode="rgb_array")
    img.reset()
    frame = img.render()
    assert frame.shape == (144, 144, 3) and frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) >= 7  # floor, goal, lines, waypoint, 2 boxes, agents
    with pytest.raises(ValueError, match="render mode"):
        img.core.render_frame(0, "svg")


def test_random_macro_play_matches_the_spec_statistics():
    """Uniform random macro-actions on bp6: mean return about +3.4, ~91-95 % single small box."""
    core = macmarl_envs.make_vec("bp6", num_envs=2000)
    core.reset(seed=0)
    rng = np.random.default_rng(0)
    returns = np.zeros(core.num_envs)
    finished = np.zeros(core.num_envs, dtype=bool)
    final_reward = np.zeros(core.num_envs)
    while not finished.all():
        res = core.step(rng.integers(0, 8, size=(core.num_envs, 2)))
        returns += np.where(finished, 0.0, res.reward)
        newly = res.done & ~finished
        final_reward[newly] = res.reward[newly]
        finished |= res.done
    small_box_end = np.isin(np.round(final_reward), [20.0, 10.0, 0.0]) & (final_reward != -0.1)
    assert 1.0 < returns.mean() < 6.0
    assert 0.85 < small_box_end.mean() < 0.97
