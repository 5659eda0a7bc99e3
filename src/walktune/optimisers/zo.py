"""Structured zeroth-order ascent: finite differences along random orthonormal directions.

The paper's stated future work (structured zeroth-order methods, Rando et al.). Each iteration k
evaluates one batch around a trial point y_k:

    y_k = P(c_k + alpha_k * d_k),  probes y_k +- h_k p_i,  i = 1..l,

with [p_1 .. p_l] the orthonormal columns of the QR factor of a Gaussian 14 x l matrix, and the
central-difference gradient estimate (on log-score, since G1/G2 span orders of magnitude)

    g_k = (14 / l) * sum_i (f(y_k + h_k p_i) - f(y_k - h_k p_i)) / (2 h_k) * p_i.

Step-size rule: if f(y_k) >= f(c_k) the step is accepted (c_{k+1} = y_k, d_{k+1} = g_k / |g_k|,
alpha grows x1.5 up to ``alpha_max``); otherwise c and d are kept and alpha halves (a backtracking
line search spread over iterations). A probe better than both becomes the centre (greedy
safeguard for the discontinuities a fall creates). Below ``alpha_min``, or on a flat plateau, the
search restarts from a uniform random point. Bounds: P projects onto [h, 1 - h]^14, so every
probe y +- h p lies in the box (|p_j| <= 1). Generational, with batches of 1 + 2 l points; the
popsize setting is that batch size.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from walktune.errors import ConfigurationError
from walktune.gains import N_GAINS
from walktune.optimisers.base import Candidate, Optimiser, OptimiserSettings


class StructuredZerothOrder(Optimiser):
    name = "zo"
    default_popsize = 15  # 1 trial point + 2 x 7 probes
    default_options = {"alpha0": 0.15, "alpha_min": 1e-3, "alpha_max": 0.5, "h0": 0.03, "start": "centre"}

    def __init__(self, settings: OptimiserSettings) -> None:
        super().__init__(settings)
        if self.popsize < 3:
            raise ConfigurationError(f"zo: popsize must be >= 3 (a trial point and 2 probes), got {self.popsize}")
        if self.options["start"] not in ("centre", "random"):
            raise ConfigurationError(f"zo: start must be 'centre' or 'random', got {self.options['start']!r}")
        self._n_directions = (self.popsize - 1) // 2
        self._rng = np.random.default_rng(settings.seed)
        self._iteration = 0
        self._restart(np.full(N_GAINS, 0.5) if self.options["start"] == "centre" else self._rng.random(N_GAINS))

    # --- iteration bookkeeping ---------------------------------------------------------------
    def _restart(self, start: np.ndarray) -> None:
        self._centre = start
        self._centre_value = -np.inf
        self._direction = np.zeros(N_GAINS)
        self._alpha = float(self.options["alpha0"])
        self._flat_iterations = 0
        self._new_batch()

    @property
    def _h(self) -> float:
        return max(1e-4, min(float(self.options["h0"]), self._alpha / 2))

    def _new_batch(self) -> None:
        h = self._h
        trial = np.clip(self._centre + self._alpha * self._direction, h, 1.0 - h)
        q, _ = np.linalg.qr(self._rng.standard_normal((N_GAINS, self._n_directions)))
        self._directions = q.T  # (l, 14), orthonormal rows
        probes = [trial + sign * h * p for p in self._directions for sign in (1.0, -1.0)]
        self._batch = [trial, *probes]
        self._batch_h = h
        self._values: list[float | None] = [None] * len(self._batch)
        self._next_index = 0

    def _ask_limit(self) -> int | None:
        return len(self._batch) - self._next_index

    def _ask_one(self) -> tuple[np.ndarray, int, Any]:
        index = self._next_index
        self._next_index += 1
        return np.clip(self._batch[index], 0.0, 1.0), self._iteration, (self._iteration, index)

    def _tell(self, candidate: Candidate, score: float) -> None:
        iteration, index = candidate.handle
        if iteration != self._iteration:
            raise RuntimeError(f"zo: candidate {candidate.id} belongs to iteration {iteration}, not {self._iteration}")
        self._values[index] = float(np.log(max(score, 1e-300)))
        if self._next_index == len(self._batch) and all(v is not None for v in self._values):
            self._update()

    def _update(self) -> None:
        values = np.array(self._values, dtype=float)
        trial_value, plus, minus = values[0], values[1::2], values[2::2]
        differences = (plus - minus) / (2.0 * self._batch_h)
        gradient = (N_GAINS / self._n_directions) * differences @ self._directions
        norm = float(np.linalg.norm(gradient))
        alpha_max = float(self.options["alpha_max"])
        if trial_value >= self._centre_value:
            if np.any(self._direction):  # a real step was taken and it did not lose: take longer ones
                self._alpha = min(alpha_max, self._alpha * 1.5)
            self._centre, self._centre_value = self._batch[0], trial_value
            if norm > 0:
                self._direction = gradient / norm
        else:
            self._alpha *= 0.5
        best_probe = 1 + int(np.argmax(values[1:]))
        if values[best_probe] > self._centre_value:
            self._centre, self._centre_value = self._batch[best_probe], float(values[best_probe])
            if norm > 0:
                self._direction = gradient / norm
        self._flat_iterations = self._flat_iterations + 1 if norm == 0 else 0
        self._iteration += 1
        if self._alpha < float(self.options["alpha_min"]) or self._flat_iterations >= 2:
            self._restart(self._rng.random(N_GAINS))
        else:
            self._new_batch()
