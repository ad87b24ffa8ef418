"""The policy zoo: every shipped entry loads, plays a plain PettingZoo loop and reproduces its
recorded return; the metadata says where it came from; adding an entry is one call."""

from __future__ import annotations

import json
import shlex
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

import macmarl_envs
from macmarl import zoo
from macmarl.playback import evaluate_episodes
from omegaconf import OmegaConf

from macmarl.policy import PolicyError, read_policy_file
from macmarl.reporting.stats import SOLVED_THRESHOLDS
from macmarl.train import compose_config
from macmarl.zoo.build import NOT_IN_COMMAND, add_entry, command_from_config, flat_config

BOXPUSHING = ["acac/bp10", "acac/bp6", "acac/bp8"]
SHIPPED = zoo.available()  # entries added later (python -m macmarl.zoo.build) are checked the same way


def test_the_zoo_ships_the_boxpushing_teams():
    assert set(BOXPUSHING) <= set(SHIPPED) and SHIPPED == sorted(SHIPPED)
    data = Path(zoo.__file__).parent / "data"
    assert all(p.stat().st_size < 200_000 for p in data.glob("*.pt"))  # actor weights only (a checkpoint: MBs)


@pytest.mark.parametrize("name", SHIPPED)
def test_entry_replays_its_recorded_episodes_exactly(name: str):
    entry = zoo.info(name)
    ev = entry["eval"]
    policy = zoo.load(name, seed=ev["seed"])
    returns = evaluate_episodes(policy.env, policy, ev["episodes"], ev["seed"],
                                max_cycles=entry["config"]["env"]["max_len"])
    assert returns.tolist() == ev["returns"]  # the same seeds, the same sampling draws: the same episodes
    assert len(ev["returns"]) == ev["episodes"] and returns.mean() == ev["mean"]
    if entry["env"] in SOLVED_THRESHOLDS:  # the shipped BoxPushing teams are solved ones
        assert ev["solved"] == ev["episodes"] == 100


@pytest.mark.parametrize("name", SHIPPED)
def test_metadata_names_what_the_entry_holds_and_how_it_was_trained(name: str):
    entry = zoo.info(name)
    algo, env = name.split("/")
    assert (entry["algo"], entry["env"], entry["config"]["env"]["name"]) == (algo, env, env)
    with resources.as_file(resources.files(zoo) / "data" / f"{algo}_{env}.pt") as path:
        weights = read_policy_file(path)
    assert entry["timesteps"] == weights["timesteps"] >= 500_000 and entry["checkpoint"] in ("last", "best")
    # The command composes the recorded config (settings today's schema dropped cannot be named).
    command = shlex.split(entry["train_command"])
    assert command[0] == "macmarl-train" and command[1:4] == [f"env={env}", f"algo={algo}", f"seed={entry['seed']}"]
    composed = flat_config(OmegaConf.to_container(compose_config(command[1:]), resolve=True))
    recorded = flat_config(entry["config"])
    assert {k: v for k, v in recorded.items() if k in composed and k not in NOT_IN_COMMAND} == \
        {k: composed[k] for k in recorded if k in composed and k not in NOT_IN_COMMAND}
    # The run's code version where the run recorded one, else null with the reason; never "unknown".
    assert entry["code"] not in ("", "unknown") and entry["code_source"]
    assert entry["built_from"] not in (None, "", "unknown")


def test_the_train_command_composes_the_config_it_was_made_from():
    config = OmegaConf.to_container(compose_config(
        ["env=ovcA11_N6", "seed=2", "++env.kwargs.unchopped_start=true", "algo.a_lr=0.001",
         "train.precision=bf16", "run_dir=somewhere"]), resolve=True)
    command = command_from_config(config)
    assert "run_dir" not in command and "++env.kwargs.unchopped_start=true" in command
    again = OmegaConf.to_container(compose_config(shlex.split(command)[1:] + ["run_dir=somewhere"]), resolve=True)
    assert flat_config(again) == flat_config(config)


def test_the_ovcA7_entry_says_it_holds_the_last_checkpoint_of_the_bf16_paper_run():
    entry = zoo.info("acac/ovcA7")
    assert entry["checkpoint"] == "last" and entry["timesteps"] == 5_097_191
    assert "experiment=paper" in entry["train_command"] and "train.precision=bf16" in entry["train_command"]
    assert entry["code"] == "2f1f70e+dirty"  # the sweep that trained it recorded it, not the checkout at build time
    assert "best.pt, which was not kept" in entry["note"]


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
    assert np.isfinite(written["eval"]["mean"]) and len(written["eval"]["returns"]) == 6
    status = json.loads((run / "status.json").read_text())
    assert written["code"] == status["code"] and written["code_source"].endswith("status.json")
    assert written["checkpoint"] == "last" and written["timesteps"] == status["timesteps"]
    assert written["train_command"].startswith("macmarl-train env=bp6 algo=acac seed=3 experiment=default ")
    assert "train.max_iterations=2" in shlex.split(written["train_command"])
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
