"""Least-squares adaptation of the fuzzy output centres (eq 15-20).

The tuner output is linear in its centres, eq 15: u = phi(n) beta with
phi(n) = delta(n)^T the normalised firing strengths per output set (eq 13) and
beta = (c_S, c_M, c_B).  Given target outputs u*(n), eq 16-19 define the squared
error and eq 20 its minimiser, the batch estimate

.. math::  \\hat\\beta_{LS} = (\\Phi^T \\Phi)^{-1} \\Phi^T U^*,

(:func:`batch_least_squares`).  On line the same estimate is computed
recursively, with a forgetting factor lambda so that the centres can follow a
changing plant (:class:`RecursiveLeastSquares`): it minimises
sum_k lambda^(n-k) (u*(k) - phi(k) beta)^2 (plus the prior term
lambda^n (beta - beta_0)^T P_0^-1 (beta - beta_0)).  With lambda = 1 and the
prior dropped (initialised from a batch fit) it equals eq 20 on the same samples.

Target output: a reference model of the error decay
-----------------------------------------------------
Each PD loop should make its error decay like the reference model
de_m/dt = -e / tau (tau = ``reference_time_constant``).  Locally the loop obeys
de/dt ~ -g (K_p e + K_D de/dt) with an unknown plant gain g > 0, i.e.
de/dt = -g K_p e / (1 + g K_D), and each gain is affine in its tuner output,
K = K_table (a + (b - a) u) (``FuzzySettings.gain_low``/``gain_high``).  With the
model-matching error eps = de/dt - de_m/dt and J = eps^2 / 2,

.. math::

    \\frac{\\partial J}{\\partial u_p} = -\\epsilon \\, e \\,
        \\frac{g K_{p,table}(b-a)}{1 + g K_D}, \\qquad
    \\frac{\\partial J}{\\partial u_D} = +\\epsilon \\, e \\,
        \\frac{g^2 K_p K_{D,table}(b-a)}{(1 + g K_D)^2},

whose unknown factors are positive.  One gradient (MIT-rule) step, with those
factors absorbed into the adaptation gain alpha and both signals normalised by
the tuner's scales, gives the target

.. math::

    u^*(n) = \\mathrm{clip}\\big(u(n) + \\sigma \\alpha\\, \\hat\\epsilon(n) \\hat e(n),
                             c_{low}, c_{high}\\big), \\quad
    \\hat e = \\mathrm{sat}(e / e_s), \\quad
    \\hat\\epsilon = \\mathrm{sat}\\big((\\dot e + e / \\tau) / \\dot e_s\\big),

with sigma = +1 for the k_p tuner and -1 for the k_D tuner
(:func:`reference_target`).  An error that decays more slowly than the model
(eps e > 0) raises k_p and lowers k_D; one that decays faster does the opposite;
on the model the target is the current output.

Centres ordered and bounded
---------------------------
The recursion keeps the unconstrained estimate (so the batch identity holds);
the tuner uses its projection (:func:`project_centers`): clip to
[center_low, center_high], then S <= M <= B by a running maximum.  The
covariance is bounded: when lambda < 1 and a direction is not excited (a set
that does not fire), its variance grows like lambda^-n, so every variance is
capped at the largest initial one by the diagonal congruence D P D,
D = diag(min(1, sqrt(cap / P_ii))), which keeps P positive definite and leaves
the excited directions alone (never active when lambda = 1: P only shrinks).
"""

from __future__ import annotations

from typing import Any

import math

import numpy as np

from .ops import SCALAR, Ops
from .pd import ControllerError

__all__ = ["LeastSquaresError", "batch_least_squares", "RecursiveLeastSquares",
           "project_centers", "reference_target", "CenterAdapter"]


class LeastSquaresError(ValueError):
    """The least-squares problem is ill-posed (too few or non-exciting samples, bad parameter)."""


def batch_least_squares(phi: Any, target: Any, *, forgetting: float = 1.0,
                        prior: Any = None) -> np.ndarray:
    """Batch least-squares estimate of eq 20, optionally weighted and with a prior.

    Parameters
    ----------
    phi : array_like, shape (N, p)
        Regressors phi(k) (rows), e.g. the deltas of eq 13.
    target : array_like, shape (N,)
        Targets u*(k).
    forgetting : float
        lambda in (0, 1]: sample k is weighted lambda^(N-1-k).
    prior : tuple (beta0, P0), optional
        Adds lambda^N (beta - beta0)^T P0^-1 (beta - beta0) to the cost: the
        problem :class:`RecursiveLeastSquares` solves when started at
        (beta0, P0).  ``P0`` is a scalar (times identity) or a (p, p) matrix.

    Returns
    -------
    numpy.ndarray, shape (p,)
        (Phi^T W Phi + lambda^N P0^-1)^-1 (Phi^T W U* + lambda^N P0^-1 beta0); eq 20
        when lambda = 1 and no prior.

    Raises
    ------
    LeastSquaresError
        On mismatched shapes or a singular normal matrix (the samples do not
        excite every parameter).
    """
    phi = np.atleast_2d(np.asarray(phi, dtype=float))
    target = np.asarray(target, dtype=float).ravel()
    n, p = phi.shape
    if target.size != n:
        raise LeastSquaresError(f"target: has {target.size} samples, phi has {n} rows")
    if not 0.0 < forgetting <= 1.0:
        raise LeastSquaresError(f"forgetting: expected a number in (0, 1], got {forgetting!r}")
    w = forgetting ** np.arange(n - 1, -1, -1, dtype=float)
    a = phi.T @ (w[:, None] * phi)
    b = phi.T @ (w * target)
    if prior is not None:
        beta0, p0 = prior
        p0 = np.asarray(p0, dtype=float)
        p0_inv = np.linalg.inv(p0) if p0.ndim == 2 else np.eye(p) / float(p0)
        scale = forgetting ** n
        a = a + scale * p0_inv
        b = b + scale * p0_inv @ np.asarray(beta0, dtype=float)
    if np.linalg.matrix_rank(a) < p:
        raise LeastSquaresError(f"the normal matrix Phi^T Phi is singular: the {n} samples "
                                f"do not excite all {p} parameters; add samples or a prior")
    return np.linalg.solve(a, b)


class RecursiveLeastSquares:
    """Recursive least squares with forgetting for three parameters (one per output set).

    The recursion, for regressor phi and target y,

    .. math::

        g = P \\varphi, \\quad k = g / (\\lambda + \\varphi^T g), \\quad
        \\theta \\leftarrow \\theta + k (y - \\varphi^T \\theta), \\quad
        P \\leftarrow (P - k g^T) / \\lambda,

    in plain floats (P symmetric, six numbers; no allocation per update).

    Parameters
    ----------
    theta0 : sequence of 3 floats
        Initial estimate beta_0 (the initial centres).
    forgetting : float
        lambda in (0, 1].
    covariance : float or (3, 3) array_like
        P_0 (a scalar means P_0 = covariance * identity).
    max_variance : float, optional
        Cap on each diagonal element of P (default: the largest of P_0's); see
        the module docstring.
    """

    __slots__ = ("theta", "forgetting", "max_variance", "_theta0", "_p0", "_p")

    def __init__(self, theta0: Any, forgetting: float = 1.0, covariance: Any = 100.0,
                 max_variance: float | None = None) -> None:
        theta0 = [float(t) for t in theta0]
        if len(theta0) != 3:
            raise LeastSquaresError(f"theta0: expected 3 numbers, got {len(theta0)}")
        if not 0.0 < forgetting <= 1.0:
            raise LeastSquaresError(f"forgetting: expected a number in (0, 1], got {forgetting!r}")
        p0 = np.asarray(covariance, dtype=float)
        p0 = p0 * np.eye(3) if p0.ndim == 0 else p0
        if p0.shape != (3, 3) or not np.allclose(p0, p0.T) or np.any(np.linalg.eigvalsh(p0) <= 0):
            raise LeastSquaresError("covariance: expected a number > 0 or a symmetric positive "
                                    "definite 3 x 3 matrix")
        self._theta0 = theta0
        upper = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
        self._p0 = tuple(float(p0[r, c]) for r, c in upper)
        self.forgetting = float(forgetting)
        self.max_variance = (float(np.max(np.diag(p0))) if max_variance is None
                             else float(max_variance))
        self.reset()

    @classmethod
    def from_batch(cls, phi: Any, target: Any, forgetting: float = 1.0) -> RecursiveLeastSquares:
        """Start exactly at the batch solution of eq 20 on initial samples (no prior).

        Then every later update keeps the estimate equal to eq 20 on all samples
        so far (lambda = 1) or to its exponentially weighted form.
        """
        phi = np.atleast_2d(np.asarray(phi, dtype=float))
        w = forgetting ** np.arange(phi.shape[0] - 1, -1, -1, dtype=float)
        info = phi.T @ (w[:, None] * phi)
        if np.linalg.matrix_rank(info) < 3:
            raise LeastSquaresError("from_batch: the initial samples do not excite all 3 "
                                    "parameters")
        theta = batch_least_squares(phi, target, forgetting=forgetting)
        p = np.linalg.inv(info)
        return cls(theta, forgetting, (p + p.T) / 2.0, max_variance=math.inf)

    def reset(self) -> None:
        """Back to theta0 and P0."""
        self.theta = list(self._theta0)
        self._p = list(self._p0)

    @property
    def covariance(self) -> np.ndarray:
        """P as a (3, 3) array (a copy)."""
        p00, p01, p02, p11, p12, p22 = self._p
        return np.array([[p00, p01, p02], [p01, p11, p12], [p02, p12, p22]])

    def update(self, phi: Any, y: float) -> float:
        """One recursion with regressor ``phi`` (3 numbers) and target ``y``.

        Returns
        -------
        float
            The a-priori error y - phi^T theta.
        """
        return self._update3(float(phi[0]), float(phi[1]), float(phi[2]), float(y))

    def _update3(self, d0: float, d1: float, d2: float, y: float, xp: Ops = SCALAR) -> float:
        """:meth:`update` on the three regressor entries, in the arithmetic of ``xp``
        (:mod:`~wmr_design.runtime.ops`; floats by default)."""
        p = self._p
        p00, p01, p02, p11, p12, p22 = p
        th: list[float] = self.theta
        lam = self.forgetting
        g0 = p00 * d0 + p01 * d1 + p02 * d2
        g1 = p01 * d0 + p11 * d1 + p12 * d2
        g2 = p02 * d0 + p12 * d1 + p22 * d2
        inv = 1.0 / (lam + d0 * g0 + d1 * g1 + d2 * g2)
        err = y - (th[0] * d0 + th[1] * d1 + th[2] * d2)
        s = err * inv
        th[0] += g0 * s
        th[1] += g1 * s
        th[2] += g2 * s
        if lam != 1.0:
            il = 1.0 / lam
            p00 = (p00 - g0 * g0 * inv) * il
            p01 = (p01 - g0 * g1 * inv) * il
            p02 = (p02 - g0 * g2 * inv) * il
            p11 = (p11 - g1 * g1 * inv) * il
            p12 = (p12 - g1 * g2 * inv) * il
            p22 = (p22 - g2 * g2 * inv) * il
            cap = self.max_variance
            over0, over1, over2 = p00 > cap, p11 > cap, p22 > cap
            if xp.any(over0 | over1 | over2):
                # congruence D P D with D = diag(min(1, sqrt(cap / p_ii))): P stays
                # positive definite, every variance <= cap, excited directions untouched
                # (a factor of exactly 1 leaves an entry bit for bit)
                where, sqrt = xp.where, xp.sqrt
                s0 = where(over0, sqrt(cap / p00), 1.0)
                s1 = where(over1, sqrt(cap / p11), 1.0)
                s2 = where(over2, sqrt(cap / p22), 1.0)
                p00 *= s0 * s0
                p01 *= s0 * s1
                p02 *= s0 * s2
                p11 *= s1 * s1
                p12 *= s1 * s2
                p22 *= s2 * s2
        else:
            p00 -= g0 * g0 * inv
            p01 -= g0 * g1 * inv
            p02 -= g0 * g2 * inv
            p11 -= g1 * g1 * inv
            p12 -= g1 * g2 * inv
            p22 -= g2 * g2 * inv
        p[0] = p00
        p[1] = p01
        p[2] = p02
        p[3] = p11
        p[4] = p12
        p[5] = p22
        return err


def project_centers(theta: Any, low: float, high: float, out: list[Any] | None = None) -> list[Any]:
    """Centres from an estimate: clipped to [low, high], then ordered S <= M <= B.

    Examples
    --------
    >>> project_centers([0.3, 0.1, 1.4], 0.0, 1.0)
    [0.3, 0.3, 1.0]
    """
    out = [0.0, 0.0, 0.0] if out is None else out
    prev = low
    for k in range(3):
        c = theta[k]
        c = high if c > high else c
        c = prev if c < prev else c
        out[k] = c
        prev = c
    return out


def reference_target(u: float, e_norm: float, mismatch: float, *, gain: float, sign: float,
                     low: float = 0.0, high: float = 1.0) -> float:
    """Target output u* of the reference model of the error decay (module docstring).

    Parameters
    ----------
    u : float
        Current tuner output u(n).
    e_norm : float
        sat(e / e_s), the normalised error.
    mismatch : float
        sat((de/dt + e / tau) / de_s), the normalised model-matching error.
    gain : float
        alpha (``LeastSquaresSettings.adaptation_gain``).
    sign : float
        +1 for a k_p tuner, -1 for a k_D tuner.
    low, high : float
        Output range.

    Examples
    --------
    >>> reference_target(0.5, 1.0, 0.5, gain=0.2, sign=1.0)   # decays too slowly: raise k_p
    0.6
    """
    t = u + sign * gain * mismatch * e_norm
    return high if t > high else (low if t < low else t)


class CenterAdapter:
    """Adapts the centres of one :class:`~wmr_design.runtime.fuzzy.FuzzyGainTuner` by RLS.

    Parameters
    ----------
    tuner : FuzzyGainTuner
        Its ``centers`` list is rewritten in place after each update.
    settings : wmr_design.config.LeastSquaresSettings
        lambda, P_0, alpha and the centre bounds.
    sign : float
        +1 for a k_p tuner, -1 for a k_D tuner (see :func:`reference_target`).
    """

    __slots__ = ("tuner", "rls", "sign", "gain", "low", "high")

    def __init__(self, tuner: Any, settings: Any, sign: float) -> None:
        if sign not in (1.0, -1.0):
            raise ControllerError(f"sign: expected +1 (k_p) or -1 (k_D), got {sign!r}")
        if not settings.center_low < settings.center_high:
            raise ControllerError(f"center_low ({settings.center_low}) must be below "
                                  f"center_high ({settings.center_high})")
        self.tuner = tuner
        self.sign = float(sign)
        self.gain = settings.adaptation_gain
        self.low = settings.center_low
        self.high = settings.center_high
        self.rls = RecursiveLeastSquares(tuner.centers, settings.forgetting_factor,
                                         settings.initial_covariance)
        project_centers(self.rls.theta, self.low, self.high, tuner.centers)

    def reset(self) -> None:
        """Back to the initial centres and covariance."""
        self.rls.reset()
        project_centers(self.rls.theta, self.low, self.high, self.tuner.centers)

    def update(self, d0: float, d1: float, d2: float, u: float, e_norm: float,
               mismatch: float, xp: Ops = SCALAR) -> None:
        """One adaptation step with deltas (d0, d1, d2) and the current output ``u``, in
        the arithmetic of ``xp`` (:mod:`~wmr_design.runtime.ops`; floats by default).

        The target is :func:`reference_target` and the centres
        :func:`project_centers` of the new estimate, both inlined here (hot path).
        """
        lo = self.low
        hi = self.high
        clip = xp.clip
        t = clip(u + self.sign * self.gain * mismatch * e_norm, lo, hi)
        rls = self.rls
        rls._update3(d0, d1, d2, t, xp)
        th = rls.theta                       # project_centers, inlined (hot path)
        c = self.tuner.centers
        a = clip(th[0], lo, hi)
        b = clip(th[1], a, hi)               # a <= hi: as min(max(b, a), hi)
        d = clip(th[2], b, hi)
        c[0] = a
        c[1] = b
        c[2] = d
