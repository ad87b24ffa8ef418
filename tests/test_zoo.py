"""The policy zoo: every shipped entry loads, plays a plain PettingZoo loop and reproduces its
recorded return; the metadata says where it came from; adding an entry is one call."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import macmarl_envs
from macmarl import zoo
from macmarl.playback import evaluate_episodes
from macmarl.policy import PolicyError
from macmarl.reporting.stats import SOLVED_THRESHOLDS
from macmarl.zoo.build import add_entry

BOXPUSHING = ["acac/bp10", "acac/bp6", "acac/bp8"]
SHIPPED = zoo.available()  # entries added later (python -m macmarl.zoo.build) are checked the same way
CHECK_EPISODES = 10
# A solved BoxPushing team returns the optimum on every episode (SE 0): allow one step penalty.
TOLERANCE = 0.1


def test_the_zoo_ships_the_boxpushing_teams():
    assert set(BOXPUSHING) <= set(SHIPPED) and SHIPPED == sorted(SHIPPED)
    data = Path(zoo.__file__).parent / "data"
    assert sum(p.stat().st_size for p in data.glob("*.pt")) < 400_000  # actor weights only


@pytest.mark.parametrize("name", SHIPPED)
def test_entry_reproduces_its_recorded_return(name: str):
    entry = zoo.info(name)
    policy = zoo.load(name, seed=entry["eval"]["seed"])
    returns = evaluate_episodes(policy.env, policy, CHECK_EPISODES, entry["eval"]["seed"],
                                max_cycles=entry["config"]["env"]["max_len"])
    recorded, se = entry["eval"]["mean"], entry["eval"]["se"]
    # Within 3 standard errors of a CHECK_EPISODES-episode mean (from the recorded episodes' spread).
    allowed = max(3 * se * math.sqrt(entry["eval"]["episodes"] / CHECK_EPISODES), TOLERANCE)
    assert abs(returns.mean() - recorded) <= allowed
    if entry["env"] in SOLVED_THRESHOLDS:  # the shipped BoxPushing teams are solved ones
        assert (returns >= SOLVED_THRESHOLDS[entry["env"]]).all()
        assert entry["eval"]["solved"] == entry["eval"]["episodes"] == 100


@pytest.mark.parametrize("name", SHIPPED)
def test_metadata_names_the_run_it_came_from(name: str):
    entry = zoo.info(name)
    algo, env = name.split("/")
    assert (entry["algo"], entry["env"], entry["config"]["env"]["name"]) == (algo, env, env)
    assert entry["train_command"] == f"macmarl-train env={env} algo={algo} seed={entry['seed']}"
    assert entry["timesteps"] >= 500_000 and entry["code"] not in ("", "unknown")
    assert entry["training"]["final_return"] >= SOLVED_THRESHOLDS.get(env, -math.inf)


def test_plain_pettingzoo_loop_with_a_zoo_policy():
    env = macmarl_envs.make("bp10")
    policy = zoo.load("acac", "bp10")
    obs, infos = env.reset(seed=0)
    policy.reset()
    total, steps = 0.0, 0
    while env.agents:
        actions = policy.act(obs, infos)
        assert set(actions) == {a for a in env.possible_agents if infos[a]["macro_ready"]}
        obs, rewards, terminations, truncations, infos = env.step(actions)
        total += rewards["agent_0"]
        steps += 1
    assert terminations["agent_0"] and total >= SOLVED_THRESHOLDS["bp10"] and steps < 20


def test_unknown_entries_are_named_with_the_known_ones():
    with pytest.raises(PolicyError) as refused:
        zoo.load("mappo", "bp10")
    assert str(refused.value) == f"no zoo policy mappo/bp10; the zoo holds {', '.join(SHIPPED)}"


def test_adding_an_entry_is_one_call(tmp_path: Path):
    from macmarl.trainer import run_training
    from train_config_helpers import compose_config

    run = tmp_path / "seed3"
    run_training(compose_config(["env=bp6", "seed=3", "logger=disabled", "logger.progress=none", "train.n_env=4",
                                 "train.train_freq=4", "train.eval_freq=8", "train.max_iterations=2"]), run)
    entry = add_entry(run, episodes=6, zoo_dir=tmp_path / "zoo")
    assert sorted(p.name for p in (tmp_path / "zoo").iterdir()) == ["acac_bp6.json", "acac_bp6.pt"]
    written = json.loads((tmp_path / "zoo" / "acac_bp6.json").read_text())
    assert written == json.loads(json.dumps(entry)) and written["eval"]["episodes"] == 6
    assert written["source_run"] == "seed3" and written["seed"] == 3
    assert np.isfinite(written["eval"]["mean"])
    with pytest.raises(ValueError, match="already holds acac/bp6"):
        add_entry(run, episodes=6, zoo_dir=tmp_path / "zoo")


def test_act_names_what_is_wrong_with_its_input():
    policy = zoo.load("acac", "bp6")
    obs, infos = macmarl_envs.make("bp6").reset(seed=0)
    with pytest.raises(ValueError, match=r"no observation/info for \['agent_1'\]"):
        policy.act({"agent_0": obs["agent_0"]}, infos)
    with pytest.raises(ValueError, match=r"observations have shape \(4,\), expected \(5,\)"):
        policy.act({a: o[:4] for a, o in obs.items()}, infos)


def test_a_policy_not_reset_between_episodes_says_so():
    policy = zoo.load("acac", "bp6")
    env = macmarl_envs.make("bp6")
    obs, infos = env.reset(seed=0)
    ready_all = {a: {**infos[a], "macro_ready": True} for a in infos}
    for _ in range(100):  # bp6 episodes last at most 100 micro-steps
        policy.act(obs, ready_all)
    with pytest.raises(ValueError, match="call reset"):
        policy.act(obs, ready_all)
