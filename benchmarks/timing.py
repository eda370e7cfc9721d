"""Statistics of measured durations, shared by the run metrics and the benchmarks."""

from __future__ import annotations

import numpy as np


def timing_stats(values: np.ndarray | list[float]) -> dict[str, float]:
    """Median, p99 and max [ms] of durations [s] (empty for no values)."""
    a = np.asarray(values, dtype=float)
    if a.size == 0:
        return {}
    return {"median_ms": float(np.median(a) * 1e3), "p99_ms": float(np.percentile(a, 99) * 1e3),
            "max_ms": float(a.max() * 1e3)}
