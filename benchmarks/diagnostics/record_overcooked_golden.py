"""Record scripted golden episodes of the reference's Overcooked-Large env (issue 12 item 0).

Runs the released code (LGAI-Research/acac, given by ``--ref``; nothing of it is copied here)
under the reference's own Python environment (numpy < 2, gym 0.22), drives its Large env
(``Overcooked_MA_V0``, 11x11, 6 agents) with scripted joint macro-action plans and writes the
trajectories in the golden format of ``tests/data/golden/overcooked/README.md``:

* ``direct``: one plate collects all six ingredients and is delivered (+200, termination);
* ``farm-plate``: a plate with some ingredients is delivered first (wrong delivery, -5; those
  ingredients return to their start cells genuinely unchopped), they are chopped (+10 each)
  and the full plate is delivered;
* ``farm-food``: one ingredient is carried to the delivery point alone (-5), then chopped and
  used in the correct dish.

Plans are built from the layout after reset (standard and -Rand maps alike): the kitchen's
floor regions (Large-B's wall splits it in two), a plate route through them, cutters next to
the knives, helpers that pass items over the wall with "go to counter" and receivers that
walk up to the wall until they see them. Agents without work take random moves or stay. A
plan that does not terminate within 400 steps raises; the recorder then tries the next seed.

``--unchopped`` records the same plans from a start without quirk Q1: right after the
reference's reset every ingredient's ``chopped`` flag is cleared, which is exactly the state
the reference itself gives an ingredient refreshed by a wrong delivery (``Food.refresh``).
The released code has no switch for this; the files say so in ``start``.

``--check-random DIR`` first re-records the random golden files of DIR (the shared ones,
``np.random.seed(seed+k); random.seed(seed+k)`` before reset, actions from
``random.Random(seed+k+7919)``) and fails unless they come out identical, which proves that
this recorder writes the format and fields of the original recordings.

    /tmp/refvenv/bin/python benchmarks/diagnostics/record_overcooked_golden.py \\
        --ref /tmp/acac_ref --out tests/data/golden/overcooked/scripted \\
        --check-random tests/data/golden/overcooked
"""

from __future__ import annotations

import argparse
import gzip
import json
import random
import sys
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

REWARDS = {"subtask finished": 10, "correct delivery": 200, "wrong delivery": -5, "step penalty": -0.1}
INGREDIENTS = ("A", "B", "C", "D", "E", "F")
MAX_STEPS = 400
MOVES = {"right": (0, 1), "down": (1, 0), "left": (0, -1), "up": (-1, 0)}
SMALL_CODE_NAMES = ("space", "counter", "agent", "tomato", "lettuce", "plate", "knife", "delivery", "onion")


# ----------------------------------------------------------------------------- the reference
def load_reference(ref: Path):
    sys.path.insert(0, str(ref))
    from acac.env.overcooked_env.items import Food, Plate  # noqa: PLC0415
    from acac.env.overcooked_env.overcooked_MA_V0 import Overcooked_MA_V0  # noqa: PLC0415
    from acac.env.overcooked_env.overcooked_MA_V1 import Overcooked_MA_V1  # noqa: PLC0415

    return Overcooked_MA_V0, Overcooked_MA_V1, Food, Plate


def env_kwargs(large: bool, map_type: str, rand: bool) -> dict:
    kw = {"grid_dim": [11, 11] if large else [7, 7], "map_type": map_type, "n_agent": 6 if large else 3,
          "task": "lettuce-onion-tomato salad", "rewardList": dict(REWARDS), "debug": False, "rand_start": rand}
    if large:
        kw.update(n_knife=4, n_plate=4, obj=list(INGREDIENTS))
    return kw


def paper_name(large: bool, map_type: str, rand: bool) -> str:
    return f"ovc{map_type}{'R' if rand else ''}{'11_N6' if large else '7'}"


# ----------------------------------------------------------------------------- recording format
class Recorder:
    """Snapshots of one reference env in the golden format (``tests/data/golden/overcooked/README.md``)."""

    def __init__(self, env, food_cls, plate_cls, max_steps: int):
        self.env, self.Food, self.Plate, self.max_steps = env, food_cls, plate_cls, max_steps
        self.primitives: list[int] = []
        compute = env._computeLowLevelActions  # noqa: SLF001

        def spy(macro_actions):  # the primitive actions the step executes, as recorded
            out = compute(macro_actions)
            self.primitives = [int(p) for p in out]
            return out

        env._computeLowLevelActions = spy

    def held(self, item):
        if item is None:
            return None
        if isinstance(item, self.Food):
            return {"kind": "food", "name": item.rawName, "chop": int(item.cur_chopped_times),
                    "chopped": bool(item.chopped)}
        return {"kind": "plate", "index": self.env.plate.index(item), "contains": self.contents(item)}

    @staticmethod
    def contents(plate) -> list[str]:
        return [f.rawName for f in (plate.containing or [])]

    def state(self) -> dict:
        env = self.env
        agents = [{"x": int(a.x), "y": int(a.y), "holding": self.held(a.holding)} for a in env.agent]
        items = []
        for it in env.itemList:
            if it.rawName == "agent":
                continue
            row = {"kind": self.kind(it), "name": it.rawName, "x": int(it.x), "y": int(it.y)}
            if isinstance(it, self.Food):
                row.update(chop=int(it.cur_chopped_times), chopped=bool(it.chopped))
            elif isinstance(it, self.Plate):
                row["contains"] = self.contents(it)
            else:
                row["holding"] = self.held(it.holding)
            items.append(row)
        return {"agents": agents, "items": items}

    def kind(self, it) -> str:
        return "food" if isinstance(it, self.Food) else it.rawName

    def layout(self) -> dict:
        env = self.env
        grid = [[int(v) for v in row] for row in env.map]
        static = [[0 if v in (0, 2) else 1 for v in row] for row in grid]
        order = [{"kind": self.kind(it), "name": it.rawName, "x": int(it.x), "y": int(it.y)} for it in env.itemList]
        return {"grid": grid, "static_grid": static, "items_in_obs_order": order,
                "agents": [[int(a.x), int(a.y)] for a in env.agent]}


def as_list(obs) -> list[list[float]]:
    return [[float(v) for v in np.asarray(o, dtype=np.float64)] for o in obs]


def run_episode(env, rec: Recorder, seed: int, choose: Callable, unchopped: bool = False) -> dict:
    """One episode from ``reset`` (seeded like the original recordings) until done or 400 steps.

    ``choose(t, ready) -> list[int]`` gives the joint macro-actions (-1 for busy agents).
    """
    np.random.seed(seed)
    random.seed(seed)
    obs = env.reset()
    if unchopped:
        for food in env.food:
            food.chopped = False  # what Food.refresh() leaves: genuinely unchopped, progress 0
    episode = {"seed": seed, "layout": rec.layout(), "obs0": as_list(obs), "ready0": [True] * env.n_agent}
    ready = list(episode["ready0"])
    steps, ret, done = [], 0.0, False
    for t in range(1, rec.max_steps + 1):
        actions = choose(t, ready)
        assert all((a >= 0) == r for a, r in zip(actions, ready)), (t, actions, ready)
        obs, rewards, done, info = env.run([a if a >= 0 else 0 for a in actions])  # busy inputs are ignored
        steps.append({"t": t, "ready": ready, "actions": [int(a) for a in actions], "prim": rec.primitives,
                      "cur_mac": [int(m) for m in info["cur_mac"]], "mac_done": [bool(d) for d in info["mac_done"]],
                      "reward": [float(r) for r in rewards], "done": bool(done), "obs": as_list(obs),
                      "state": rec.state()})
        ready = steps[-1]["mac_done"]
        ret += float(rewards[0])
        if done:
            break
    episode.update(steps=steps, ret=ret, length=len(steps), terminated=bool(done))
    return episode


def random_episode(env, rec: Recorder, seed: int) -> dict:
    rng = random.Random(seed + 7919)
    n = env.action_space.n
    return run_episode(env, rec, seed, lambda t, ready: [rng.randrange(n) if r else -1 for r in ready])


def golden_header(env, large: bool, map_type: str, rand: bool, policy: str, seeding: str) -> dict:
    return {
        "format": "ovc-golden-v1", "env_name": paper_name(large, map_type, rand),
        "env_class": type(env).__name__, "env_kwargs": env_kwargs(large, map_type, rand),
        "params": {"env_id": "Overcooked-MA-v0" if large else "Overcooked-MA-v1", "n_agent": env.n_agent,
                   "map_type": map_type, "grid_dim": [11, 11] if large else [7, 7], "rand_start": rand,
                   "task": 6, "env_terminate_step": MAX_STEPS if large else 200, "step_penalty": -0.1},
        "macro_action_names": list(env.macroActionName),
        "code_names": list(getattr(env, "item_name", SMALL_CODE_NAMES)),
        "obs_dim": len(env.reset()[0]),
        "max_steps": MAX_STEPS if large else 200,
        "policy": policy,
        "seeding": seeding,
    }


def make_env(classes, large: bool, map_type: str, rand: bool):
    cls = classes[0] if large else classes[1]
    env = cls(**env_kwargs(large, map_type, rand))
    return env, Recorder(env, classes[2], classes[3], MAX_STEPS if large else 200)


def check_random(classes, golden_dir: Path) -> None:
    """Re-record every random golden file of ``golden_dir``; raise unless each is identical."""
    for path in sorted(golden_dir.glob("ovc*.json.gz")):
        with gzip.open(path, "rt") as fh:
            stored = json.load(fh)
        kw = stored["env_kwargs"]
        large, map_type, rand = kw["n_agent"] == 6, kw["map_type"], kw["rand_start"]
        env, rec = make_env(classes, large, map_type, rand)
        for episode in stored["episodes"]:
            again = random_episode(env, rec, episode["seed"])
            if again != episode:
                diff = next(k for k in episode if again.get(k) != episode[k])
                raise SystemExit(f"{path.name} seed {episode['seed']}: re-recorded episode differs in {diff!r}")
        header = golden_header(env, large, map_type, rand, stored["policy"], stored["seeding"])
        if {k: stored[k] for k in header} != header:
            raise SystemExit(f"{path.name}: header differs")
        print(f"{path.name}: {len(stored['episodes'])} random episodes re-recorded identically", flush=True)


# ----------------------------------------------------------------------------- scripted plans
class PlanFailed(RuntimeError):
    """The plan cannot be built for this layout, or a job keeps failing."""


@dataclass
class Job:
    """One macro-action an agent repeats until ``done()``, once every job of ``after`` is done."""

    agent: int
    macro: str | Callable[[], str]
    done: Callable[[], bool]
    after: tuple["Job", ...]
    label: str
    finished: bool = False
    tries: int = 0


class Kitchen:
    """Truth about the reference env's kitchen that the plans read (never the agents' beliefs)."""

    def __init__(self, env):
        self.env = env
        self.n = env.xlen
        self.floor = {(x, y) for x in range(self.n) for y in range(self.n) if env.map[x][y] in (0, 2)}
        self.region: dict[tuple[int, int], int] = {}
        for cell in sorted(self.floor):
            if cell not in self.region:
                self._flood(cell, len(set(self.region.values())))

    def _flood(self, start, label: int) -> None:
        todo = deque([start])
        self.region[start] = label
        while todo:
            x, y = todo.popleft()
            for dx, dy in MOVES.values():
                nxt = (x + dx, y + dy)
                if nxt in self.floor and nxt not in self.region:
                    self.region[nxt] = label
                    todo.append(nxt)

    @staticmethod
    def cell(obj) -> tuple[int, int]:
        return int(obj.x), int(obj.y)

    def access(self, obj) -> list[int]:
        """Regions with a floor cell next to ``obj``'s counter cell (sorted)."""
        x, y = self.cell(obj)
        return sorted({self.region[(x + dx, y + dy)] for dx, dy in MOVES.values() if (x + dx, y + dy) in self.floor})

    def agent_region(self, i: int) -> int:
        return self.region[self.cell(self.env.agent[i])]

    def food(self, name: str):
        return next(f for f in self.env.food if f.rawName == name)

    def step_towards_view(self, i: int, obj) -> str:
        """The primitive move on a shortest free path to a cell from which ``obj`` is in view."""
        start = self.cell(self.env.agent[i])
        others = {self.cell(a) for j, a in enumerate(self.env.agent) if j != i}
        ox, oy = self.cell(obj)
        goal = {c for c in self.floor if abs(c[0] - ox) <= 2 and abs(c[1] - oy) <= 2}
        first = {start: None}
        todo = deque([start])
        while todo:
            cur = todo.popleft()
            if cur in goal:
                return first[cur] or "stay"
            for name, (dx, dy) in MOVES.items():
                nxt = (cur[0] + dx, cur[1] + dy)
                if nxt in self.floor and nxt not in others and nxt not in first:
                    first[nxt] = first[cur] or name
                    todo.append(nxt)
        return "stay"


class Plan:
    """Per-agent job queues; a job waits for its ``after`` jobs, which are always created earlier,
    so the earliest unfinished job can always run (no deadlock between queues)."""

    MAX_TRIES = 80

    def __init__(self, env, kitchen: Kitchen, rng: random.Random):
        self.env, self.k, self.rng = env, kitchen, rng
        self.queues: list[list[Job]] = [[] for _ in range(env.n_agent)]
        self.barrier: tuple[Job, ...] = ()
        self.names = list(env.macroActionName)

    def add(self, agent: int, macro, done, after=(), label: str = "") -> Job:
        job = Job(agent, macro, done, tuple(j for j in (*after, *self.barrier) if j is not None), label or str(macro))
        self.queues[agent].append(job)
        return job

    def _idle(self) -> int:
        if self.rng.random() < 0.5:
            return self.names.index("stay")
        return self.names.index(self.rng.choice(list(MOVES)))

    def choose(self, t: int, ready: list[bool]) -> list[int]:
        for i, q in enumerate(self.queues):
            while ready[i] and q and (q[0].finished or q[0].done()):
                q.pop(0).finished = True
        actions = []
        for i, q in enumerate(self.queues):
            if not ready[i]:
                actions.append(-1)
            elif not q or not all(j.finished for j in q[0].after):
                actions.append(self._idle())
            else:
                job = q[0]
                job.tries += 1
                if job.tries > self.MAX_TRIES:
                    raise PlanFailed(f"t={t}: agent {i} keeps failing at {job.label}")
                name = job.macro() if callable(job.macro) else job.macro
                actions.append(self.names.index(name))
        return actions


class Cook:
    """Builds the jobs of scripted Large plans on one reset kitchen (see the module docstring)."""

    def __init__(self, plan: Plan, unchopped: bool):
        self.p, self.k, self.env, self.rng = plan, plan.k, plan.env, plan.rng
        env, k = self.env, self.k
        self.chopped = {f.rawName: not unchopped for f in env.food}  # predicted state when a stage starts
        self.agents: dict[int, list[int]] = {}
        for i in range(env.n_agent):
            self.agents.setdefault(k.agent_region(i), []).append(i)
        for members in self.agents.values():
            self.rng.shuffle(members)
        staffed = set(self.agents)
        self.delivery_region = self._staffed(env.delivery[0], staffed)
        knives = [(kn, [r for r in k.access(kn) if r in staffed]) for kn in env.knife]
        counts: dict[int, int] = {}
        for _, regions in knives:
            for r in regions:
                counts[r] = counts.get(r, 0) + 1
        if not counts:
            raise PlanFailed("no knife is reachable")
        self.knife_region = max(sorted(counts), key=lambda r: counts[r])
        self.knives = [i for i, (_, regions) in enumerate(knives) if self.knife_region in regions]
        self.rng.shuffle(self.knives)

    def _staffed(self, obj, staffed) -> int:
        regions = [r for r in self.k.access(obj) if r in staffed]
        if not regions:
            raise PlanFailed(f"{obj.rawName} at {self.k.cell(obj)} is next to no agent's region")
        return regions[0]

    def region_of(self, obj) -> int:
        return self._staffed(obj, set(self.agents))

    def chef(self, region: int) -> int:
        return self.agents[region][0]

    def cutters(self) -> list[int]:
        members = self.agents[self.knife_region]
        return members[1:3] if len(members) > 1 else members[:1]

    def helper(self, region: int) -> int:
        members = self.agents[region]
        return members[-1]

    # --- one-macro jobs (done predicates read the truth)
    def seek(self, i: int, name: str, obj) -> Callable[[], str]:
        """Macro ``name`` (a get-macro) once agent ``i`` believes ``obj`` where it is; until then walk
        until it is in view (a stale belief would end the get-macro at once, quirk Q6)."""

        def macro() -> str:
            x, y = self.env._findPOitem(self.env.agent[i], self.p.names.index(name))  # noqa: SLF001
            return name if (x, y) == self.k.cell(obj) else self.k.step_towards_view(i, obj)

        return macro

    def fetch(self, i: int, food, after=()) -> Job:
        name = f"get {food.rawName}"
        return self.p.add(i, self.seek(i, name, food), lambda: self.env.agent[i].holding is food, after,
                          f"a{i} get {food.rawName}")

    def get_plate(self, i: int, plate, after=()) -> Job:
        name = f"get plate {self.env.plate.index(plate) + 1}"
        return self.p.add(i, self.seek(i, name, plate), lambda: self.env.agent[i].holding is plate, after,
                          f"a{i} {name}")

    def pass_over(self, i: int, obj, after=()) -> Job:
        return self.p.add(i, "go to counter", lambda: self.env.agent[i].holding is not obj, after,
                          f"a{i} pass {obj.rawName} over the wall")

    def to_knife(self, i: int, food, knife: int, after=()) -> Job:
        kn = self.env.knife[knife]
        return self.p.add(i, f"go to knife {knife + 1}", lambda: kn.holding is food, after,
                          f"a{i} {food.rawName} onto knife {knife + 1}")

    def chop(self, i: int, food, after=()) -> Job:
        return self.p.add(i, "chop", lambda: food.chopped, after, f"a{i} chop {food.rawName}")

    def collect(self, i: int, food, plate, after=()) -> Job:
        return self.p.add(i, self.seek(i, f"get {food.rawName}", food), lambda: food in (plate.containing or []), after,
                          f"a{i} plate {food.rawName}")

    def scoop(self, i: int, food, knife: int, plate, after=()) -> Job:
        return self.p.add(i, f"go to knife {knife + 1}", lambda: food in (plate.containing or []), after,
                          f"a{i} scoop {food.rawName} from knife {knife + 1}")

    def deliver(self, i: int, obj, after=()) -> Job:
        return self.p.add(i, "delivery", lambda: self.env.agent[i].holding is not obj, after, f"a{i} deliver {obj.rawName}")

    # --- composite steps
    def bring(self, food, region: int, receiver: int, after=()) -> Job:
        """``receiver`` (in ``region``) ends up holding ``food``, passed over the wall if needed."""
        home = self.region_of(food)
        if home == region:
            return self.fetch(receiver, food, after)
        helper = self.helper(home)
        passed = self.pass_over(helper, food, [self.fetch(helper, food, after)])
        return self.fetch(receiver, food, [passed])

    def cut(self, food, slot: int, freed: Job | None) -> Job:
        """Put ``food`` on a knife of the knife region and chop it; returns the chop job."""
        cutters = self.cutters()
        cutter = cutters[slot % len(cutters)]
        knife = self.knives[slot % len(self.knives)]
        held = self.bring(food, self.knife_region, cutter)
        placed = self.to_knife(cutter, food, knife, [held, freed])
        self.chopped[food.rawName] = True
        return self.chop(cutter, food, [placed])

    def dish(self, names: list[str], plate, after: Job | None = None) -> Job:
        """Plate ``names`` (chopping those not chopped yet) and deliver; returns the delivery job."""
        env = self.env
        self.p.barrier = (after,) if after is not None else ()
        foods = [self.k.food(n) for n in names]
        raw = [f for f in foods if not self.chopped[f.rawName]]
        ready = [f for f in foods if self.chopped[f.rawName]]
        n_knives = len(self.knives)
        if len(raw) > n_knives and self.cutters() == [self.chef(self.knife_region)]:
            raise PlanFailed("one agent would have to cut while holding the plate")
        chops = {}
        for slot, food in enumerate(raw[:n_knives]):
            chops[food.rawName] = (self.cut(food, slot, None), self.knives[slot % n_knives])
        route = [self.region_of(plate)]
        for f in ready:
            if self.region_of(f) not in route:
                route.append(self.region_of(f))
        if raw and self.knife_region not in route:
            route.append(self.knife_region)
        if route[-1] != self.delivery_region:
            route.append(self.delivery_region)
        last = None
        visited = set()
        for leg, region in enumerate(route):
            chef = self.chef(region)
            if leg == 0:
                last = self.get_plate(chef, plate)
            else:
                passed = self.pass_over(self.chef(route[leg - 1]), plate, [last])
                last = self.get_plate(chef, plate, [passed])
            if region in visited:
                continue
            visited.add(region)
            for f in ready:
                if self.region_of(f) == region:
                    last = self.collect(chef, f, plate, [last])
            if region == self.knife_region:
                for slot, food in enumerate(raw):  # knife slot + n_knives is free once slot is scooped
                    chop, knife = chops[food.rawName]
                    last = self.scoop(chef, food, knife, plate, [last, chop])
                    if slot + n_knives < len(raw):
                        nxt = raw[slot + n_knives]
                        chops[nxt.rawName] = (self.cut(nxt, slot + n_knives, last), knife)
        delivered = self.deliver(self.chef(route[-1]), plate, [last])
        if len(names) < len(env.food):  # a wrong delivery: plate and food go back, unchopped
            for n in names:
                self.chopped[n] = False
        return delivered

    def lone_food(self, name: str) -> Job:
        """Deliver one ingredient on its own (wrong delivery, -5; it goes back unchopped)."""
        food = self.k.food(name)
        chef = self.chef(self.delivery_region)
        delivered = self.deliver(chef, food, [self.bring(food, self.delivery_region, chef)])
        self.chopped[name] = False
        return delivered


def scripted_plan(env, kind: str, seed: int, unchopped: bool) -> Plan:
    """The plan of ``kind`` (``direct``, ``farm-plate``, ``farm-food``) for the kitchen just reset."""
    rng = random.Random(1_000_003 + seed)
    plan = Plan(env, Kitchen(env), rng)
    cook = Cook(plan, unchopped)
    names = [f.rawName for f in env.food]
    plates = list(env.plate)
    plate = rng.choice(plates)
    if kind == "direct":
        cook.dish(rng.sample(names, len(names)), plate)
    elif kind == "farm-plate":
        some = rng.sample(names, 3)
        first = cook.dish(some, plate)
        cook.dish(rng.sample(names, len(names)), rng.choice(plates), after=first)
    elif kind == "farm-food":
        first = cook.lone_food(rng.choice(names))
        cook.dish(rng.sample(names, len(names)), plate, after=first)
    else:
        raise ValueError(kind)
    return plan


def scripted_episode(env, rec: Recorder, kind: str, seed: int, unchopped: bool) -> dict:
    """Record one scripted episode; raises :class:`PlanFailed` unless it ends with the correct dish."""
    plans: list[Plan] = []

    def choose(t, ready):
        if not plans:  # built on the kitchen run_episode has just reset
            plans.append(scripted_plan(env, kind, seed, unchopped))
        return plans[0].choose(t, ready)

    episode = run_episode(env, rec, seed, choose, unchopped)
    if not episode["terminated"]:
        raise PlanFailed(f"{kind} seed {seed}: no correct delivery in {MAX_STEPS} steps")
    episode["policy"] = f"scripted:{kind}"
    return episode


# (kind, how many episodes) per map; -Rand maps draw a new layout per seed
SCENARIOS = (("direct", 1), ("farm-plate", 1), ("farm-food", 1))
RAND_SCENARIOS = (("direct", 2), ("farm-plate", 1))


def record_map(classes, map_type: str, rand: bool, unchopped: bool, first_seed: int = 100) -> dict:
    """The scripted golden file of one Large map; seeds from 100 on (other layouts than the random files')."""
    env, rec = make_env(classes, True, map_type, rand)
    episodes, seed = [], first_seed
    for kind, count in RAND_SCENARIOS if rand else SCENARIOS:
        got = 0
        while got < count:
            try:
                episodes.append(scripted_episode(env, rec, kind, seed, unchopped))
                got += 1
            except PlanFailed as exc:
                print(f"  {paper_name(True, map_type, rand)} {kind} seed {seed}: {exc}", flush=True)
            seed += 1
            if seed > first_seed + 200:
                raise SystemExit(f"no seed works for {kind} on {paper_name(True, map_type, rand)}")
    policy = ("scripted joint macro-action plans (benchmarks/diagnostics/record_overcooked_golden.py): "
              "per-agent job queues; agents without a runnable job stay or move at random")
    seeding = ("np.random.seed(seed); random.seed(seed) before reset; plan choices and idle moves from "
               "random.Random(1000003 + seed)")
    data = golden_header(env, True, map_type, rand, policy, seeding)
    data["start"] = ("reference reset, then every ingredient's chopped flag cleared (no quirk Q1; the state "
                     "Food.refresh() gives)" if unchopped else "reference reset (quirk Q1: Large ingredients "
                     "start flagged chopped with progress 0)")
    data["episodes"] = episodes
    return data


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--ref", type=Path, required=True, help="the extracted reference repository (LGAI-Research/acac)")
    p.add_argument("--out", type=Path, required=True, help="folder for the scripted golden files")
    p.add_argument("--maps", default="A,B,C,AR,BR,CR", help="comma-separated Large maps (R = -Rand)")
    p.add_argument("--check-random", type=Path, default=None, help="re-record the random golden files here first")
    args = p.parse_args(argv)
    classes = load_reference(args.ref)
    if args.check_random is not None:
        check_random(classes, args.check_random)
    args.out.mkdir(parents=True, exist_ok=True)
    for spec in args.maps.split(","):
        map_type, rand = spec[0], spec.endswith("R")
        for unchopped in (False, True):
            data = record_map(classes, map_type, rand, unchopped)
            name = paper_name(True, map_type, rand) + ("_unchopped" if unchopped else "")
            with gzip.open(args.out / f"{name}.json.gz", "wt", compresslevel=9) as fh:
                json.dump(data, fh)
            summary = ", ".join(f"{e['policy'].split(':')[1]} seed {e['seed']}: T={e['length']} R={e['ret']:.1f}"
                                for e in data["episodes"])
            print(f"{name}: {summary}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
