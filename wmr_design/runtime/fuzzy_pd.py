"""One PD loop (eq 6) whose gains come from fuzzy tuners with LS-adapted centres.

The AFT-PD loop of Fig 10.  Each sample n:

1. de = (e(n) - e(n-1)) / T_s (as eq 6; e(-1) = e(0) on the first sample);
2. the inputs are normalised, sat(e / e_s) and sat(de / de_s), and fire the
   Table 2 (k_p) and Table 3 (k_D) tuners (eq 11-14), giving u_p, u_D in [0, 1];
3. the gains are K = K_table (a + (b - a) u), a, b = ``FuzzySettings.gain_low``,
   ``gain_high``, so the initial M centre (u = 0.5) gives the Table 1 value when
   a + b = 2;
4. u(n) = K_p e(n) + K_D de (eq 6);
5. the centres of both tuners are adapted by recursive least squares towards the
   reference-model targets of :mod:`~wmr_design.runtime.least_squares` (they act
   from the next sample on).
"""

from __future__ import annotations

from typing import Any

from .fuzzy import KD_RULES, KP_RULES, FuzzyGainTuner, _cell, cell_ops
from .least_squares import CenterAdapter
from .ops import SCALAR
from .pd import PD, ControllerError

__all__ = ["FuzzyTunedPD"]


class FuzzyTunedPD:
    """A PD loop with fuzzy-tuned gains and least-squares-adapted output centres.

    Parameters
    ----------
    kp_table, kd_table : float
        Table 1 gains that the tuner outputs scale.
    dt : float
        T_s [s].
    error_scale, rate_scale : float
        e_s and de_s: |e| and |de/dt| that map to +-1 at the tuner inputs.
    gain_low, gain_high : float
        a, b of the gain map (multiples of the table gain at u = 0 and u = 1).
    least_squares : wmr_design.config.LeastSquaresSettings or None
        Adaptation settings; None keeps the centres fixed.
    angular : bool
        The error is an angle (wrapped difference in the derivative).
    centers_p, centers_d : sequence of 3 floats
        Initial centres of the k_p and k_D tuners.

    Attributes
    ----------
    kp, kd : float
        Gains used at the last sample.
    u_p, u_d : float
        Tuner outputs at the last sample.
    tuner_p, tuner_d : FuzzyGainTuner
    adapter_p, adapter_d : CenterAdapter or None
    """

    __slots__ = ("pd", "kp_table", "kd_table", "error_scale", "rate_scale", "gain_low",
                 "gain_high", "least_squares", "tuner_p", "tuner_d", "adapter_p", "adapter_d",
                 "kp", "kd", "u_p", "u_d", "_inv_es", "_inv_rs", "_inv_tau", "_alpha",
                 "_centers0", "ops")

    def __init__(self, kp_table: float, kd_table: float, dt: float, *, error_scale: float,
                 rate_scale: float, gain_low: float = 0.5, gain_high: float = 1.5,
                 least_squares: Any = None, angular: bool = False,
                 centers_p: Any = (0.0, 0.5, 1.0), centers_d: Any = (0.0, 0.5, 1.0)) -> None:
        if not (error_scale > 0.0 and rate_scale > 0.0):
            raise ControllerError(f"error_scale and rate_scale: expected numbers > 0, got "
                                  f"{error_scale!r} and {rate_scale!r}")
        if not 0.0 <= gain_low <= gain_high:
            raise ControllerError(f"gain_low, gain_high: expected 0 <= gain_low <= gain_high, "
                                  f"got {gain_low!r}, {gain_high!r}")
        self.pd = PD(kp_table, kd_table, dt, angular=angular)
        self.ops = SCALAR
        self.kp_table = self.pd.kp
        self.kd_table = self.pd.kd
        self.error_scale = float(error_scale)
        self.rate_scale = float(rate_scale)
        self.gain_low = float(gain_low)
        self.gain_high = float(gain_high)
        self._inv_es = 1.0 / self.error_scale
        self._inv_rs = 1.0 / self.rate_scale
        self._centers0 = (tuple(float(c) for c in centers_p), tuple(float(c) for c in centers_d))
        self.tuner_p = FuzzyGainTuner(KP_RULES, centers_p)
        self.tuner_d = FuzzyGainTuner(KD_RULES, centers_d)
        self.least_squares = least_squares
        if least_squares is None:
            self.adapter_p = self.adapter_d = None
            self._inv_tau = self._alpha = 0.0
        else:
            self.adapter_p = CenterAdapter(self.tuner_p, least_squares, +1.0)
            self.adapter_d = CenterAdapter(self.tuner_d, least_squares, -1.0)
            self._inv_tau = 1.0 / least_squares.reference_time_constant
            self._alpha = least_squares.adaptation_gain
        self.reset()

    def reset(self) -> None:
        """Forget the past error and return to the initial centres."""
        self.pd.reset()
        self.tuner_p.centers[:] = self._centers0[0]
        self.tuner_d.centers[:] = self._centers0[1]
        if self.adapter_p is not None and self.adapter_d is not None:
            self.adapter_p.reset()
            self.adapter_d.reset()
        self.u_p = self.u_d = 0.5
        self.kp = self.kp_table * (self.gain_low + (self.gain_high - self.gain_low) * 0.5)
        self.kd = self.kd_table * (self.gain_low + (self.gain_high - self.gain_low) * 0.5)

    def step(self, e: float) -> float:
        """One sample: tune the gains, return u(n) of eq 6, adapt the centres.

        In the arithmetic of :attr:`ops` (:mod:`~wmr_design.runtime.ops`): the robot PC's
        floats take the integer cell index of :func:`~.fuzzy._cell`, the compiled
        simulation (:mod:`wmr_design.sim.traced`) its float form :func:`~.fuzzy.cell_ops`;
        both give the same numbers bit for bit.
        """
        xp = self.ops
        pd = self.pd
        de: float = pd.rate(e)
        en = e * self._inv_es
        tp = self.tuner_p
        td = self.tuner_d
        if xp is SCALAR:
            base, w00, w01, w10, w11 = _cell(en, de * self._inv_rs)
            dp = tp._deltas(base, w00, w01, w10, w11)
            dd = td._deltas(base, w00, w01, w10, w11)
        else:
            fb, w00, w01, w10, w11 = cell_ops(en, de * self._inv_rs, xp)
            dp = tp.deltas_ops(fb, w00, w01, w10, w11, xp)
            dd = td.deltas_ops(fb, w00, w01, w10, w11, xp)
        cp = tp.centers
        cd = td.centers
        up = dp[0] * cp[0] + dp[1] * cp[1] + dp[2] * cp[2]
        ud = dd[0] * cd[0] + dd[1] * cd[1] + dd[2] * cd[2]
        lo = self.gain_low
        span = self.gain_high - lo
        kp = self.kp_table * (lo + span * up)
        kd = self.kd_table * (lo + span * ud)
        pd.kp = kp
        pd.kd = kd
        u: float = kp * e + kd * de   # eq 6, as pd.step(e) with these gains
        pd.previous = e
        self.kp = kp
        self.kd = kd
        self.u_p = up
        self.u_d = ud
        if self.adapter_p is not None and self.adapter_d is not None:
            es = xp.clip(en, -1.0, 1.0)
            m = xp.clip((de + e * self._inv_tau) * self._inv_rs, -1.0, 1.0)
            self.adapter_p.update(dp[0], dp[1], dp[2], up, es, m, xp)
            self.adapter_d.update(dd[0], dd[1], dd[2], ud, es, m, xp)
        return u
