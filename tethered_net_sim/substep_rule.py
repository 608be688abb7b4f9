"""How many XPBD substeps the next step takes.

One projection of the tether is stable only up to T*(n) = n^2 m l / (3 dt^2) at n substeps
(docs/model.md: stability limit), and the tension of a capture sits far under the limit of one
substep most of the time and far over it at the snaps. A fixed count pays for the snaps on
every step; the tension rule pays for them only while the tension needs it.
"""
from __future__ import annotations

import math


class SubstepRule:
    """Substeps per step: fixed, or the fewest that keep the tension within a fraction of
    the stability limit, up to ``max_substeps``.

    The decision is made from the last step's peak tether tension (step-averaged, over every
    group of every tether), so it lags the tension by one step: a snap's first step runs at
    the count of the step before. The fraction is the margin for that lag and for tension
    that varies within a step.
    """

    def __init__(self, max_substeps: int, *, adaptive: bool = False,
                 limit_one_substep_n: float = math.inf, tension_fraction: float = 0.5):
        if max_substeps < 1:
            raise ValueError(f"max_substeps must be >= 1, got {max_substeps!r}")
        if not 0.0 < tension_fraction <= 1.0:
            raise ValueError(f"tension_fraction must be in (0, 1], got {tension_fraction!r}")
        if not limit_one_substep_n > 0.0:
            raise ValueError(f"limit_one_substep_n must be > 0, got {limit_one_substep_n!r}")
        self.max_substeps = int(max_substeps)
        self.adaptive = bool(adaptive) and self.max_substeps > 1
        self.limit_one_substep_n = float(limit_one_substep_n)
        self.tension_fraction = float(tension_fraction)
        # tensions up to thresholds[n - 1] take n substeps (the last one: any tension)
        self._thresholds_n = [self.tension_fraction * self.limit_one_substep_n * n * n
                              for n in range(1, self.max_substeps)]

    def substeps_for(self, peak_tension_n: float) -> int:
        """Substeps for a step that follows one whose peak tether tension was this."""
        if not self.adaptive:
            return self.max_substeps
        for n, threshold_n in enumerate(self._thresholds_n, start=1):
            if peak_tension_n <= threshold_n:
                return n
        return self.max_substeps
