"""One sampling path (issue 27 item 2): ``macmarl-eval`` and the zoo (:class:`~macmarl.policy.ActorPolicy`)
act through the training runner's kernel, so on the same env seeds and the same uniform draws
they take the runner's actions, step for step."""

from __future__ import annotations

import numpy as np

import macmarl_envs
from macmarl import zoo
from macmarl.policy import ActorPolicy
from macmarl.runner import Runner

SEED, DRAWS, COPIES, STEPS = 5, 11, 4, 30


def _recording(core):
    """``core`` whose ``step`` keeps every joint action it was sent."""
    sent = []
    step = core.step

    def record(actions):
        sent.append(np.array(actions))
        return step(actions)

    core.step = record
    return core, sent


def test_the_policy_takes_the_runners_actions_on_the_same_draws():
    actor = zoo.load("acac/ovcA7").actor
    core, by_runner = _recording(macmarl_envs.make_vec("ovcA7", num_envs=COPIES, max_cycles=STEPS))
    core.reset(seed=SEED)
    result = Runner(core, actor, np.random.default_rng(DRAWS), 0.99, record=False).evaluate(COPIES)
    assert result.lengths.tolist() == [STEPS] * COPIES  # every copy ran one whole episode, none ended early

    core, by_policy = _recording(macmarl_envs.make_vec("ovcA7", num_envs=COPIES, max_cycles=STEPS))
    core.reset(seed=SEED)
    obs, ready = core.reset()  # as the runner's evaluate does
    policy = ActorPolicy(actor, "ovcA7", core.obs_dim, STEPS, seed=DRAWS)
    policy.reset(COPIES)
    for _ in range(STEPS):
        res = core.step(policy.act_batch(obs, ready, core.action_mask()))
        obs, ready = res.obs, res.ready
    assert len(by_policy) == len(by_runner) == STEPS
    assert all((a == b).all() for a, b in zip(by_runner, by_policy))
    assert len({a.tobytes() for a in by_runner}) > 1  # the actions changed over the episode


class FixedDraws:
    """A stand-in for the sampling Generator that hands out the same uniforms ``u [N, B]`` each time."""

    def __init__(self, u: np.ndarray):
        self.u = u

    def random(self, shape):
        assert shape == self.u.shape
        return self.u.copy()


def test_on_a_draw_between_the_kernels_and_torchs_cdf_the_policy_takes_the_kernels_action():
    # The former eval path (torch's softmax, then the same inverse CDF) agrees with the kernel except
    # on a draw that falls between the two CDFs (they differ by a few 1e-7): put one draw there.
    import torch

    from macmarl.networks.actor import mixed_probs
    from macmarl.networks.fused_actor import FusedActorStep

    actor = zoo.load("acac/ovcA7").actor
    core = macmarl_envs.make_vec("ovcA7", num_envs=COPIES, max_cycles=STEPS)
    obs, ready = core.reset(seed=SEED)
    mask = core.action_mask()
    N, B = actor.n_agents, COPIES
    kernel = FusedActorStep(actor)
    kernel.step(obs, np.ones(B, np.int64), ready, mask, np.zeros((N, B, actor.hidden), np.float32),
                np.zeros((N, B)), 0.0)
    with torch.no_grad():
        logits, _ = actor.step(torch.from_numpy(obs).transpose(0, 1), torch.ones(N, B, dtype=torch.long),
                               actor.initial_state(B))
        p_torch = mixed_probs(logits, 0.0, torch.from_numpy(mask.transpose(1, 0, 2) > 0)).numpy()
    c_kernel, c_torch = np.cumsum(kernel.probs, -1), np.cumsum(p_torch, -1)
    c_kernel, c_torch = c_kernel / c_kernel[..., -1:], c_torch / c_torch[..., -1:]
    gap = np.abs(c_kernel - c_torch)[..., :-1]
    n, b, j = np.unravel_index(np.argmax(gap), gap.shape)
    assert gap[n, b, j] > 1e-9, "the two CDFs agree everywhere: no draw can tell the paths apart"
    u = np.full((N, B), 0.5)
    u[n, b] = (float(c_kernel[n, b, j]) + float(c_torch[n, b, j])) / 2

    runner_kernel = FusedActorStep(actor)  # what the runner calls on its first step of an episode
    expected = runner_kernel.step(obs, np.ones(B, np.int64), ready, mask,
                                  np.zeros((N, B, actor.hidden), np.float32), u, 0.0)
    by_torch = int((c_torch[n, b] < u[n, b]).sum())
    assert by_torch != expected[b, n]  # the draw tells the two paths apart
    policy = ActorPolicy(actor, "ovcA7", core.obs_dim, STEPS)
    policy.reset(B)
    policy.rng = FixedDraws(u)
    assert (policy.act_batch(obs, ready, mask) == expected).all()
