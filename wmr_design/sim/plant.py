"""Plant stepping: a discrete CasADi step ``step(x, u, p) -> x_next`` called from Python.

The simulator calls the robot's step once per millisecond, so the call cost
matters.  :class:`Plant` uses the model's compiled ctypes fast path
(:class:`wmr_design.models.compiled.FastStepper`) when a C compiler exists and the
CasADi Function otherwise.  With ``batch=n`` it steps n robots at once: one compiled
call per sample loops the single robot's step over the candidates
(:meth:`~wmr_design.models.compiled.FastStepper.lanes`: the same machine code per
candidate as the single robot's, so the same numbers, and one library for any n).  The
candidates share one parameter vector or each has its own (an (n_p, n) matrix, one
column per candidate: a Monte-Carlo chunk's drawn plants, :meth:`Plant.with_params`).
:func:`open_loop` steps a plant through an input sequence (used by the benchmark
against python-control).
"""

from __future__ import annotations

import copy
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from ..models.compiled import FastStepper

__all__ = ["Plant", "open_loop"]


class Plant:
    """A discrete-time plant ``x_next = step(x, u, p)`` with fixed parameters ``p``.

    Parameters
    ----------
    step : casadi.Function
        ``step(x, u, p) -> x_next`` (for the robot: ``robot_model(cfg).step``).
    params : array_like
        Parameter vector held for the whole run (the robot's payload, case B); with
        ``batch=n`` either one vector for every candidate or an (n_p, n) matrix, column i
        candidate i's (its own drawn plant).
    compiled : bool
        Use the compiled fast path (default); False calls the CasADi Function.
    batch : int, optional
        Step n robots at once: states of shape (n_x, n) (one column per candidate),
        inputs a sequence of n_u arrays of n.
    model : RobotModel, optional
        The model ``step`` belongs to; the closed loop takes its initial state and the
        states the encoders count from it (default: the ideal robot's).
    """

    def __init__(self, step: ca.Function, params: ArrayLike, compiled: bool = True,
                 batch: int | None = None, model: Any = None) -> None:
        self.model = model
        self.function = step
        self.batch = batch
        self._np = step.size1_in(2)
        if batch is not None:
            self._nx = step.size1_in(0)
        self.params = self._checked(params)
        self._fast = FastStepper(step) if compiled else None
        self.compiled = bool(self._fast is not None and self._fast.compiled)
        self._step = step
        if batch is not None:
            n = int(batch)
            self._xs = np.empty((n, self._nx))                # candidate-major
            self._us = np.empty((n, step.size1_in(1)))
            if self._fast is None:
                self._step = step.map(n)

    def _checked(self, params: ArrayLike) -> np.ndarray:
        """The flat parameter vector the step takes: p, or with a batch the n columns of an
        (n_p, n) matrix one after the other (one vector given: repeated n times)."""
        p = np.asarray(params, dtype=float)
        npar = self._np
        if self.batch is None:
            if p.size != npar:
                raise ValueError(f"params: expected {npar} values, got shape {p.shape}")
            return p.ravel()
        n = int(self.batch)
        if p.ndim == 2 and p.shape == (npar, n):
            return np.ascontiguousarray(p.T).ravel()
        if p.ndim <= 1 and p.size == npar:
            return np.tile(p.ravel(), n)
        raise ValueError(f"params: expected {npar} values or an ({npar}, {n}) matrix "
                         f"(one column per candidate), got shape {p.shape}")

    def with_params(self, params: ArrayLike) -> Plant:
        """This plant with other parameters: a copy that shares the (compiled) step.

        Parameters
        ----------
        params : array_like
            As for the constructor: one vector, or with ``batch=n`` an (n_p, n) matrix
            (column i candidate i's).

        Returns
        -------
        Plant
        """
        out = copy.copy(self)
        out.params = self._checked(params)
        if self.batch is not None:         # its own buffers
            out._xs, out._us = np.empty_like(self._xs), np.empty_like(self._us)
        return out

    def lane_params(self) -> np.ndarray:
        """The parameters as stepped: p (n_p,), or with a batch the (n_p, n) matrix."""
        if self.batch is None:
            return self.params.copy()
        return self.params.reshape(int(self.batch), self._np).T.copy()

    def initial_state(self, x: float, y: float, theta: float) -> np.ndarray:
        """The model's state at rest at pose (x, y, theta) (the ideal robot's without a
        model); with a batch an (n_x, n) matrix, the same column for every candidate."""
        x0 = (np.array([x, y, theta, 0.0, 0.0, 0.0, 0.0]) if self.model is None
              else np.asarray(self.model.initial_state(x, y, theta), dtype=float))
        if self.batch is None:
            return x0
        return np.repeat(x0[:, None], int(self.batch), axis=1)

    def __call__(self, x: Any, u: Any) -> np.ndarray:
        """One step from state ``x`` with input ``u`` held; returns the next state."""
        if self.batch is None:
            if self._fast is not None:
                return self._fast(x, u, self.params)
            return np.asarray(self._step(x, u, self.params), dtype=float).ravel()
        n = int(self.batch)
        xs, us = self._xs, self._us
        xs[:] = np.asarray(x).T
        for j, uj in enumerate(u):
            us[:, j] = uj
        if self._fast is not None:
            out = self._fast.lanes(n, xs, us, self.params).reshape(n, self._nx)
        else:
            out = np.asarray(self._step(xs.T, us.T, self.params.reshape(n, self._np).T),
                             dtype=float).T
        return np.ascontiguousarray(out.T)


def open_loop(plant: Plant, x0: ArrayLike, inputs: ArrayLike) -> np.ndarray:
    """States of ``plant`` driven by ``inputs`` from ``x0``.

    Parameters
    ----------
    plant : Plant
    x0 : array_like, shape (n_x,)
    inputs : array_like, shape (n_steps, n_u)
        Input of each step (held over the step).

    Returns
    -------
    ndarray, shape (n_steps + 1, n_x)
        ``x0`` followed by the state after each step.
    """
    u = np.asarray(inputs, dtype=float)
    x = np.asarray(x0, dtype=float).ravel()
    out = np.empty((u.shape[0] + 1, x.size))
    out[0] = x
    for k in range(u.shape[0]):
        x = plant(x, u[k])
        out[k + 1] = x
    return out
