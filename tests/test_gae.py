"""Macro/micro GAE and n-step returns against closed-form answers (incl. the paper's appendix D)."""

import numpy as np
import pytest
import torch

from macmarl.gae import segment_gae, segment_nstep_return

GAMMA = 0.9
POINTS = [0, 2, 4, 7, 8, 9, 11]  # appendix D: new macro-observations at these steps
RNG = np.random.default_rng(7)
REWARDS = RNG.normal(size=11)  # r_0 .. r_10
VALUES = RNG.normal(size=len(POINTS))  # V at every point, V_11 last


def _segments():
    R, tau = [], []
    for a, b in zip(POINTS[:-1], POINTS[1:]):
        R.append(sum(GAMMA ** (u - a) * REWARDS[u] for u in range(a, b)))
        tau.append(b - a)
    return np.array(R), np.array(tau)


def _deltas(terminated):
    R, tau = _segments()
    V = VALUES
    boot = V[1:].copy()
    if terminated:
        boot[-1] = 0.0
    return R + GAMMA ** tau * boot - V[:-1]


def _run(lam, mode, terminated, faithful=False):
    R, tau = _segments()
    return segment_gae(torch.tensor(R[None]), torch.tensor(tau[None]), torch.tensor(VALUES[None]),
                       torch.tensor([terminated]), torch.ones(1, len(R), dtype=torch.bool), GAMMA, lam, mode,
                       faithful)


@pytest.mark.parametrize("terminated", [False, True])
@pytest.mark.parametrize("lam", [0.0, 0.5, 0.95, 1.0])
def test_appendix_d_macro_and_micro(lam, terminated):
    delta = _deltas(terminated)
    l = np.array(POINTS)
    for mode in ("macro", "micro"):
        adv, target = _run(lam, mode, terminated)
        for k in range(len(delta)):
            m = np.arange(k, len(delta))
            lam_pow = lam ** (m - k) if mode == "macro" else lam ** (l[m] - l[k])
            expected = np.sum(lam_pow * GAMMA ** (l[m] - l[k]) * delta[m])
            assert adv[0, k].item() == pytest.approx(expected, abs=1e-12)
        np.testing.assert_allclose(target[0].numpy(), adv[0].numpy() + VALUES[:-1], atol=1e-12)


def test_appendix_d_eq13_first_terms():
    # A_0 = d0 + g^2 lam d2 + g^4 lam^2 d4 + g^7 lam^3 d7 + ... (the paper's equation 13)
    lam = 0.7
    d = _deltas(False)
    adv, _ = _run(lam, "macro", False)
    expected = sum(lam ** k * GAMMA ** POINTS[k] * d[k] for k in range(6))
    assert adv[0, 0].item() == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("terminated", [False, True])
def test_lambda_one_is_return_minus_baseline(terminated):
    adv, _ = _run(1.0, "macro", terminated)
    ret = sum(GAMMA ** t * REWARDS[t] for t in range(11)) + (0.0 if terminated else GAMMA ** 11 * VALUES[-1])
    assert adv[0, 0].item() == pytest.approx(ret - VALUES[0], abs=1e-12)


def test_lambda_zero_is_one_step_td():
    adv, _ = _run(0.0, "macro", False)
    np.testing.assert_allclose(adv[0].numpy(), _deltas(False), atol=1e-12)


def test_faithful_last_target_reproduces_reference_bug():
    adv, fixed = _run(0.95, "macro", True)
    _, faithful = _run(0.95, "macro", True, faithful=True)
    np.testing.assert_allclose(faithful[0, :-1].numpy(), fixed[0, :-1].numpy())
    assert faithful[0, -1].item() == pytest.approx(adv[0, -1].item())
    assert fixed[0, -1].item() == pytest.approx(adv[0, -1].item() + VALUES[-2])


# Exact oracle: gamma = lambda = 1/2 keeps every quantity a binary fraction, so results are compared
# with ``==``. The macro-mode advantages and the faithful targets are the numbers the reference's
# ``Learner_ACAC._get_gae`` returns for this episode (run once, not copied): truncated
# adv [1.5, 2.0, 4.0], Gt [2.0, 3.0, 4.0]; terminated adv [1.4375, 1.75, 2.0], Gt [1.9375, 2.75, 2.0].
EXACT_R, EXACT_TAU, EXACT_V = [1.0, 2.0, 4.0], [1, 2, 1], [0.5, 1.0, 2.0, 4.0]


@pytest.mark.parametrize("terminated,mode,adv,fixed,faithful", [
    (False, "macro", [1.5, 2.0, 4.0], [2.0, 3.0, 6.0], [2.0, 3.0, 4.0]),
    (True, "macro", [1.4375, 1.75, 2.0], [1.9375, 2.75, 4.0], [1.9375, 2.75, 2.0]),
    (False, "micro", [1.4375, 1.75, 4.0], [1.9375, 2.75, 6.0], [1.9375, 2.75, 4.0]),
])
def test_exact_binary_fraction_oracle(terminated, mode, adv, fixed, faithful):
    args = (torch.tensor([EXACT_R], dtype=torch.float64), torch.tensor([EXACT_TAU]),
            torch.tensor([EXACT_V], dtype=torch.float64), torch.tensor([terminated]), torch.ones(1, 3, dtype=torch.bool),
            0.5, 0.5, mode)
    a, t = segment_gae(*args)
    assert a[0].tolist() == adv and t[0].tolist() == fixed
    a2, t2 = segment_gae(*args, faithful_last_target=True)
    assert a2[0].tolist() == adv and t2[0].tolist() == faithful


def test_single_segment_episode_and_padding():
    # K = 1 (reference bug #2) padded next to a longer episode; padding must not leak.
    R = torch.tensor([[2.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    tau = torch.tensor([[3, 0, 0], [1, 2, 1]])
    V = torch.tensor([[0.5, 4.0, 9.0, 9.0], [0.1, 0.2, 0.3, 0.4]])
    valid = torch.tensor([[True, False, False], [True, True, True]])
    term = torch.tensor([False, True])
    adv, target = segment_gae(R, tau, V, term, valid, GAMMA, 0.9)
    assert adv[0, 0].item() == pytest.approx(2.0 + GAMMA ** 3 * 4.0 - 0.5)
    assert target[0, 0].item() == pytest.approx(2.0 + GAMMA ** 3 * 4.0)
    assert torch.all(adv[0, 1:] == 0) and torch.all(target[0, 1:] == 0)
    alone, _ = segment_gae(R[1:], tau[1:], V[1:], term[1:], valid[1:], GAMMA, 0.9)
    torch.testing.assert_close(adv[1:], alone)


def test_nstep_return_limits():
    R, tau = _segments()
    args = (torch.tensor(R[None]), torch.tensor(tau[None]), torch.tensor(VALUES[None]), torch.tensor([False]),
            torch.ones(1, 6, dtype=torch.bool), GAMMA)
    one = segment_nstep_return(*args, n=1)[0].numpy()
    np.testing.assert_allclose(one, R + GAMMA ** tau * VALUES[1:], atol=1e-12)
    full = segment_nstep_return(*args, n=50)[0].numpy()
    l = np.array(POINTS)
    for k in range(6):
        mc = sum(GAMMA ** (t - l[k]) * REWARDS[t] for t in range(l[k], 11)) + GAMMA ** (11 - l[k]) * VALUES[-1]
        assert full[k] == pytest.approx(mc, abs=1e-12)
    two = segment_nstep_return(*args, n=2)[0].numpy()
    assert two[1] == pytest.approx(R[1] + GAMMA ** tau[1] * R[2] + GAMMA ** (l[3] - l[1]) * VALUES[3], abs=1e-12)


def test_bad_arguments_are_named():
    R = torch.zeros(1, 2)
    with pytest.raises(ValueError, match="lambda_mode"):
        segment_gae(R, R.long(), torch.zeros(1, 3), torch.zeros(1, dtype=torch.bool), R.bool(), 0.9, 0.9, "per-step")
    with pytest.raises(ValueError, match="values must have shape"):
        segment_gae(R, R.long(), torch.zeros(1, 2), torch.zeros(1, dtype=torch.bool), R.bool(), 0.9, 0.9)


def _loop_gae(delta, chain):
    """The sequential reverse loop that ``segment_gae`` replaced: ``A_k = delta_k + chain_k A_{k+1}``."""
    adv, running = torch.zeros_like(delta), torch.zeros_like(delta[:, 0])
    for k in range(delta.shape[1] - 1, -1, -1):
        running = delta[:, k] + chain[:, k] * running
        adv[:, k] = running
    return adv


def _loop_nstep(R, tau, V, term, valid, gamma, n):
    """Term-by-term n-step return (the loop ``segment_nstep_return`` replaced), in float64."""
    G = torch.zeros_like(R)
    K_e = valid.sum(1)
    for e in range(R.shape[0]):
        for k in range(int(K_e[e])):
            disc, m = 1.0, min(n, int(K_e[e]) - k)
            for j in range(m):
                G[e, k] += disc * R[e, k + j]
                disc *= gamma ** float(tau[e, k + j])
            if not (term[e] and k + m == K_e[e]):
                G[e, k] += disc * V[e, k + m]
    return G


def _random_padded_batch(seed, E=7, K=301):
    gen = torch.Generator().manual_seed(seed)
    K_e = torch.randint(1, K + 1, (E,), generator=gen)
    K_e[0] = K
    valid = torch.arange(K)[None] < K_e[:, None]
    R = torch.randn(E, K, generator=gen, dtype=torch.float64) * valid
    tau = torch.randint(1, 6, (E, K), generator=gen) * valid
    V = torch.randn(E, K + 1, generator=gen, dtype=torch.float64)
    term = torch.rand(E, generator=gen) < 0.5
    return R, tau, V, term, valid


@pytest.mark.parametrize("mode", ["macro", "micro"])
@pytest.mark.parametrize("K", [1, 2, 5, 64, 301])
def test_vectorised_gae_equals_the_sequential_loop(mode, K):
    R, tau, V, term, valid = _random_padded_batch(K, K=K)
    gamma, lam = 0.97, 0.9
    adv, target = segment_gae(R, tau, V, term, valid, gamma, lam, mode)
    vf = valid.double()
    g = gamma ** tau.double()
    cont = torch.ones_like(R)
    cont[torch.arange(R.shape[0]), valid.sum(1) - 1] = (~term).double()
    delta = (R + g * cont * V[:, 1:] - V[:, :-1]) * vf
    chain = (g * lam if mode == "macro" else (gamma * lam) ** tau.double()) * vf
    want = _loop_gae(delta, chain)
    torch.testing.assert_close(adv, want, rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(target, (want + V[:, :-1]) * vf, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("n", [1, 2, 3, 5, 7, 10, 12])
def test_vectorised_nstep_return_equals_the_term_by_term_sum(n):
    R, tau, V, term, valid = _random_padded_batch(n, E=5, K=40)
    got = segment_nstep_return(R, tau, V, term, valid, 0.95, n)
    torch.testing.assert_close(got, _loop_nstep(R, tau, V, term, valid, 0.95, n), rtol=1e-12, atol=1e-12)


def test_returns_make_no_tensor_off_their_inputs_device():
    """The learner's device bug (a CPU ``zeros`` added to device tensors) shows on ``meta`` tensors."""
    R, tau, V, term, valid = (t.to("meta") for t in _random_padded_batch(0, E=3, K=9))
    adv, target = segment_gae(R, tau, V, term, valid, 0.9, 0.95)
    assert adv.device.type == target.device.type == "meta"
    assert segment_nstep_return(R, tau, V, term, valid, 0.9, 5).device.type == "meta"
    from macmarl.gae import own_nstep_return

    own = [t.reshape(1, 3, -1).expand(2, 3, -1) for t in (R, tau, V[:, 1:], valid)]
    assert own_nstep_return(*own[:3], term[None].expand(2, 3), own[3], 0.9, 3).device.type == "meta"
