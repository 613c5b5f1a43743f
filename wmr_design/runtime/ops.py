"""The arithmetic the runtime classes are written in: one namespace for floats, one for arrays.

The classes that both the robot PC and the batched (swarm) simulation run (PD, PI,
the LLC, the fixed-gain HLCs, fusion, pose estimation, the MCU's speed estimate)
write their equations once, against an ``xp`` namespace held by the instance:

- :data:`SCALAR`: ``math`` and plain conditionals on Python floats (the robot PC's
  and the scalar simulation's fast path: no numpy in the step);
- :data:`ARRAY`: the same operations elementwise on numpy arrays, one element per
  candidate (the batched simulation of a PSO swarm).

Both give the same numbers to the last bit for the same inputs (``math.cos`` and
``numpy.cos`` agree on float64, ``round`` and ``numpy.rint`` both round half to
even, and so on); ``tests/sim_batch_test.py`` checks whole runs.  A decision that
depends on the data (a saturation, the anti-windup of eq 24, an angle wrap) is one
of the operations here, so the equations themselves never branch on a value.

Examples
--------
>>> import numpy as np
>>> SCALAR.clip(3.5, -3.0, 3.0), ARRAY.clip(np.array([3.5, -1.0]), -3.0, 3.0).tolist()
(3.0, [3.0, -1.0])
>>> SCALAR.wrap(4.0) == float(ARRAY.wrap(np.array([4.0]))[0])
True
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["Ops", "SCALAR", "ARRAY", "ops_for"]

_PI = math.pi
_TWO_PI = 2.0 * math.pi
_Fn = Callable[..., Any]


def _s_where(cond: Any, a: Any, b: Any) -> Any:
    return a if cond else b


def _s_clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


def _s_wrap(a: float) -> float:
    a = math.fmod(a + _PI, _TWO_PI)
    if a <= 0.0:
        a += _TWO_PI
    return a - _PI


def _s_wrap_fast(a: float) -> float:
    if -_PI < a <= _PI:
        return a
    return _s_wrap(a)


def _a_wrap(a: np.ndarray) -> Any:
    w = np.fmod(a + _PI, _TWO_PI)
    return np.where(w <= 0.0, w + _TWO_PI, w) - _PI


def _a_wrap_fast(a: np.ndarray) -> Any:
    inside = (a > -_PI) & (a <= _PI)
    return a if inside.all() else np.where(inside, a, _a_wrap(a))


def _a_asfloat(x: Any) -> Any:
    return x if type(x) is np.ndarray and x.dtype == np.float64 else np.asarray(x, dtype=float)


def _a_any(a: Any) -> bool:
    return bool(a.any()) if type(a) is np.ndarray else bool(a)


def _a_clip(x: np.ndarray, lo: float, hi: float) -> Any:
    return np.minimum(np.maximum(x, lo), hi)


class Ops:
    """A namespace of elementary operations (see the module docstring).

    Attributes
    ----------
    name : str
        ``"scalar"`` or ``"array"``.
    cos, sin, atan2, floor, sqrt : callable
    where : callable
        ``where(cond, a, b)``: a where cond holds, else b (both already computed).
    clip : callable
        ``clip(x, lo, hi)``, bounds included.
    maximum, minimum : callable
        Of two values.
    wrap : callable
        Angle to (-pi, pi] by the fmod form, always applied.
    wrap_fast : callable
        Angle to (-pi, pi], the identity inside it (``tracking.wrap_angle``).
    rint : callable
        Round half to even (an int for floats, as the MCU's PWM register takes it).
    asfloat : callable
        A plain float (scalar) or a float array (array).
    any : callable
        True if any element is true.
    take : callable
        ``take(table, index)``: the entry of a 1-D numpy table at an integer-valued index.
    """

    __slots__ = ("name", "cos", "sin", "atan2", "floor", "sqrt", "where", "clip", "maximum",
                 "minimum", "wrap", "wrap_fast", "rint", "asfloat", "any", "take")

    def __init__(self, name: str, *, cos: _Fn, sin: _Fn, atan2: _Fn, floor: _Fn, sqrt: _Fn,
                 where: _Fn, clip: _Fn, maximum: _Fn, minimum: _Fn, wrap: _Fn, wrap_fast: _Fn,
                 rint: _Fn, asfloat: _Fn, any: _Fn, take: _Fn) -> None:
        self.name = name
        self.cos, self.sin, self.atan2, self.floor, self.sqrt = cos, sin, atan2, floor, sqrt
        self.where, self.clip, self.maximum, self.minimum = where, clip, maximum, minimum
        self.wrap, self.wrap_fast, self.rint, self.asfloat, self.any = (wrap, wrap_fast, rint,
                                                                        asfloat, any)
        self.take = take

    def __repr__(self) -> str:
        return f"<ops {self.name}>"


SCALAR = Ops("scalar", cos=math.cos, sin=math.sin, atan2=math.atan2, floor=math.floor,
             sqrt=math.sqrt, where=_s_where, clip=_s_clip, maximum=max, minimum=min, wrap=_s_wrap,
             wrap_fast=_s_wrap_fast, rint=round, asfloat=float, any=bool,
             take=lambda table, i: table[int(i)])
ARRAY = Ops("array", cos=np.cos, sin=np.sin, atan2=np.arctan2, floor=np.floor, sqrt=np.sqrt,
            where=np.where, clip=_a_clip, maximum=np.maximum, minimum=np.minimum, wrap=_a_wrap,
            wrap_fast=_a_wrap_fast, rint=np.rint, asfloat=_a_asfloat, any=_a_any,
            take=lambda table, i: table[i.astype(np.intp)])


def ops_for(batch: int | None) -> Ops:
    """:data:`SCALAR` for ``batch=None``, else :data:`ARRAY`."""
    return SCALAR if batch is None else ARRAY
