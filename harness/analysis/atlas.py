"""Reading an atlas (output/atlas_store.py): where the teeth separate, where the two sweep
directions differ, and the safe frequency range per combination. Pure functions on arrays.

    sep = separated(ds)                    # any mesh separates: bool over (..., direction, f)
    f_safe = safe_frequency(sep_any, freqs)   # highest f below which no direction separates
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from harness.analysis.curves import HYSTERESIS_TOL


def separated(sep: np.ndarray) -> np.ndarray:
    """True where any mesh separates: `sep` is (4, ...) of the sep1..4 time shares; a
    missing value (NaN: a task not computed) counts as not known, so False."""
    return np.nanmax(np.where(np.isnan(sep), -1.0, sep), axis=0) > 0.0


def safe_frequency(separates: np.ndarray, freqs: Sequence[float]) -> np.ndarray:
    """Per combination (all axes but the last), the highest grid frequency f such that no
    point at or below f separates: the start of the first separated point minus one grid
    step; the top of the grid if none separates; NaN if even the lowest point separates.
    `separates` is (..., f_mesh), already combined over directions."""
    freqs = np.asarray(freqs, dtype=float)
    first = np.argmax(separates, axis=-1)
    any_sep = separates.any(axis=-1)
    out = np.where(any_sep, freqs[np.maximum(first - 1, 0)], freqs[-1])
    return np.where(any_sep & (first == 0), np.nan, out)


def hysteresis(forward: np.ndarray, backward: np.ndarray, tol: float = HYSTERESIS_TOL
               ) -> np.ndarray:
    """True where the two directions differ: |x_fw - x_bw| > tol in x = delta / b_c (the rule
    of analysis/curves.py hysteresis_bands)."""
    return np.abs(np.asarray(forward) - np.asarray(backward)) > tol
