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


# The impact regimes of a gear mesh (Kahraman & Singh, J. Sound Vib. 142, 1990): the teeth stay
# in contact, leave the drive flank and strike it again, or also strike the back flank.
NO_IMPACT, SINGLE_SIDED, DOUBLE_SIDED = 0, 1, 2
REGIME_NAMES = ("no impact", "single-sided impacts", "double-sided impacts")


def impact_regime(sep: np.ndarray, back: np.ndarray) -> np.ndarray:
    """The worst regime over the meshes: `sep`, `back` are (4, ...) of the sep1..4 and
    back1..4 time shares; DOUBLE_SIDED where a mesh touches its back flank, SINGLE_SIDED where
    one separates without, NO_IMPACT else; a point not computed (NaN) is NaN."""
    known = ~np.isnan(sep).any(axis=0)
    regime = np.where(separated(back), DOUBLE_SIDED,
                      np.where(separated(sep), SINGLE_SIDED, NO_IMPACT)).astype(float)
    return np.where(known, regime, np.nan)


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
