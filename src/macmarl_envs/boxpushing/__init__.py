"""BoxPushing (ACAC, ICML 2025): two agents, two small boxes and one big box on an N x N grid.

Names: ``bp6``, ``bp8``, ``bp10`` (macro-actions, the env ACAC trains on, reference id
``BP-MA-v0``) and ``bp6_micro``, ``bp8_micro``, ``bp10_micro`` (primitive actions, ``BP-v0``).
Faithful, bit for bit, to the reference (spec: ``shared/spec/boxpushing.md``).

=================  ==========================================================================
Agents             ``agent_0``, ``agent_1`` (cooperative, shared team reward)
Actions (macro)    Discrete(8): 0 GT_SB0, 1 GT_SB1, 2 GT_BB0, 3 GT_BB1 (walk to the waypoint
                   below small box 0 / small box 1 / the big box's left / right cell and face
                   North), 4 Push (walk ahead until the wall, a bump or a delivered box),
                   5 turn left, 6 turn right, 7 stay. Always all available.
Actions (micro)    Discrete(4): 0 forward (pushing small boxes north), 1 turn left,
                   2 turn right, 3 stay.
Observation        Box(0, 1, (5,), float32) about the cell ahead: small box, big box, empty,
                   wall, teammate. Macro env: fresh only when ``infos[a]["macro_ready"]``,
                   otherwise the agent's previous observation.
State              Box((18,), float32): per agent x/W, y/H (cell centres), orientation one-hot
                   [N, E, S, W]; per box (s0, s1, big) x/W, y/H (the big box by its centre).
Reward             -0.1 per micro-step, -10 per bump (wall or box), +20 per small box and +300
                   for the big box reaching the top row (all boxes in the row that step pay).
Episode end        termination when any box reaches the top row; truncation at ``max_cycles``
                   micro-steps (100).
Start              fixed layout (spec section 3), agents at row 1 facing each other; the big
                   box needs both agents pushing together from below its two cells.
Optimal returns    299.4 (bp6, 6 steps), 299.2 (bp8, 8), 298.9 (bp10, 11); both small boxes
                   at once: 39.6 / 39.4 / 39.2, the usual local optimum.
=================  ==========================================================================

Constructor (``macmarl_envs.make(name, **kw)`` or :class:`BoxPushingEnv`): ``size``,
``micro``, ``max_cycles=100``, ``render_mode`` (``"ansi"``, ``"rgb_array"``, ``"human"``),
``big_box_reward=300``, ``small_box_reward=20``, ``penalty=-10``, ``step_reward=-0.1``,
``random_init=False`` (random agent starts from the env's own seeded generator) and the
quirk fixes below, all off by default.

Quirks of the reference, kept by default (spec section 12):

* Q1 Move-to-waypoint treats only cells in small box 0's current row (at the box columns) as
  obstacles, so after s0 moves an agent can route into another box. Fix:
  ``fix_planner_obstacles=True`` avoids every box where it is.
* Q2 Move-to-waypoint never checks the walls, so on 6x6 an agent can step outside the grid;
  a Push outward from there never ends. Kept (it changes only 4x4/6x6 dynamics).
* Q3 The joint big-box push triggers on the *last waypoint reached* labels (w2 and w3, never
  cleared) and both facing North, not on positions. Fix: ``fix_joint_push_position=True``
  also requires both agents to stand on their spots.
* Q4/Q5 Joint pushers walk north without any checks (through small boxes), ignore their
  inputs and stay busy until the big box is delivered.
* Q6 Both agents must be ready and choose Push in the same step; a lone push under the big
  box is a -10 bump, so the first to arrive must wait (Stay).
* Q7 GT to the waypoint the agent stands on takes one step and turns it North for free.
* Q8 The reference hard-codes the reset observation as "empty ahead"; it is computed here,
  which is identical on the fixed layouts and correct under ``random_init``.
* Q9 The reference never truncates; here truncation happens at ``max_cycles`` and stepping an
  ended episode raises.
* Q10 Termination on *any* box delivered; two small boxes in one step pay +40.
* Q11/Q12 -0.1 per step (here a parameter with that default); rewards are one float per
  agent, terminations booleans.
* Q13 A ready agent's action outside the action range raises ``ValueError`` (the reference
  crashes on it, or in the micro env treats -1 as a no-op); a busy agent's action is ignored
  whatever it is.
* Q14 Micro env: the per-agent pushing flags are never cleared, so after one joint move both
  agents walk north every step regardless of actions (the box moves only when the joint
  move holds again). Fix: ``fix_sticky_micro_push=True``.
* Q15/Q16 Square grids of even size >= 4 only; anything else raises ``ValueError``.
* Q17 Observations are returned as copies (the reference aliases them).
* Q18/Q19 Three-agent mode and the micro env's box-subset options are not implemented.
* Q20 Agents never collide with each other and may share a cell; a small box can be pushed
  onto an agent.
"""

from __future__ import annotations

from macmarl_envs.boxpushing.core import BoxPushingCore, env_name
from macmarl_envs.boxpushing.env import BoxPushingEnv
from macmarl_envs.registry import EnvEntry, register_env

SIZES = (6, 8, 10)

for _size in SIZES:
    for _micro in (False, True):
        register_env(
            EnvEntry(
                name=env_name(_size, _micro),
                vec_factory=BoxPushingCore,
                parallel_factory=BoxPushingEnv,
                kwargs={"size": _size, "micro": _micro},
                max_cycles=100,
                family="boxpushing",
                description=f"BoxPushing {_size}x{_size}, {'primitive' if _micro else 'macro'} actions",
            )
        )

__all__ = ["BoxPushingCore", "BoxPushingEnv", "SIZES"]
