"""Overcooked (ACAC, ICML 2025): agents chop lettuce, onion and tomato, plate them and deliver.

Faithful, bit for bit, to the reference (spec: ``shared/spec/overcooked.md``); the recorded
golden trajectories replay exactly through the PettingZoo env and the batched core.

Names (``macmarl_envs.make(name)``, ``make_vec(name, num_envs)``, PettingZoo
``macmarl/<name>-v0``):

* ``ovcA7 ovcB7 ovcC7`` Overcooked-A/B/C, 7x7, 3 agents, 200 micro-steps;
  ``ovcAR7 ovcBR7 ovcCR7`` their -Rand versions (new layout every episode).
* ``ovcA11_N6 ... ovcCR11_N6`` Overcooked-Large(-Rand) A/B/C, 11x11, 6 agents, ingredients
  A..F, 4 plates, 4 knives, 400 micro-steps.
* ``ovcA7_micro ... ovcCR7_micro`` primitive-action versions of the 7x7 maps.

==============  ============================================================================
Agents          ``agent_0``.. (index order of spec 3.3), shared team reward
Macro-actions   small A: 14 = stay, get tomato/lettuce/onion, get plate 1/2, go to knife 1/2,
                deliver, chop, right, down, left, up; B/C add "go to counter" (index 10,
                15 actions); large: stay, get A..F, get plate 1..4, go to knife 1..4,
                deliver, chop, [go to counter on B/C], right, down, left, up (21 / 22).
                Always all available. Busy agents' inputs are ignored.
Micro-actions   5 = right, down, left, up, stay (``*_micro``).
Observation     Box(0, 1) float32; small 32 = per entity (tomato, lettuce, onion: x/N, y/N,
                chop/3; plates, knives, delivery, agents: x/N, y/N) if inside the agent's
                5x5 window else zeros, + the recipe one-hot (7); large 48, no one-hot.
                Macro env: fresh only when ``infos[a]["macro_ready"]``, otherwise the
                previous one. Micro env: the belief vector (remembered positions).
State           truth vector (small 25, large 48): every entity's x/N, y/N (+ chop/3).
Reward          -0.1 per micro-step, +10 per ingredient of the recipe chopped (3rd chop),
                +200 correct dish delivered (ends the episode), -5 wrong delivery.
Episode end     termination = correct delivery; truncation at 200 (small) / 400 (large).
Solved          small direct solution 230 - 0.1 T (scripted plan on A: T = 28, 227.2);
                large direct solution 200 - 0.1 T with Q1, 260 - 0.1 T with
                ``unchopped_start=True`` (the paper's setting, below).
==============  ============================================================================

Layouts are ASCII maps (``#`` counter, ``.`` floor, ``T L O`` or ``A``..``F`` ingredients,
``P`` plate, ``K`` knife, ``$`` delivery, digits agents; row = x): ``reset(options={"layout":
rows})`` starts one episode from a map, ``layout=rows`` in the constructor every episode.
Malformed maps raise ``ValueError`` (unknown character, ragged rows, wrong size, wrong agent
or item count, walkable outer ring, an item no agent can reach). -Rand layouts are drawn from
the env copy's own generator (``reset(seed=s)``), never NumPy's global state; they follow the
reference's procedure but not its legacy random stream, so seeds do not give the reference's
exact layouts (golden replays inject the recorded layout); ``legacy_rand=True`` uses a private
legacy ``RandomState(seed + b)`` per copy instead and then reproduces them exactly.

Constructor options: ``family``, ``map_type``, ``rand``, ``micro``, ``layout``, ``task=6``
(small recipe), ``rewards`` (dict overriding the four reward entries),
``unchopped_start`` (Large: no Q1, the paper's setting, below), ``legacy_rand``, ``max_cycles``,
``render_mode`` (``"ansi"``: the map, one character per cell; ``"rgb_array"``; ``"human"`` prints
the map).

Which start reproduces the paper (Large maps). The env's default, ``unchopped_start=False``, is
the released code's start (quirk Q1); ``unchopped_start=True`` starts the six ingredients
genuinely unchopped. The paper's Large numbers match the unchopped start, so
``experiment=paper`` (and ``benchmarks/reproduce.py overcooked_large_unchopped``) trains the
Large maps and their -Rand maps with it (``conf/experiment/per_env/``); ``experiment=default``
or ``env.kwargs.unchopped_start=false`` keeps the released code's start (the 7x7 maps have no
such flag). ACAC on ``ovcA11_N6``, paper settings, evaluation return at 80K / 160K steps:

=======================================================  =========================  =========================
run                                                      80K                        160K
=======================================================  =========================  =========================
paper, seeds 0-4                                         -25.2 -31.9 -34.4 -33.5    -29.6 -39.4 -37.9 -39.8
                                                         -27.3                      -37.9
released reference code, run here, seed 1                -40.2                      -40.2
macmarl, ``unchopped_start=False`` (Q1), seeds 1-3       -40.4 -40.8 -41.0          -40.8 -41.0 -41.3
macmarl, ``unchopped_start=True``, seeds 1-3             -27.3 -31.7 -18.8          -32.5 -32.9 -32.5
=======================================================  =========================  =========================

The faithful start agrees with the released code and both stay below the paper's curves; the
unchopped start lands on them. The finals fit too: ACAC's 251-259 on Large A/B/C sit at the
unchopped direct dish's 260 - 0.1 T (Q1's direct dish earns 200 - 0.1 T, more only by farming
wrong deliveries; Large A's best seeds, up to 262, exceed any direct dish, so they farm too),
and the padding baselines' steady 17.6-19.6 on Large B/C are "chop all six, never deliver"
(+60 - 40), which Q1 allows only after a wrong delivery (-5).
Both starts are checked step for step against the released code: scripted deliveries recorded
from it (``tests/data/golden/overcooked/scripted/``; the unchopped files with the reference's
ingredients unflagged right after its reset) replay exactly.

Quirks of the reference, all kept (spec section 13):

* Q1 Large: ingredients start flagged chopped with progress 0: chop is a no-op, they can be
  plated at once, and +10 is only earned after a wrong delivery refreshed them (kept by
  default; ``unchopped_start=True`` removes it, as the paper's runs did).
* Q2 Refresh after a wrong delivery ignores what lies on the start cell; the content grid then
  shows only the refreshed item, others at the cell become invisible (stacking; re-chopping
  refreshed food earns +10 again for -5).
* Q3 The "go to counter" post-step termination never fires (only the decision-time test).
* Q4 Large: the deliver macro is a generic go-to (no D-hack, no check C): an empty-handed agent
  needs one extra bump next to the delivery point.
* Q5 Hard-coded anti-deadlock moves at absolute cells: deliver at (1,1) with a believed agent
  at (2,1) -> right (small only); any target at (1,0) from (3,1) with a believed agent at
  (2,1) -> right (every map, Rand included).
* Q6 get-macros end as soon as the target is not where believed (the truth is peeked).
* Q7 Beliefs fall back to an entity's start cell when it vanishes from view: phantom agents
  and items; primitive-move macros refuse cells believed to hold an agent; the planner routes
  over beliefs.
* Q8 Micro observation: remembered chop progress out of view is divided by 3 every step.
* Q9 No macro-action timeout: an agent can wait forever behind a standing agent (the planner
  treats agents as free cells, only less preferred at equal priority).
* Q10 The chop-macro counter resets only on reaching 3 (or at reset); chop while holding
  something wastes up to 3 bump steps.
* Q11 get-plate holding a plate ends with a useless bump; holding chopped food it takes two
  interaction steps (food onto the plate, then the plate).
* Q12 Small maps number agents, plates and knives column by column (agent 1 = (5,2)).
* Q13 Planner ties break by a non-strict comparison with visited-on-push (heapq mechanics):
  paths are not always shortest.
* Q14 Small recipe test = the set of types on the plate; large = a count of recipe items.
* Q15 Contested cells go to the agent processed first (lower index); rotations of 4/6
  agents resolve in the large family only; a pass without progress stops (loop guard).
* Q16 No step limit in the reference: truncation is added (200 / 400); ready flags are raw,
  never forced at episode end.
* Q17 Vision radius is always 2 (5x5 window).
* Q18 The large family had no global state: added (48-dim truth vector).
* Q19 A wrong delivery of a plate with k ingredients costs -5 once but re-enables k x (+10).

Also: macro-observations are recomputed only for agents whose macro ended; a held item
reports its holder's cell; ``infos[a]`` has ``macro_ready`` (= ``ready``), ``cur_macro``,
``primitive`` (the primitive action executed, -1 after reset) and ``action_mask`` (all ones).

Speed: the rules are compiled with numba (``cache=True``; the first import after a change to
a rule module recompiles once, about 20-40 s, see ``jit_cache``). Batched B=1024 on one core:
about 380,000 micro-steps per CPU-second on ``ovcA7`` and 130,000 on ``ovcA11_N6``
(``benchmarks/env_throughput.py``), about 100 times the reference.
"""

from __future__ import annotations

from macmarl_envs.overcooked.jit_cache import drop_stale_cache

drop_stale_cache()  # before any compiled rule is loaded from numba's cache

from macmarl_envs.overcooked.core import OvercookedCore, env_name  # noqa: E402
from macmarl_envs.overcooked.env import OvercookedEnv  # noqa: E402
from macmarl_envs.overcooked.layouts import MAPS, parse_layout  # noqa: E402
from macmarl_envs.registry import EnvEntry, register_env  # noqa: E402

CONFIGS: list[tuple[str, str, bool, bool]] = [
    (family, map_type, rand, micro)
    for family, micro in (("small", False), ("large", False), ("small", True))
    for rand in (False, True)
    for map_type in "ABC"
]

for _family, _map, _rand, _micro in CONFIGS:
    register_env(
        EnvEntry(
            name=env_name(_family, _map, _rand, _micro),
            vec_factory=OvercookedCore,
            parallel_factory=OvercookedEnv,
            kwargs={"family": _family, "map_type": _map, "rand": _rand, "micro": _micro},
            max_cycles=400 if _family == "large" else 200,
            family="overcooked",
            description=(
                f"Overcooked{'-Large' if _family == 'large' else ''}{'-Rand' if _rand else ''}-{_map}"
                f"{' (primitive actions)' if _micro else ''}"
            ),
        )
    )

__all__ = ["CONFIGS", "MAPS", "OvercookedCore", "OvercookedEnv", "env_name", "parse_layout"]
