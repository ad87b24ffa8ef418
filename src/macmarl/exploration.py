"""Count-based novelty over the env's global state: an intrinsic reward for training only.

Beyond the paper (issue 26 item 3, ``algo.novelty_coef``; the variant ``acac_novelty``). Each
micro-step adds ``coef / sqrt(n(s'))`` to the team reward the learner trains on, where ``n(s')``
counts how often the training runner has reached the global state ``s'`` (``core.state()``,
compared exactly, as the bytes of its row) so far in the run, this visit included. The counts
are a centralised quantity, which CTDE allows at training time: the actors never see them and
evaluation returns are the env's own rewards. On a state that ends an episode the bonus is
zero (the core has already reset that copy, so the state after the step is not the one reached).

Why the global state: on BoxPushing one agent's 5-bit observation repeats everywhere on the
grid, so counts over it say nothing; the state (both agents' cells and headings, the three
boxes' cells) changes when a box moves, and the big box moves only when both agents push it
together, so its first moves are exactly the rare joint event the small-box optimum hides.
"""

from __future__ import annotations

import numpy as np


class StateNoveltyBonus:
    """``bonus(states, ended)`` -> ``[B]`` float64 intrinsic rewards; counts persist in ``state_dict``."""

    def __init__(self, coef: float):
        if not coef > 0:
            raise ValueError(f"novelty coefficient must be positive, got {coef!r}")
        self.coef = float(coef)
        self.counts: dict[bytes, int] = {}

    def __call__(self, states: np.ndarray, ended: np.ndarray) -> np.ndarray:
        """``states`` ``[B, S]`` after the step, ``ended`` ``[B]`` bool: the copies whose episode ended."""
        rows = np.ascontiguousarray(states)
        out = np.zeros(rows.shape[0])
        counts = self.counts
        for b in np.flatnonzero(~ended):
            key = rows[b].tobytes()
            n = counts.get(key, 0) + 1
            counts[key] = n
            out[b] = self.coef / np.sqrt(n)
        return out

    def state_dict(self) -> dict:
        """The counts as arrays (a checkpoint holds no bytes objects): one uint8 row per state."""
        keys = list(self.counts)
        width = len(keys[0]) if keys else 0
        return {"coef": self.coef, "keys": np.frombuffer(b"".join(keys), np.uint8).reshape(len(keys), width),
                "counts": np.fromiter(self.counts.values(), np.int64, len(keys))}

    def load_state_dict(self, state: dict) -> None:
        if float(state["coef"]) != self.coef:
            raise ValueError(f"checkpoint's novelty coefficient {state['coef']} differs from the run's {self.coef}")
        keys, counts = np.asarray(state["keys"], np.uint8), np.asarray(state["counts"], np.int64)
        if keys.shape[0] != counts.shape[0]:
            raise ValueError(f"novelty counts: {keys.shape[0]} states but {counts.shape[0]} counts")
        self.counts = {row.tobytes(): int(n) for row, n in zip(keys, counts)}
