"""The collection step of :class:`~macmarl.networks.actor.StackedActor` as one numba kernel.

Per micro-step the runner needs, for every ready agent of every env copy, the actor's new
hidden state and an action sampled from the epsilon-mixture policy. :class:`FusedActorStep`
does all of it in one call: time embedding, ``FC LReLU FC LReLU GRU FC LReLU [LayerNorm] FC``,
the mixture ``(1 - eps) softmax(z) + eps / |A_avail|`` over the available actions, and the
inverse-CDF draw from uniforms the runner took from its NumPy Generator. Busy agents are
skipped (their hidden state is kept; ``-1`` is sent).

It reads the actor's own parameters through zero-copy NumPy views of their storage, so an
optimiser step or ``load_state_dict`` (both in place) is seen at the next call; a replaced
storage (``param.data = ...``, a copy back from another device) is noticed by
:meth:`FusedActorStep.refresh` from its ``data_ptr`` and the views are taken again.
Parameters must be float32 on the CPU.

Not bit-identical to :meth:`StackedActor.step`: the products (:func:`~macmarl.networks.numerics.dense`)
are summed in another order than torch's GEMM (with fused multiply-adds), and ``exp``, sigmoid,
tanh and the lerp are the float32 functions of :mod:`macmarl.networks.numerics` (a few ulp), so
the probabilities agree with torch's to a few 1e-7, about as close as either is to a float64
evaluation (tested to 1e-6). The draw uses the arithmetic of the former torch path
(``numpy.cumsum`` of the float32 probabilities against a float64 threshold), so an action can
differ from it only when a uniform falls that close to a CDF boundary
(``benchmarks/fused_actor.py`` counts such draws). A ready agent with no available action
(an all-zero mask row) draws uniformly over all actions.
"""

from __future__ import annotations

import numpy as np
import torch
from numba import njit

from macmarl.networks.actor import StackedActor
from macmarl.networks.numerics import dense, exp32, lerp, sigmoid, tanh

F32 = np.float32
_NEG_SLOPE = F32(0.01)  # torch.nn.functional.leaky_relu's default


@njit(cache=True)
def _leaky_relu(y, rows):
    for r in range(rows):
        o = y[r]
        for j in range(o.shape[0]):
            o[j] = o[j] if o[j] > F32(0.0) else o[j] * _NEG_SLOPE


@njit(cache=True)
def fused_act(obs, time, ready, mask, u, eps, table, w1, b1, w2, b2, w_ih, b_ih, w_hh, b_hh, w3, b3,
              ln_w, ln_b, ln_eps, wo, bo, h, probs, actions):
    """One collection step for ``obs [B, N, D]`` (see the module docstring); returns False when a
    time index lies outside the embedding table (nothing is then written).

    ``time [B]`` 1-based step of each copy; ``ready [B, N]``; ``mask [B, N, A]`` int8, or with 0
    columns for no masks; ``u [N, B]`` float64 uniforms; ``table [R, E]`` (``E = 0``: no time
    embedding); weights ``[N, in, out]``, biases ``[N, 1, out]``; ``ln_w``/``ln_b`` with 0
    columns for no LayerNorm. Writes ``h [N, B, H]`` (ready rows), ``probs [N, B, A]`` (ready
    rows) and ``actions [B, N]`` (``-1`` for busy agents).
    """
    B, N, D = obs.shape
    E = table.shape[1]
    H = h.shape[2]
    A = wo.shape[2]
    m0, m1 = w1.shape[2], w3.shape[2]
    has_mask = mask.shape[2] > 0
    has_ln = ln_w.shape[2] > 0
    if E > 0:
        for b in range(B):
            if time[b] < 0 or time[b] >= table.shape[0]:
                return False
    W = max(3 * H, A)
    rows = np.empty(B, np.int64)
    x0 = np.empty((B, D + E), np.float32)
    y1 = np.empty((B, m0), np.float32)
    y2 = np.empty((B, m0), np.float32)
    gi = np.empty((B, 3 * H), np.float32)
    gh = np.empty((B, 3 * H), np.float32)
    hp = np.empty((B, H), np.float32)
    hn = np.empty((B, H), np.float32)
    y3 = np.empty((B, m1), np.float32)
    z = np.empty((B, A), np.float32)
    pre = np.empty(W, np.float32)
    act = np.empty(W, np.float32)
    bits = np.empty(W, np.int32)
    cdf = np.empty(A, np.float32)
    keep = F32(1.0 - eps)
    for n in range(N):
        R = 0
        for b in range(B):
            actions[b, n] = -1
            if ready[b, n]:
                rows[R] = b
                R += 1
        if R == 0:
            continue
        for r in range(R):
            b = rows[r]
            for k in range(D):
                x0[r, k] = obs[b, n, k]
            for k in range(E):
                x0[r, D + k] = table[time[b], k]
            for k in range(H):
                hp[r, k] = h[n, b, k]
        dense(x0, R, w1[n], b1[n, 0], y1)
        _leaky_relu(y1, R)
        dense(y1, R, w2[n], b2[n, 0], y2)
        _leaky_relu(y2, R)
        dense(y2, R, w_ih[n], b_ih[n, 0], gi)
        dense(hp, R, w_hh[n], b_hh[n, 0], gh)
        for r in range(R):
            for k in range(2 * H):
                act[k] = gi[r, k] + gh[r, k]
            sigmoid(act[: 2 * H], bits)  # r | z gates
            for k in range(H):
                pre[2 * H + k] = gi[r, 2 * H + k] + act[k] * gh[r, 2 * H + k]
            tanh(pre[2 * H: 3 * H], act[2 * H: 3 * H], bits)
            for k in range(H):
                hn[r, k] = lerp(act[2 * H + k], hp[r, k], act[H + k])  # (1 - z) n + z h
                h[n, rows[r], k] = hn[r, k]
        dense(hn, R, w3[n], b3[n, 0], y3)
        _leaky_relu(y3, R)
        if has_ln:
            for r in range(R):
                mean = 0.0
                for k in range(m1):
                    mean += y3[r, k]
                mean /= m1
                var = 0.0
                for k in range(m1):
                    var += (y3[r, k] - mean) ** 2
                var /= m1
                rstd = 1.0 / np.sqrt(var + ln_eps)
                for k in range(m1):
                    y3[r, k] = ln_b[n, 0, k] + F32((y3[r, k] - mean) * rstd) * ln_w[n, 0, k]
        dense(y3, R, wo[n], bo[n, 0], z)
        for r in range(R):
            b = rows[r]
            top = -np.inf
            n_avail = 0
            for a in range(A):
                if not has_mask or mask[b, n, a] > 0:
                    n_avail += 1
                    top = max(top, z[r, a])
            p = probs[n, b]
            if n_avail == 0:  # a ready agent whose core offers no action: uniform, so that the draw is defined
                for a in range(A):
                    p[a] = F32(1.0) / F32(A)
            else:
                for a in range(A):
                    act[a] = z[r, a] - top
                exp32(act[:A], bits)
                total = 0.0
                for a in range(A):
                    if has_mask and mask[b, n, a] == 0:
                        act[a] = 0.0
                    total += act[a]
                floor = F32(eps / n_avail)
                for a in range(A):
                    available = not has_mask or mask[b, n, a] > 0
                    p[a] = F32(act[a] / total) * keep + floor if available else F32(0.0)
            # numpy.cumsum over float32, then count(cdf < u * cdf[-1]) in float64, as the torch path did
            acc = F32(0.0)
            for a in range(A):
                acc += p[a]
                cdf[a] = acc
            thr = u[n, b] * np.float64(cdf[A - 1])
            chosen = 0
            for a in range(A):
                if np.float64(cdf[a]) < thr:
                    chosen += 1
            actions[b, n] = min(chosen, A - 1)
    return True


class FusedActorStep:
    """Samples the next actions of a :class:`StackedActor` in place of its torch ``step``.

    ``step(obs, time, ready, mask, h, u, eps)`` with the runner's arrays: ``obs [B, N, D]``
    float32, ``time [B]`` int64 (1-based), ``ready [B, N]`` bool, ``mask [B, N, A]`` int8 or
    None, ``h [N, B, H]`` float32 (updated in place), ``u [N, B]`` uniforms in ``[0, 1)``.
    Returns the actions ``[B, N]`` int64; :attr:`probs` ``[N, B, A]`` holds the policy of the
    ready rows of the last call.

    The views are checked by :meth:`refresh`, which a caller runs whenever the parameters may
    have been replaced since the last step (the runner: at the start of every collection and
    evaluation); in-place updates need no refresh. A stale view still points at live memory
    (it holds its tensor), so a missed refresh gives old weights, never freed memory.
    """

    def __init__(self, actor: StackedActor):
        self.actor = actor
        self._key: list[int] | None = None
        self._views: tuple = ()
        self._no_mask = np.zeros((1, 1, 0), np.int8)
        self.probs = np.zeros((0, 0, 0), np.float32)
        self._actions = np.zeros((0, 0), np.int64)

    def _tensors(self) -> list[torch.Tensor]:
        a = self.actor
        enc = a.encoder
        ts = [enc.fc1.weight, enc.fc1.bias, enc.fc2.weight, enc.fc2.bias, enc.gru.w_ih, enc.gru.b_ih,
              enc.gru.w_hh, enc.gru.b_hh, a.fc3.weight, a.fc3.bias, a.out.weight, a.out.bias]
        if a.norm is not None:
            ts += [a.norm.weight, a.norm.bias]
        if a.time_emb is not None:
            ts.append(a.time_emb.table)
        return ts

    def refresh(self) -> None:
        """Take the zero-copy NumPy views of the actor's parameters again if a storage was replaced."""
        ts = self._tensors()
        key = [t.data_ptr() for t in ts] + [id(t) for t in ts]
        if key == self._key:
            return
        for t in ts:
            if t.device.type != "cpu" or t.dtype != torch.float32:
                raise ValueError(f"the collection actor needs float32 CPU parameters, got {t.dtype} on {t.device}")
        arrs = [t.detach().numpy() for t in ts]
        a = self.actor
        no_ln = np.zeros((a.n_agents, 1, 0), np.float32)
        ln = (arrs[12], arrs[13]) if a.norm is not None else (no_ln, no_ln)
        ln_eps = float(a.norm.eps) if a.norm is not None else 0.0
        table = arrs[-1] if a.time_emb is not None else np.zeros((1, 0), np.float32)
        self._views = (table, *arrs[:10], *ln, ln_eps, arrs[10], arrs[11])
        self._key = key

    def step(self, obs: np.ndarray, time: np.ndarray, ready: np.ndarray, mask: np.ndarray | None, h: np.ndarray,
             u: np.ndarray, eps: float) -> np.ndarray:
        """Advance ``h`` of the ready agents and return their sampled actions (see the class docstring)."""
        if not 0.0 <= eps <= 1.0:
            raise ValueError(f"exploration eps must lie in [0, 1], got {eps}")
        if not self._views:
            self.refresh()
        B, N = ready.shape
        if self._actions.shape != (B, N):
            self.probs = np.zeros((N, B, self.actor.n_actions), np.float32)
            self._actions = np.zeros((B, N), np.int64)
        # one compiled signature whatever dtypes a user's core hands out (no copies for the usual ones)
        mask = self._no_mask if mask is None else np.asarray(mask, np.int8)
        ok = fused_act(np.asarray(obs, np.float32), time, np.asarray(ready, bool), mask, u, float(eps),
                       *self._views, h, self.probs, self._actions)
        if not ok:
            raise ValueError(f"time index {int(time.max())} exceeds the actor's time embedding "
                             f"({self._views[0].shape[0]} rows)")
        return self._actions.copy()
