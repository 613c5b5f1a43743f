"""Our plant stepping against python-control's ``input_output_response``, side by side.

Same unicycle model (``wmr_design.models.kinematics.unicycle_function``, eq 4's
unicycle ODE), same horizon (20 s at 1 ms, 20 000 steps), same input sequence:

- ours: the ODE discretised by RK4 (one step per ms, input held over the step),
  compiled, and stepped in a Python loop through :class:`wmr_design.sim.plant.Plant`
  (the same path the closed-loop simulator uses);
- python-control: ``control.nlsys`` of the same ODE and
  ``control.input_output_response`` on the 20 001 time points (scipy's RK45),
  once with its default tolerances (rtol 1e-3: its end point is about 1 mm off)
  and once with rtol 1e-8, atol 1e-10 (the accuracy ours has).

Each end point is compared with a tight scipy reference (rtol = atol = 1e-12);
ours must be within 1e-6 m.  The script prints the best of ``--repeat``
wall-clock times and the ratios.  The machine is shared, so timings are noisy.

    python3 benchmarks/sim_vs_python_control.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

import casadi as ca
import control as ct
import numpy as np

from wmr_design.models.kinematics import unicycle_function
from wmr_design.models.robot import rk4_step_function
from wmr_design.sim.plant import Plant, open_loop

HORIZON, DT = 20.0, 1e-3


def inputs(t: np.ndarray) -> np.ndarray:
    """v = 0.1 m/s, omega = 0.5 sin(0.5 t) rad/s (a slalom)."""
    return np.stack([np.full_like(t, 0.1), 0.5 * np.sin(0.5 * t)], axis=1)


def ours_plant() -> Plant:
    uni = unicycle_function()
    q, nu, p = ca.SX.sym("q", 3), ca.SX.sym("nu", 2), ca.SX.sym("p", 1)
    f = ca.Function("unicycle_xup", [q, nu, p], [uni(q, nu)])
    return Plant(rk4_step_function(f, DT, 1, name="unicycle_step"), [0.0])


def run_ours(plant: Plant, t: np.ndarray, u: np.ndarray) -> np.ndarray:
    # input held over each step at its value at the step's midpoint (python-control
    # interpolates linearly; the midpoint makes both second-order consistent)
    return open_loop(plant, np.zeros(3), u)[-1]


def run_control(sys, t: np.ndarray, u: np.ndarray, **solve_ivp_kwargs) -> np.ndarray:
    res = ct.input_output_response(sys, t, u.T, X0=np.zeros(3), solve_ivp_kwargs=solve_ivp_kwargs)
    return res.states[:, -1]


def reference_end() -> np.ndarray:
    from scipy.integrate import solve_ivp

    sol = solve_ivp(lambda tt, x: [0.1 * np.cos(x[2]), 0.1 * np.sin(x[2]), 0.5 * np.sin(0.5 * tt)],
                    (0.0, HORIZON), [0.0, 0.0, 0.0], rtol=1e-12, atol=1e-12)
    return sol.y[:, -1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    t = np.linspace(0.0, HORIZON, int(round(HORIZON / DT)) + 1)
    u_pts = inputs(t)
    u_mid = inputs(t[:-1] + DT / 2)
    plant = ours_plant()
    sys = ct.nlsys(lambda _t, x, u, _p: [u[0] * np.cos(x[2]), u[0] * np.sin(x[2]), u[1]],
                   None, states=3, inputs=2, outputs=3, name="unicycle")
    runs = {"ours": lambda: run_ours(plant, t, u_mid),
            "control": lambda: run_control(sys, t, u_pts),
            "control_tight": lambda: run_control(sys, t, u_pts, rtol=1e-8, atol=1e-10)}
    times = {k: [] for k in runs}
    ends = {}
    for _ in range(args.repeat):
        for name, fn in runs.items():
            t0 = time.perf_counter()
            ends[name] = fn()
            times[name].append(time.perf_counter() - t0)
    ref = reference_end()
    err = {k: float(np.max(np.abs(v[:2] - ref[:2]))) for k, v in ends.items()}
    if err["ours"] > 1e-6:
        raise SystemExit(f"our end point is {err['ours']:.2e} m from the reference")
    best = {k: min(v) for k, v in times.items()}
    print(f"unicycle, {HORIZON:g} s at {DT * 1e3:g} ms ({t.size - 1} steps), "
          f"compiled={plant.compiled}")
    for name, label in (("ours", "ours (Plant loop, RK4)"),
                        ("control", "python-control, default tolerances"),
                        ("control_tight", "python-control, rtol 1e-8")):
        print(f"  {label:38s} {best[name] * 1e3:8.1f} ms  end-point error {err[name]:.1e} m"
              + ("" if name == "ours" else f"  ratio {best[name] / best['ours']:6.1f}x"))


if __name__ == "__main__":
    main()
