"""Hand-written joint plans that deliver the salad on the fixed 7x7 maps (spec section 14).

Used by the tests (test vector A1: map A delivers at micro-step 28, return 227.2; maps B and C
at steps 53 / 54) and by ``examples/render_episode.py``. A plan is one queue of macro-action
names per agent; :class:`ScriptedTeam` plays it through a PettingZoo env.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

Plan = Sequence[Sequence[str]]

PLAN_A: Plan = (
    ("get lettuce", "go to knife 1", "chop", "down", "down", "down", "right"),
    ("get plate 1", "go to knife 2", "go to knife 1", "stay", "stay", "stay", "go to knife 2", "deliver"),
    ("get tomato", "go to knife 2", "chop", "get onion", "go to knife 2", "chop", "down", "down"),
)
# Maps B and C: agent 2 passes everything over the wall ("go to counter"), agent 0 cooks alone.
PLAN_BC: Plan = (
    ("get tomato*", "go to knife 1", "chop", "get lettuce*", "go to knife 2", "chop", "get plate 1*",
     "go to knife 1", "go to knife 2", "go to knife 1", "get onion*", "go to knife 2", "chop", "get onion",
     "go to knife 1", "deliver"),
    (),
    ("get tomato", "go to counter", "get lettuce", "go to counter", "get onion", "go to counter", "get plate 1",
     "go to counter"),
)
PLANS: dict[str, Plan] = {"ovcA7": PLAN_A, "ovcB7": PLAN_BC, "ovcC7": PLAN_BC}


def plan_for(env_name: str) -> Plan:
    """The plan that solves ``env_name`` (one of :data:`PLANS`)."""
    if env_name not in PLANS:
        raise ValueError(f"no scripted plan for {env_name!r}; plans exist for {', '.join(PLANS)}")
    return PLANS[env_name]


class ScriptedTeam:
    """Each agent runs its own queue of macro-actions, taking the next one whenever it is ready
    (then ``stay``). An entry ending in ``*`` is repeated until the agent holds something (a wait
    for an item another agent is bringing). Same ``reset()`` / ``act()`` as a trained policy."""

    def __init__(self, env: Any, plan: Plan | None = None):
        self.env = env
        self.plan = plan_for(env.core.name) if plan is None else plan
        self.index = {n: i for i, n in enumerate(env.core.action_names)}
        unknown = sorted({m.rstrip("*") for q in self.plan for m in q} - set(self.index))
        if unknown:
            raise ValueError(f"plan names macro-actions {unknown} that {env.core.name} does not have")
        self.reset()

    def reset(self) -> None:
        self.queues = [list(q) for q in self.plan]

    def act(self, observations: Mapping[str, Any], infos: Mapping[str, Mapping[str, Any]]) -> dict[str, int]:
        holding = self.env.core.kitchen.holding[0]
        actions = {}
        for i, agent in enumerate(self.env.possible_agents):
            if not infos[agent]["macro_ready"]:
                continue
            q = self.queues[i] if i < len(self.queues) else []
            if q and q[0].endswith("*") and holding[i] >= 0:
                q.pop(0)
            macro = (q[0] if q[0].endswith("*") else q.pop(0)) if q else "stay"
            actions[agent] = self.index[macro.rstrip("*")]
        return actions
