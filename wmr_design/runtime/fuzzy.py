"""Fuzzy gain tuners of Tables 2-4 (eq 11-14, inference as spelled out in DESIGN.md).

Inputs
    Two inputs (e, de) already normalised to [-1, 1] (saturated here).  Five
    triangular sets NB, NS, ZE, PS, PB centred at -1, -0.5, 0, 0.5, 1 with
    half-width 0.5 (shoulders at the ends: NB is 1 at -1, PB is 1 at +1), so at
    any input at most two adjacent sets fire and their grades sum to 1.
Rules
    25 rules, one per cell of a 5 x 5 table: rows = first input NB..PB, columns =
    second input NB..PB, consequent S, M or B.  Rule strength = min of the two
    grades (Mamdani AND).
Output
    Zero-order Sugeno: the weighted average of the rules' consequent centres,
    eq 11, u = sum_r mu_r c_(r) / sum_r mu_r.  Grouping the rules by output set
    gives eq 13-14: delta_k = (sum of the strengths of the rules naming set k) /
    (sum of all strengths), u = delta_S c_S + delta_M c_M + delta_B c_B.
    The centres start at (0, 0.5, 1) and are adapted by least squares
    (:mod:`wmr_design.runtime.least_squares`); the fusion tuner of Table 4 keeps
    them fixed (M = 0.5).

At most four rules fire (the 2 x 2 block of cells around the input), so
:meth:`FuzzyGainTuner.evaluate` looks up those four cells in a precomputed
index table with plain floats: no numpy in the hot path.

Examples
--------
>>> tuner = FuzzyGainTuner(KP_RULES)
>>> tuner.evaluate(1.0, 1.0)        # (PB, PB) -> B
1.0
>>> tuner.evaluate(0.75, 1.0)       # half PS (-> M), half PB (-> B)
0.75
>>> tuner.strengths(0.75, 1.0).tolist()
[0.0, 0.5, 0.5]
"""

from __future__ import annotations

from typing import Any

import math

import numpy as np

from .ops import ARRAY, Ops
from .pd import ControllerError

__all__ = ["FuzzyGainTuner", "KP_RULES", "KD_RULES", "K_RULES", "INPUT_SETS", "OUTPUT_SETS",
           "input_memberships"]

#: Input linguistic values (Fig 11), in order, centred at -1, -0.5, 0, 0.5, 1.
INPUT_SETS: tuple[str, ...] = ("NB", "NS", "ZE", "PS", "PB")
#: Output linguistic values (Fig 12), in order.
OUTPUT_SETS: tuple[str, ...] = ("S", "M", "B")

#: Table 2, rule base for k_p: rows e_q NB..PB, columns Delta e_q NB..PB.
KP_RULES: tuple[tuple[str, ...], ...] = (
    ("B", "M", "S", "M", "B"),
    ("M", "M", "S", "M", "M"),
    ("S", "S", "S", "S", "S"),
    ("M", "M", "S", "M", "M"),
    ("B", "M", "S", "M", "B"),
)
#: Table 3, rule base for k_D: rows e_q NB..PB, columns Delta e_q NB..PB.
KD_RULES: tuple[tuple[str, ...], ...] = (
    ("M", "S", "S", "S", "M"),
    ("B", "M", "S", "M", "B"),
    ("B", "B", "M", "B", "B"),
    ("B", "M", "S", "M", "B"),
    ("M", "S", "S", "S", "M"),
)
#: Table 4, rule base for the fusion weight k: rows e_x NB..PB, columns e_y NB..PB.
K_RULES: tuple[tuple[str, ...], ...] = (
    ("B", "B", "M", "B", "B"),
    ("B", "M", "S", "M", "B"),
    ("M", "S", "S", "S", "M"),
    ("B", "M", "S", "M", "B"),
    ("B", "B", "M", "B", "B"),
)

_OUT_INDEX = {name: k for k, name in enumerate(OUTPUT_SETS)}


def input_memberships(x: float) -> np.ndarray:
    """Grades of NB, NS, ZE, PS, PB at the (saturated) normalised input ``x``.

    Examples
    --------
    >>> input_memberships(-0.6).round(6).tolist()
    [0.2, 0.8, 0.0, 0.0, 0.0]
    """
    x = min(1.0, max(-1.0, float(x)))
    centres = np.linspace(-1.0, 1.0, 5)
    return np.maximum(0.0, 1.0 - np.abs(x - centres) / 0.5)


def _cell(e: float, de: float) -> tuple[int, float, float, float, float]:
    """The 2 x 2 block of firing rules: (flat index of its top-left cell, four
    normalised strengths w00, w01, w10, w11 for cells (i, j), (i, j+1), (i+1, j),
    (i+1, j+1)).  Inputs saturated to [-1, 1]."""
    if e > 1.0:
        e = 1.0
    elif e < -1.0:
        e = -1.0
    if de > 1.0:
        de = 1.0
    elif de < -1.0:
        de = -1.0
    x = (e + 1.0) * 2.0
    i = int(x)
    if i > 3:
        i = 3
    a = x - i          # grade of set i+1; set i has 1 - a
    y = (de + 1.0) * 2.0
    j = int(y)
    if j > 3:
        j = 3
    b = y - j
    a0 = 1.0 - a
    b0 = 1.0 - b
    w00 = a0 if a0 < b0 else b0
    w01 = a0 if a0 < b else b
    w10 = a if a < b0 else b0
    w11 = a if a < b else b
    inv = 1.0 / (w00 + w01 + w10 + w11)   # >= 0.5 always: one cell has both grades >= 0.5
    return i * 5 + j, w00 * inv, w01 * inv, w10 * inv, w11 * inv


def cell_ops(e: Any, de: Any, xp: Ops) -> tuple[Any, Any, Any, Any, Any]:
    """:func:`_cell` in the arithmetic of ``xp`` (:mod:`~wmr_design.runtime.ops`): the flat
    index of the block's top-left cell (a float holding an integer) and the four
    normalised strengths, the same numbers bit for bit."""
    x = (xp.clip(e, -1.0, 1.0) + 1.0) * 2.0
    y = (xp.clip(de, -1.0, 1.0) + 1.0) * 2.0
    i = xp.minimum(xp.floor(x), 3.0)         # int(x) of _cell: x >= 0
    j = xp.minimum(xp.floor(y), 3.0)
    a = x - i
    b = y - j
    a0 = 1.0 - a
    b0 = 1.0 - b
    w00 = xp.minimum(a0, b0)
    w01 = xp.minimum(a0, b)
    w10 = xp.minimum(a, b0)
    w11 = xp.minimum(a, b)
    inv = 1.0 / (w00 + w01 + w10 + w11)
    return i * 5.0 + j, w00 * inv, w01 * inv, w10 * inv, w11 * inv


class FuzzyGainTuner:
    """Two-input zero-order Sugeno tuner with a 5 x 5 rule table (Tables 2-4, eq 11-14).

    Parameters
    ----------
    rules : 5 x 5 nested sequence of "S", "M", "B"
        Rows = first input NB..PB, columns = second input NB..PB
        (:data:`KP_RULES`, :data:`KD_RULES`, :data:`K_RULES`).
    centers : sequence of 3 floats
        Output centres (c_S, c_M, c_B), the beta of eq 15.

    Attributes
    ----------
    centers : list of float
        The current centres; the least-squares adaptation writes them in place.

    Raises
    ------
    ControllerError
        If the table is not 5 x 5 of "S"/"M"/"B" or the centres are not 3 finite numbers.
    """

    __slots__ = ("rules", "centers", "_idx", "_idx_array", "_consequents", "_cells_key",
                 "_cells")

    def __init__(self, rules: Any, centers: Any = (0.0, 0.5, 1.0)) -> None:
        rows = [tuple(r) for r in rules]
        if len(rows) != 5 or any(len(r) != 5 for r in rows):
            raise ControllerError("rules: expected a 5 x 5 table (rows = first input NB..PB, "
                                  "columns = second input NB..PB)")
        for r, row in enumerate(rows):
            for c, cell in enumerate(row):
                if cell not in _OUT_INDEX:
                    raise ControllerError(f"rules[{r}][{c}]: expected 'S', 'M' or 'B', "
                                          f"got {cell!r}")
        centers = [float(c) for c in centers]
        if len(centers) != 3 or not all(math.isfinite(c) for c in centers):
            raise ControllerError(f"centers: expected 3 finite numbers (S, M, B), got {centers!r}")
        self.rules = tuple(rows)
        self.centers = centers
        self._idx = tuple(_OUT_INDEX[cell] for row in rows for cell in row)
        self._idx_array = np.array(self._idx, dtype=np.intp)
        # the consequent (0, 1, 2 = S, M, B) of cells base, base + 1, base + 5, base + 6
        idx = np.array(self._idx, dtype=float)
        self._consequents = tuple(idx[offset:] for offset in (0, 1, 5, 6))
        self._cells_key: tuple[float, ...] | None = None
        self._cells = np.empty(0)

    def evaluate(self, e: float, de: float) -> float:
        """Tuner output u (eq 11/14) for normalised inputs (saturated to [-1, 1])."""
        base, w00, w01, w10, w11 = _cell(e, de)
        idx = self._idx
        c: list[float] = self.centers
        return (w00 * c[idx[base]] + w01 * c[idx[base + 1]]
                + w10 * c[idx[base + 5]] + w11 * c[idx[base + 6]])

    def _deltas(self, base: int, w00: float, w01: float, w10: float, w11: float) -> list[Any]:
        """delta of eq 13 (per output set) from a firing block of :func:`_cell`."""
        idx = self._idx
        d = [0.0, 0.0, 0.0]
        d[idx[base]] += w00
        d[idx[base + 1]] += w01
        d[idx[base + 5]] += w10
        d[idx[base + 6]] += w11
        return d

    def strengths(self, e: float, de: float) -> np.ndarray:
        """Normalised firing strength per output set, delta of eq 13, shape (3,), sums to 1."""
        return np.array(self._deltas(*_cell(e, de)))

    def evaluate_array(self, e: Any, de: Any) -> Any:
        """Vectorised :meth:`evaluate` over arrays of inputs (broadcast): surfaces, and the
        fusion weight of a batch of candidates (the same numbers as :meth:`evaluate`)."""
        return self.evaluate_ops(np.asarray(e, dtype=float), np.asarray(de, dtype=float), ARRAY)

    def evaluate_ops(self, e: Any, de: Any, xp: Ops) -> Any:
        """:meth:`evaluate` in the arithmetic of ``xp`` (:mod:`~wmr_design.runtime.ops`)."""
        base, w00, w01, w10, w11 = cell_ops(e, de, xp)
        c = self._cell_centers()                # normalised strengths first, as evaluate():
        take = xp.take                          # both agree bit for bit
        return (w00 * take(c, base) + w01 * take(c[1:], base) + w10 * take(c[5:], base)
                + w11 * take(c[6:], base))

    def deltas_ops(self, base: Any, w00: Any, w01: Any, w10: Any, w11: Any,
                   xp: Ops) -> list[Any]:
        """:meth:`_deltas` in the arithmetic of ``xp``, from a block of :func:`cell_ops`:
        each set's delta sums the strengths of the four cells whose consequent it is (a
        cell of another set adds an exact 0, so both agree bit for bit)."""
        take = xp.take
        s00, s01, s10, s11 = (take(table, base) for table in self._consequents)
        return [w00 * (s00 == s) + w01 * (s01 == s) + w10 * (s10 == s) + w11 * (s11 == s)
                for s in (0.0, 1.0, 2.0)]

    def _cell_centers(self) -> np.ndarray:
        """The centre of each cell's consequent (25,), rebuilt when the centres changed."""
        key = tuple(self.centers)
        if key != self._cells_key:
            self._cells_key = key
            self._cells = np.asarray(key)[self._idx_array]
        return self._cells

    def to_dict(self) -> dict[str, Any]:
        """Rule table and centres as a plain dict."""
        return {"rules": [list(r) for r in self.rules], "centers": list(self.centers)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FuzzyGainTuner:
        """Inverse of :meth:`to_dict`."""
        return cls(data["rules"], data.get("centers", (0.0, 0.5, 1.0)))
