"""Returns and advantages over joint decision segments (macro-level and micro-level GAE, n-step).

Every algorithm works on the *joint segment* view of an episode (see :mod:`macmarl.buffer`):
segment ``k`` runs from joint decision point ``l_k`` to ``l_{k+1} - 1``, has length
``tau_k`` and discounted team reward ``R_k``. Values are given at the ``K + 1`` points
``l_0 .. l_K``. All functions take episodes padded along ``k`` (``valid`` marks the real
segments) and are vectorised over episodes.

Bootstrapping: an episode that *terminated* at its last joint done step gets no bootstrap;
a *truncated* one is bootstrapped from ``V(l_K)``.
"""

from __future__ import annotations

import torch

LAMBDA_MODES = ("macro", "micro")


def _check_shapes(seg_reward: torch.Tensor, seg_len: torch.Tensor, values: torch.Tensor,
                  terminated: torch.Tensor, valid: torch.Tensor) -> None:
    E, K = seg_reward.shape
    if seg_len.shape != (E, K) or valid.shape != (E, K):
        raise ValueError(f"seg_len and valid must have shape {(E, K)}, got {tuple(seg_len.shape)}, {tuple(valid.shape)}")
    if values.shape != (E, K + 1):
        raise ValueError(f"values must have shape {(E, K + 1)} (one per decision point l_0..l_K), got {tuple(values.shape)}")
    if terminated.shape != (E,):
        raise ValueError(f"terminated must have shape {(E,)}, got {tuple(terminated.shape)}")


def _is_last(valid: torch.Tensor) -> torch.Tensor:
    """``[E, K]`` True at each episode's last real segment."""
    return valid & ~torch.cat([valid[:, 1:], torch.zeros_like(valid[:, :1])], dim=1)


def _continuation(valid: torch.Tensor, terminated: torch.Tensor) -> torch.Tensor:
    """``[E, K]`` 1 where the value after segment k is bootstrapped (0 only at a terminal last segment)."""
    return (~(_is_last(valid) & terminated[:, None])).to(torch.float64)


def _shift(x: torch.Tensor, s: int, fill: float) -> torch.Tensor:
    """``x [E, K]`` moved ``s`` places left along ``K``, the last ``s`` places set to ``fill``."""
    E, K = x.shape
    s = min(s, K)
    if s == 0:
        return x
    return torch.cat([x[:, s:], x.new_full((E, s), fill)], dim=1)


def _reverse_affine_scan(delta: torch.Tensor, chain: torch.Tensor) -> torch.Tensor:
    """``A [E, K]`` with ``A_k = delta_k + chain_k * A_{k+1}`` and ``A_K = 0``, by recursive doubling:
    after the step of width ``s``, ``(a_k, c_k)`` is the composition of the affine maps
    ``x -> delta_j + chain_j x`` for ``j = k .. k + 2s - 1`` (maps past ``K`` send everything to 0).
    ``ceil(log2 K)`` steps of four ops on any device instead of ``K`` steps of a Python loop."""
    a, c = delta, chain
    s = 1
    while s < delta.shape[1]:
        a, c = torch.addcmul(a, c, _shift(a, s, 0.0)), c * _shift(c, s, 0.0)
        s *= 2
    return a


def _window_maps(R: torch.Tensor, g: torch.Tensor, n: int) -> tuple[torch.Tensor, torch.Tensor]:
    """``(ahead, scale) [E, K]``: the composition ``x -> ahead_k + scale_k x`` of the ``n`` affine maps
    ``x -> R_j + g_j x``, ``j = k .. k + n - 1`` (identities past ``K``), from windows of
    ``1, 2, 4, ...`` maps (recursive doubling) joined along the binary digits of ``n``."""
    a, c = R, g  # windows of width w = 1, 2, 4, ...
    ahead, scale = torch.zeros_like(R), torch.ones_like(g)
    w, offset = 1, 0
    while True:
        if n & w:  # append the window of width w starting at k + offset
            ahead = torch.addcmul(ahead, scale, _shift(a, offset, 0.0))
            scale = scale * _shift(c, offset, 1.0)
            offset += w
        if offset == n:
            return ahead, scale
        a, c = torch.addcmul(a, c, _shift(a, w, 0.0)), c * _shift(c, w, 1.0)
        w *= 2


def segment_gae(
    seg_reward: torch.Tensor,
    seg_len: torch.Tensor,
    values: torch.Tensor,
    terminated: torch.Tensor,
    valid: torch.Tensor,
    gamma: float,
    lam: float,
    lambda_mode: str = "macro",
    faithful_last_target: bool = False,
) -> tuple[torch.Tensor, torch.Tensor]:
    """GAE over joint segments; returns ``(advantages [E, K], critic targets [E, K])``.

    ``delta_k = R_k + gamma^tau_k * V(l_{k+1}) - V(l_k)`` (no bootstrap after a terminal
    last segment) and ``A_k = delta_k + c_k * A_{k+1}`` with ``c_k = gamma^tau_k * lam``
    (``lambda_mode="macro"``: lambda once per joint segment, the ACAC choice) or
    ``c_k = (gamma * lam)^tau_k`` (``"micro"``). Targets are ``A_k + V(l_k)``; with
    ``faithful_last_target`` the reference's bug is reproduced: the last segment's target is
    ``A_{K-1}`` alone. Padding entries get 0. Computed in float64, returned in the values' dtype.
    """
    if lambda_mode not in LAMBDA_MODES:
        raise ValueError(f"lambda_mode must be one of {LAMBDA_MODES}, got {lambda_mode!r}")
    if not 0.0 <= lam <= 1.0 or not 0.0 < gamma <= 1.0:
        raise ValueError(f"need 0 <= lam <= 1 and 0 < gamma <= 1, got lam={lam}, gamma={gamma}")
    _check_shapes(seg_reward, seg_len, values, terminated, valid)
    out_dtype = values.dtype
    valid = valid.bool()
    vf = valid.to(torch.float64)
    R = seg_reward.to(torch.float64) * vf
    V = values.to(torch.float64)
    tau = seg_len.to(torch.float64)
    g = gamma ** tau
    chain = g * lam if lambda_mode == "macro" else (gamma * lam) ** tau
    cont = _continuation(valid, terminated.bool())
    delta = (R + g * cont * V[:, 1:] - V[:, :-1]) * vf
    chain = chain * vf
    # A_k = delta_k + chain_k * A_{k+1}; padding after the last real segment has delta 0 and
    # chain 0, so it never leaks in.
    adv = _reverse_affine_scan(delta, chain)
    target = (adv + V[:, :-1]) * vf
    if faithful_last_target:
        target = torch.where(_is_last(valid), adv, target)
    return adv.to(out_dtype), target.to(out_dtype)


def segment_nstep_return(
    seg_reward: torch.Tensor,
    seg_len: torch.Tensor,
    values: torch.Tensor,
    terminated: torch.Tensor,
    valid: torch.Tensor,
    gamma: float,
    n: int,
) -> torch.Tensor:
    """n-step macro return over joint segments (spec 5/6), ``[E, K]``.

    ``G_k = sum_{j<n} gamma^(l_{k+j} - l_k) R_{k+j} + gamma^(l_{k+n} - l_k) V(l_{k+n})``,
    cut at the episode end (bootstrap from ``V(l_K)`` unless terminated). ``n <= 1`` is the
    one-step target ``R_k + gamma^tau_k V(l_{k+1})``.
    """
    _check_shapes(seg_reward, seg_len, values, terminated, valid)
    n = max(int(n), 1)
    valid = valid.bool()
    vf = valid.to(torch.float64)
    R = seg_reward.to(torch.float64) * vf
    V = values.to(torch.float64)
    g = gamma ** seg_len.to(torch.float64)
    # G_k = f_k(f_{k+1}(... f_{k+m-1}(B_k))) with f_j(x) = R_j + g_j x over the m = min(n, K_e - k)
    # segments left in the episode (padding segments are identities: R 0, g 1) and the bootstrap
    # B_k = V(l_{k+m}), 0 when that is the end of a terminated episode.
    K = R.shape[1]
    ahead, scale = _window_maps(R, torch.where(valid, g, torch.ones_like(g)), n)
    n_seg = valid.sum(dim=1, keepdim=True)  # K_e
    reach = torch.arange(K, device=R.device)[None] + n  # k + n
    boot = V.gather(1, torch.minimum(reach, n_seg))
    boot = boot * ~(terminated.bool()[:, None] & (reach >= n_seg))
    G = torch.addcmul(ahead, scale, boot)
    return (G * vf).to(values.dtype)


def own_nstep_return(
    own_reward: torch.Tensor,
    own_len: torch.Tensor,
    next_values: torch.Tensor,
    terminal: torch.Tensor,
    valid: torch.Tensor,
    gamma: float,
    n: int,
) -> torch.Tensor:
    """n-step return of every agent over its *own* completed macro-actions (Mac-IAICC, spec 6.2).

    Shapes ``[N, E, M]`` (``terminal``: ``[N, E]``). Macro-action ``j`` of an agent brings
    ``own_reward[j] = sum gamma^(u - start_j) r_u`` over its ``own_len[j]`` micro-steps;
    ``next_values[j]`` is the value at the agent's next start (the step after ``j`` ends).
    ``terminal`` marks sequences whose last macro-action ended with the terminated episode
    (no bootstrap there). This is :func:`segment_nstep_return` with the agent's macro-actions
    as the segments.
    """
    N, E, M = own_reward.shape
    if next_values.shape != (N, E, M) or own_len.shape != (N, E, M) or valid.shape != (N, E, M):
        raise ValueError(f"own_len, next_values and valid must have shape {(N, E, M)}, got "
                         f"{tuple(own_len.shape)}, {tuple(next_values.shape)}, {tuple(valid.shape)}")
    if terminal.shape != (N, E):
        raise ValueError(f"terminal must have shape {(N, E)}, got {tuple(terminal.shape)}")
    values = torch.cat([torch.zeros_like(next_values[..., :1]), next_values], dim=-1)  # V at start 0 unused
    G = segment_nstep_return(own_reward.reshape(N * E, M), own_len.reshape(N * E, M),
                             values.reshape(N * E, M + 1), terminal.reshape(N * E), valid.reshape(N * E, M),
                             gamma, n)
    return G.reshape(N, E, M)
