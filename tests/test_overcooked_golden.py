"""Golden replay of the reference Overcooked trajectories, through the batched core and the ParallelEnv.

Every episode of every file in ``tests/data/golden/overcooked/`` (random macro-actions, copied
from ``shared/golden/overcooked``) and ``tests/data/golden/overcooked/scripted/`` (scripted
Large plans that deliver the dish, some after farming chop rewards through wrong deliveries;
recorded by ``benchmarks/diagnostics/record_overcooked_golden.py``) is started from its
recorded layout and driven by the recorded joint macro-actions. Observations (golden cast to
float32), rewards (float64, exact), terminations, ready flags, ``cur_macro`` and the executed
primitives must match at every step; the batched core is also checked against the recorded
internal state (positions, holdings, chop progress, plate contents, knives, the delivered
plate). The ``*_unchopped`` files start without quirk Q1 and replay with ``unchopped_start=True``.
"""

from __future__ import annotations

import gzip
import json
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

import macmarl_envs
from macmarl_envs.overcooked.layouts import layout_from_codes

GOLDEN_DIR = Path(__file__).parent / "data" / "golden" / "overcooked"
GOLDEN_FILES = sorted(p.name.removesuffix(".json.gz") for p in GOLDEN_DIR.glob("*.json.gz"))
SCRIPTED_FILES = sorted(f"scripted/{p.name.removesuffix('.json.gz')}" for p in GOLDEN_DIR.glob("scripted/*.json.gz"))
LARGE = [f"ovc{m}{r}11_N6" for m in "ABC" for r in ("", "R")]


@lru_cache(maxsize=None)
def golden(name: str) -> dict:
    with gzip.open(GOLDEN_DIR / f"{name}.json.gz", "rt") as fh:
        return json.load(fh)


def env_options(name: str) -> dict:
    """Constructor options of the env a golden file replays through."""
    return {"unchopped_start": True} if name.endswith("_unchopped") else {}


def episode_rows(core, episode: dict) -> tuple[str, ...]:
    layout = episode["layout"]
    return layout_from_codes(layout["grid"], layout["agents"], core.family)


def golden_obs(per_agent) -> np.ndarray:
    return np.asarray(per_agent, dtype=np.float64).astype(np.float32)


def test_every_paper_configuration_has_a_golden_file():
    expected = {f"ovc{m}{r}{size}" for m in "ABC" for r in ("", "R") for size in ("7", "11_N6")}
    assert set(GOLDEN_FILES) == expected
    for name in GOLDEN_FILES:
        assert golden(name)["env_name"] == name
        assert len(golden(name)["episodes"]) == 3


def describe_held(core, b: int, e: int):
    fam, S = core.family, core.kitchen
    if e < 0:
        return None
    if e < fam.n_ingredients:
        return {"kind": "food", "name": fam.ingredient_names[e], "chop": int(S.chop[b, e]),
                "chopped": bool(S.chopped[b, e])}
    p = e - fam.plate0
    return {"kind": "plate", "index": p, "contains": plate_contents(core, b, p)}


def plate_contents(core, b: int, p: int) -> list[str]:
    fam, S = core.family, core.kitchen
    return sorted(fam.ingredient_names[g] for g in range(fam.n_ingredients) for _ in range(S.plate_items[b, p, g]))


def internal_state(core, b: int) -> dict:
    """The core's state of copy ``b`` in the golden files' ``state`` format."""
    fam, S = core.family, core.kitchen
    pos = S.pos[b]
    agents = [
        {"x": int(pos[fam.agent0 + i, 0]), "y": int(pos[fam.agent0 + i, 1]),
         "holding": describe_held(core, b, int(S.holding[b, i]))}
        for i in range(fam.n_agents)
    ]
    items = []
    for g in range(fam.n_ingredients):
        items.append({"kind": "food", "name": fam.ingredient_names[g], "x": int(pos[g, 0]), "y": int(pos[g, 1]),
                      "chop": int(S.chop[b, g]), "chopped": bool(S.chopped[b, g])})
    for p in range(fam.n_plates):
        e = fam.plate0 + p
        items.append({"kind": "plate", "name": "plate", "x": int(pos[e, 0]), "y": int(pos[e, 1]),
                      "contains": plate_contents(core, b, p)})
    for k in range(fam.n_knives):
        e = fam.knife0 + k
        items.append({"kind": "knife", "name": "knife", "x": int(pos[e, 0]), "y": int(pos[e, 1]),
                      "holding": describe_held(core, b, int(S.knife_holds[b, k]))})
    d = fam.delivery
    delivered = [p for p in range(fam.n_plates) if (pos[fam.plate0 + p] == pos[d]).all()]  # only a correct dish stays
    items.append({"kind": "delivery", "name": "delivery", "x": int(pos[d, 0]), "y": int(pos[d, 1]),
                  "holding": describe_held(core, b, fam.plate0 + delivered[0]) if delivered else None})
    return {"agents": agents, "items": items}


def sorted_contents(state: dict) -> dict:
    """Golden state with plate contents sorted (the core keeps contents as counts)."""

    def fix(obj):
        if isinstance(obj, dict):
            return {k: (sorted(v) if k == "contains" else fix(v)) for k, v in obj.items()}
        if isinstance(obj, list):
            return [fix(v) for v in obj]
        return obj

    return fix(state)


def test_every_large_map_has_scripted_deliveries_with_and_without_q1():
    assert set(SCRIPTED_FILES) == {f"scripted/{n}{u}" for n in LARGE for u in ("", "_unchopped")}
    for name in SCRIPTED_FILES:
        data = golden(name)
        assert data["env_name"] == name.removeprefix("scripted/").removesuffix("_unchopped")
        kinds = [e["policy"] for e in data["episodes"]]
        assert len(kinds) == 3 and all(e["terminated"] for e in data["episodes"])
        assert "scripted:farm-plate" in kinds and "scripted:direct" in kinds


@pytest.mark.parametrize("name", LARGE)
def test_scripted_returns_follow_the_spec(name: str):
    """Spec 14: the direct dish earns 200 - 0.1 T with Q1 (no chop reward) and 260 - 0.1 T without;
    farm-plate wastes a 3-ingredient plate (-5, those three are chopped again), farm-food one ingredient."""
    for unchopped in (False, True):
        for e in golden(f"scripted/{name}{'_unchopped' if unchopped else ''}")["episodes"]:
            chops, wrong = {
                "scripted:direct": (6, 0) if unchopped else (0, 0),
                "scripted:farm-plate": (3 + 6, 1) if unchopped else (3, 1),
                "scripted:farm-food": (6, 1) if unchopped else (1, 1),
            }[e["policy"]]
            assert e["steps"][-1]["done"] and e["steps"][-1]["reward"][0] >= 199.9 - 1e-9
            assert sum(s["reward"][0] <= -5.1 + 1e-9 for s in e["steps"]) == wrong
            assert e["ret"] == pytest.approx(200 + 10 * chops - 5 * wrong - 0.1 * e["length"], abs=1e-9)


def replay_batched(name: str) -> None:
    data = golden(name)
    episodes = data["episodes"]
    B = len(episodes)
    core = macmarl_envs.make_vec(data["env_name"], num_envs=B, autoreset=False, **env_options(name))
    assert core.obs_dim == data["obs_dim"] and core.max_cycles == data["max_steps"]
    assert list(core.action_names) == [n.replace("delivery", "deliver") for n in data["macro_action_names"]]
    core.reset(seed=0)
    for b, episode in enumerate(episodes):  # every copy starts from its own recorded layout
        core.reset_envs([b], options={"layout": episode_rows(core, episode)})
        order = [[item["x"], item["y"]] for item in episode["layout"]["items_in_obs_order"]]
        assert core.kitchen.init[b].tolist() == order and order[-core.n_agents :] == episode["layout"]["agents"]
        np.testing.assert_array_equal(core._obs[b], golden_obs(episode["obs0"]))
    assert core.ready.all() and all(all(e["ready0"]) for e in episodes)
    returns = np.zeros(B)
    for t in range(max(e["length"] for e in episodes)):
        live = [b for b, e in enumerate(episodes) if t < e["length"]]  # copies whose episode ended idle
        actions = np.zeros((B, core.n_agents), dtype=np.int64)
        for b in live:
            step = episodes[b]["steps"][t]
            assert core.ready[b].tolist() == step["ready"], f"{name} episode {b} t={t + 1}"
            actions[b] = step["actions"]
        res = core.step(actions)
        for b in live:
            s = episodes[b]["steps"][t]
            where = f"{name} episode {b} t={s['t']}"
            assert res.reward[b] == s["reward"][0], where
            assert bool(res.terminated[b]) == s["done"], where
            assert bool(res.truncated[b]) == (not s["done"] and s["t"] == data["max_steps"]), where
            assert res.final_ready[b].tolist() == s["mac_done"], where
            assert res.cur_macro[b].tolist() == s["cur_mac"], where
            assert core.kitchen.primitive[b].tolist() == s["prim"], where
            np.testing.assert_array_equal(res.final_obs[b], golden_obs(s["obs"]), err_msg=where)
            assert internal_state(core, b) == sorted_contents(s["state"]), where
            returns[b] += res.reward[b]
        ended = [b for b in live if res.done[b]]
        if ended:  # an ended copy is reset before the batch steps on (it then only stays)
            core.reset_envs(ended, options={"layout": episode_rows(core, episodes[ended[0]])})
    np.testing.assert_array_equal(returns, [e["ret"] for e in episodes])


def replay_parallel_env(name: str) -> None:
    data = golden(name)
    env = macmarl_envs.make(data["env_name"], **env_options(name))
    for episode in data["episodes"]:
        obs, infos = env.reset(seed=0, options={"layout": episode_rows(env.core, episode)})
        np.testing.assert_array_equal(np.stack([obs[a] for a in env.possible_agents]), golden_obs(episode["obs0"]))
        assert [infos[a]["macro_ready"] for a in env.possible_agents] == episode["ready0"]
        total = 0.0
        for s in episode["steps"]:
            where = f"{name} t={s['t']}"
            assert [infos[a]["macro_ready"] for a in env.possible_agents] == s["ready"], where
            actions = {a: act for a, act in zip(env.possible_agents, s["actions"]) if act >= 0}
            obs, rewards, terms, truncs, infos = env.step(actions)
            assert [rewards[a] for a in env.possible_agents] == s["reward"], where
            assert all(terms[a] == s["done"] for a in env.possible_agents), where
            assert [infos[a]["macro_ready"] for a in env.possible_agents] == s["mac_done"], where
            assert [infos[a]["cur_macro"] for a in env.possible_agents] == s["cur_mac"], where
            assert [infos[a]["primitive"] for a in env.possible_agents] == s["prim"], where
            stacked = np.stack([obs[a] for a in env.possible_agents])
            np.testing.assert_array_equal(stacked, golden_obs(s["obs"]), err_msg=where)
            total += rewards["agent_0"]
        ended = terms if episode["terminated"] else truncs
        assert all(ended.values()) and not env.agents
        assert total == episode["ret"]


@pytest.mark.parametrize("name", GOLDEN_FILES + SCRIPTED_FILES)
def test_golden_replay_batched_core(name: str):
    replay_batched(name)


@pytest.mark.parametrize("name", GOLDEN_FILES + SCRIPTED_FILES)
def test_golden_replay_parallel_env(name: str):
    replay_parallel_env(name)
