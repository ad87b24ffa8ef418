"""n-step macro-level returns (joint segments and own macro-actions) against closed-form answers."""

import numpy as np
import pytest
import torch

from macmarl.gae import own_nstep_return, segment_nstep_return

GAMMA = 0.9
R = np.array([1.0, -2.0, 3.0, 0.5])  # R_k of four joint segments
TAU = np.array([1, 2, 1, 3])  # tau_k
L = np.concatenate([[0], np.cumsum(TAU)])  # l_0..l_4 = 0, 1, 3, 4, 7
V = np.array([10.0, 20.0, -30.0, 40.0, 50.0])  # V(l_0..l_4)


def _nstep(n, terminated, R=R, TAU=TAU, V=V):
    K = len(R)
    return segment_nstep_return(torch.tensor(R[None]), torch.tensor(TAU[None]), torch.tensor(V[None]),
                                torch.tensor([terminated]), torch.ones(1, K, dtype=torch.bool), GAMMA, n)[0].numpy()


def _closed_form(n, terminated):
    """G_k = sum_{j<n, k+j<K} gamma^(l_{k+j}-l_k) R_{k+j} + gamma^(l_{k+m}-l_k) V(l_{k+m}), m = min(n, K-k)."""
    K = len(R)
    out = []
    for k in range(K):
        m = min(n, K - k)
        g = sum(GAMMA ** (L[k + j] - L[k]) * R[k + j] for j in range(m))
        if not (terminated and k + m == K):
            g += GAMMA ** (L[k + m] - L[k]) * V[k + m]
        out.append(g)
    return np.array(out)


@pytest.mark.parametrize("terminated", [False, True])
def test_one_step_is_reward_plus_discounted_next_value(terminated):
    got = _nstep(1, terminated)
    want = R + GAMMA ** TAU * V[1:]
    if terminated:
        want[-1] = R[-1]
    np.testing.assert_allclose(got, want, rtol=1e-12)
    np.testing.assert_allclose(_nstep(0, terminated), got, rtol=1e-12)  # n <= 1: the one-step target


@pytest.mark.parametrize("terminated", [False, True])
def test_n_equal_k_is_the_monte_carlo_return_with_final_bootstrap(terminated):
    K = len(R)
    got = _nstep(K, terminated)
    mc = np.array([sum(GAMMA ** (L[j] - L[k]) * R[j] for j in range(k, K)) for k in range(K)])
    boot = 0.0 if terminated else 1.0
    np.testing.assert_allclose(got, mc + boot * GAMMA ** (L[K] - L[:K]) * V[K], rtol=1e-12)
    np.testing.assert_allclose(_nstep(K + 7, terminated), got, rtol=1e-12)  # n beyond K changes nothing


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("terminated", [False, True])
def test_intermediate_n_matches_closed_form(n, terminated):
    np.testing.assert_allclose(_nstep(n, terminated), _closed_form(n, terminated), rtol=1e-12)


def test_truncation_and_termination_differ_only_where_the_final_value_is_reached():
    for n in (1, 2, 4):
        diff = _nstep(n, False) - _nstep(n, True)
        K = len(R)
        want = np.array([GAMMA ** (L[K] - L[k]) * V[K] if k + n >= K else 0.0 for k in range(K)])
        np.testing.assert_allclose(diff, want, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("n,truncated,terminated", [
    (1, [1.5, 2.5, 6.0], [1.5, 2.5, 4.0]),
    (2, [2.25, 3.5, 6.0], [2.25, 3.0, 4.0]),
    (3, [2.75, 3.5, 6.0], [2.5, 3.0, 4.0]),
])
def test_exact_binary_fraction_oracle(n, truncated, terminated):
    """gamma = 1/2, R = [1, 2, 4], tau = [1, 2, 1] (l = 0, 1, 3, 4), V(l_0..l_3) = [1/2, 1, 2, 4], by hand:
    e.g. n = 2, k = 1: R_1 + gamma^2 R_2 + gamma^(l_3 - l_1) V(l_3) = 2 + 1 + 1/2 (no last term if terminated)."""
    for term, want in ((False, truncated), (True, terminated)):
        got = segment_nstep_return(torch.tensor([[1.0, 2.0, 4.0]], dtype=torch.float64), torch.tensor([[1, 2, 1]]),
                                   torch.tensor([[0.5, 1.0, 2.0, 4.0]], dtype=torch.float64), torch.tensor([term]),
                                   torch.ones(1, 3, dtype=torch.bool), 0.5, n)
        assert got[0].tolist() == want


def test_padded_episodes_do_not_leak_into_each_other():
    """A short episode padded to the long one's length gives the same returns as alone."""
    K = len(R)
    short = 2
    Rb = np.zeros((2, K))
    Rb[0], Rb[1, :short] = R, R[:short]
    taub = np.zeros((2, K), np.int64)
    taub[0], taub[1, :short] = TAU, TAU[:short]
    Vb = np.zeros((2, K + 1))
    Vb[0], Vb[1, : short + 1] = V, V[: short + 1]
    valid = torch.zeros(2, K, dtype=torch.bool)
    valid[0], valid[1, :short] = True, True
    got = segment_nstep_return(torch.tensor(Rb), torch.tensor(taub), torch.tensor(Vb), torch.tensor([False, True]),
                               valid, GAMMA, 3).numpy()
    np.testing.assert_allclose(got[0], _nstep(3, False), rtol=1e-12)
    np.testing.assert_allclose(got[1, :short], _nstep(3, True, R[:short], TAU[:short], V[: short + 1]), rtol=1e-12)
    assert np.all(got[1, short:] == 0.0)


def test_own_return_uses_each_agents_macro_actions_and_terminal_flag():
    """Two agents, one episode: agent 0 has 3 macro-actions (terminal), agent 1 has 2 (bootstrapped)."""
    own_r = torch.tensor([[[1.0, 2.0, 3.0]], [[5.0, -1.0, 0.0]]], dtype=torch.float64)
    own_len = torch.tensor([[[2, 1, 3]], [[4, 1, 0]]])
    nxt = torch.tensor([[[7.0, 8.0, 9.0]], [[6.0, 4.0, 0.0]]], dtype=torch.float64)
    valid = torch.tensor([[[True, True, True]], [[True, True, False]]])
    terminal = torch.tensor([[True], [False]])
    G = own_nstep_return(own_r, own_len, nxt, terminal, valid, GAMMA, 2).numpy()
    g = GAMMA
    want0 = [1 + g ** 2 * 2 + g ** 3 * 8, 2 + g * 3, 3]  # last: terminal, no bootstrap
    want1 = [5 + g ** 4 * (-1) + g ** 5 * 4, -1 + g * 4, 0]
    np.testing.assert_allclose(G[0, 0], want0, rtol=1e-12)
    np.testing.assert_allclose(G[1, 0], want1, rtol=1e-12)


def test_bad_shapes_name_the_problem():
    x = torch.zeros(1, 3)
    with pytest.raises(ValueError, match="values must have shape"):
        segment_nstep_return(x, x.long(), torch.zeros(1, 3), torch.tensor([False]), x.bool(), GAMMA, 2)
    y = torch.zeros(2, 1, 3)
    with pytest.raises(ValueError, match="terminal must have shape"):
        own_nstep_return(y, y.long(), y, torch.zeros(2, dtype=torch.bool), y.bool(), GAMMA, 2)
