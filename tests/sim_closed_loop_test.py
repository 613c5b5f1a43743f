"""Closed-loop simulation (wmr_design.sim.closed_loop) and the simulate/step CLI.

The default configuration runs the LLC without PI_offset (``llc.use_offset``): with
the Table 5 PI_offset gains the simulated LLC chatters and the robot hardly moves,
which ``test_paper_pi_offset_fails_the_straight_run`` records as the reason.
"""

import dataclasses
import io
import json
from contextlib import redirect_stdout

import numpy as np
import pytest

from wmr_design.config import Config
from wmr_design.experiments.scenario import make_controller
from wmr_design.planning.trajectory import build_trajectory
from wmr_design.sim.closed_loop import make_llc, run_loop, simulate

CFG = Config()
L_PATH = np.array([[0.5, 0.5], [1.3, 0.5], [1.3, 1.2]])


@pytest.fixture(scope="module")
def l_traj():
    return build_trajectory(L_PATH, CFG, initial_heading=0.0)


def straight_speed(config):
    R = config.geometry.wheel_radius
    rec = run_loop(config, (0.3, 1.2, 0.0), 4001, command=(1.8 * R, 0.0),
                   llc=make_llc(config))
    s = rec.series
    last = s["t"] >= 3.0            # the final second, after the start-up
    v = np.diff(s["x"][last]).sum() / (s["t"][last][-1] - s["t"][last][0])
    return v, s


def test_straight_run_at_1_8_rad_s_gives_v_equal_1_8_R():
    v, s = straight_speed(CFG)
    R = CFG.geometry.wheel_radius
    assert v == pytest.approx(1.8 * R, rel=0.02)
    assert abs(s["y"][-1] - s["y"][0]) < 0.005          # and it goes straight
    assert np.mean(s["omega_l"][-1000:]) == pytest.approx(1.8, rel=0.02)


def test_paper_pi_offset_fails_the_straight_run():
    """Why ``llc.use_offset`` defaults to False: the paper's LLC (eq 26 as printed,
    Table 5 PI_offset gains) does not hold the 1.8 rad/s straight run on our model.
    If this starts to fail, the LLC drives with PI_offset: revisit the default."""
    from wmr_design.experiments.scenario import llc_drives_straight

    paper = dataclasses.replace(CFG, llc=dataclasses.replace(CFG.llc, use_offset=True))
    v, _ = straight_speed(paper)
    assert v < 0.5 * 1.8 * CFG.geometry.wheel_radius
    assert not llc_drives_straight(paper)


def test_straight_run_with_pi_offset_at_the_pwm_outputs():
    from wmr_design.experiments.scenario import llc_drives_straight

    cfg = dataclasses.replace(CFG, llc=dataclasses.replace(CFG.llc, offset_output="pwm",
                                                           use_offset=True))
    v, s = straight_speed(cfg)
    assert v == pytest.approx(1.8 * CFG.geometry.wheel_radius, rel=0.02)
    assert llc_drives_straight(cfg) and llc_drives_straight(CFG)


def test_nearest_reference_reaches_the_goal_through_turns_in_place(l_traj):
    assert CFG.hlc.reference_mode == "nearest"
    r = simulate(CFG, l_traj, make_controller("fixed-pd", CFG))
    assert r.metrics.reached_goal
    assert np.max(r.distance[r.t < l_traj.duration]) < 0.02


def test_converges_to_the_path_from_a_displaced_start(l_traj):
    r = simulate(CFG, l_traj, make_controller("aft-pd", CFG), start=(0.5, 0.55, 0.0))
    assert r.distance[0] == pytest.approx(0.05, abs=1e-9)
    back = r.t[np.argmax(r.distance <= CFG.sim.path_tolerance)]
    assert 0.0 < back < 8.0                               # first return within 8 s
    along = (r.t > 8.0) & (r.t < 14.0)                    # the rest of the path, before the end
    assert np.max(r.distance[along]) < 0.01
    assert r.metrics.reached_goal


def _fixed_pd_theta_rmse(config, traj):
    """e_theta RMSE of the fixed PD per case, mean over seeds 1 and 2."""
    return {case: np.mean([simulate(config, traj, make_controller("fixed-pd", config),
                                    case=case, seed=s).metrics.e_theta.rmse for s in (1, 2)])
            for case in "ABC"}


def test_case_c_raises_the_errors_of_fixed_pd_and_the_payload_hardly_moves_them(l_traj):
    # the fitted (default) camera: the perturbations of case C dominate the heading error;
    # with a heading error of ~1.5 mrad left by the camera, the payload of case B (a slower
    # chassis on the same loop) leaves it within 30 % of case A (measured: 0.90 of it)
    rmse = _fixed_pd_theta_rmse(CFG, l_traj)
    assert rmse["C"] > 10.0 * rmse["A"]
    assert abs(rmse["B"] / rmse["A"] - 1.0) < 0.3


def test_with_the_pessimistic_camera_case_b_raises_the_heading_error_too(l_traj):
    # the whole-pixel camera's 18 mrad of heading noise: the heavier chassis of case B
    # follows it less well than case A's (measured: 1.08 of case A), case C far more
    from wmr_design.config import apply_preset

    cfg = apply_preset(CFG, "pessimistic-camera")
    rmse = _fixed_pd_theta_rmse(cfg, build_trajectory(L_PATH, cfg, initial_heading=0.0))
    assert rmse["B"] > rmse["A"]
    assert rmse["C"] > 2.0 * rmse["A"]


def test_same_seed_same_numbers_other_seed_other_noise(l_traj):
    runs = [simulate(CFG, l_traj, make_controller("aft-pd", CFG), case="C", seed=s,
                     duration=4.0) for s in (3, 3, 4)]
    assert np.array_equal(runs[0].theta, runs[1].theta)
    assert runs[0].metrics.to_dict() == runs[1].metrics.to_dict()
    assert not np.array_equal(runs[0].theta, runs[2].theta)


def test_result_series_and_to_dict(l_traj):
    r = simulate(CFG, l_traj, make_controller("aft-pd", CFG), duration=1.0)
    n = len(r.t)
    assert n == 1001 and all(len(getattr(r, k)) == n for k in r._SERIES)
    assert set(r.gains) == {"kp_x", "kp_y", "kp_theta", "kd_x", "kd_y", "kd_theta"}
    assert np.all((r.k >= 0) & (r.k <= 1))
    d = r.to_dict(series=True, every=100)
    assert len(d["series"]["t"]) == 11 and "kp_theta" in d["series"]
    json.dumps(d)                                         # plain JSON types only


def _cli(argv):
    from wmr_design.cli import main

    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = main(argv)
    return rc, buf.getvalue()


def test_cli_simulate_json_keys(monkeypatch, tmp_path):
    import wmr_design.experiments.pso_tuning as pt

    monkeypatch.setattr(pt, "tuned_gains", lambda cfg, seed=None: ((1.3, 0.008),) * 3)
    png = tmp_path / "run.png"
    rc, out = _cli(["simulate", "--controller", "pso-pd", "--case", "A", "--json",
                    "--plot", str(png)])
    assert png.stat().st_size > 10_000
    assert rc == 0
    d = json.loads(out)
    for key in ("e_x", "e_y", "e_theta"):
        assert set(d[key]) == {"ame", "rmse"} and all(v >= 0 for v in d[key].values())
    assert isinstance(d["reached_goal"], bool) and d["duration_s"] > 30


def test_cli_step_json_is_the_library_table(tmp_path):
    out_csv = tmp_path / "steps.csv"
    rc, out = _cli(["step", "--controller", "aft-pd", "--controller", "kanayama", "--json",
                    "--out", str(out_csv)])
    assert rc == 0
    d = json.loads(out)
    assert d["loop"] == "heading" and [r["controller"] for r in d["rows"]] == ["aft-pd",
                                                                             "kanayama"]
    from wmr_design.experiments.table7 import step_response

    m = step_response(CFG, "aft-pd").metrics          # the command prints the library's run
    sim = d["rows"][0]["simulated"]
    assert sim["rise_time"] == pytest.approx(m.rise_time, abs=1e-12)
    assert sim["steady_state_error"] == pytest.approx(m.steady_state_error, abs=1e-12)
    assert d["rows"][0]["linear_stable"] is True
    assert out_csv.read_text().splitlines()[0].startswith("controller,rise [s] linear")


def test_pso_tuning_small_swarm(l_traj):
    from wmr_design.config import PSOSettings
    from wmr_design.experiments.pso_tuning import pso_tuning, step_cost, tuning_noise_seed

    res = pso_tuning(CFG, settings=PSOSettings(n_particles=4, n_iterations=3),
                     trajectory=l_traj, path_iterations=2)
    assert all(0.0 <= v <= 2.0 for pair in res.gains for v in pair)
    for st in (res.theta_stage, res.xy_stage):
        assert np.all(np.diff(st.history) <= 0.0)          # the global best never worsens
    # the reported best cost is the cost of the reported gains, under the tuning noise,
    # which is not the noise of the evaluation seed
    noise = tuning_noise_seed(res.seed)
    assert noise != res.seed
    again = step_cost(CFG, [res.gains[2]], seed=noise)[0]
    assert again == pytest.approx(res.theta_stage.best_cost, rel=1e-12)
    assert step_cost(CFG, [res.gains[2]], seed=res.seed)[0] != again


def test_pso_costs_are_per_row_so_memoizing_them_is_exact(l_traj):
    """``pso_tuning`` memoizes its costs: a row's cost must not depend on the other rows
    (their number, their order), bit for bit, and the memoized swarm is the plain one."""
    from wmr_design.config import PSOSettings
    from wmr_design.experiments.pso_tuning import path_cost, step_cost
    from wmr_design.runtime.pso import pso_minimize

    rng = np.random.default_rng(11)
    theta = rng.uniform(0.0, 2.0, (5, 2))
    whole = step_cost(CFG, theta, seed=3)
    np.testing.assert_array_equal(step_cost(CFG, theta[::-1], seed=3)[::-1], whole)
    np.testing.assert_array_equal([step_cost(CFG, row[None], seed=3)[0] for row in theta], whole)
    short = dataclasses.replace(CFG, sim=dataclasses.replace(CFG.sim, pso_path_duration=1.0))
    xy = rng.uniform(0.0, 2.0, (4, 4))
    whole = path_cost(short, l_traj, xy, (1.5, 0.01), seed=3)
    np.testing.assert_array_equal(path_cost(short, l_traj, xy[[2, 0, 3, 1]], (1.5, 0.01),
                                            seed=3)[[1, 3, 0, 2]], whole)
    np.testing.assert_array_equal(path_cost(short, l_traj, xy[1:2], (1.5, 0.01), seed=3),
                                  whole[1:2])
    s = PSOSettings(n_particles=4, n_iterations=3)
    plain = pso_minimize(lambda X: step_cost(CFG, X, seed=3), 2, s)
    memo = pso_minimize(lambda X: step_cost(CFG, X, seed=3), 2, s, memoize=True)
    np.testing.assert_array_equal(memo.history, plain.history)
    np.testing.assert_array_equal(memo.mean_history, plain.mean_history)
    np.testing.assert_array_equal(memo.best_position, plain.best_position)
