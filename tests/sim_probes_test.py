"""CenterRecorder / CenterHistory (wmr_design.sim.probes): the LS-adapted centres over a run."""

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from wmr_design.config import Config
from wmr_design.runtime.hlc import AFTPD, FixedPD
from wmr_design.sim.closed_loop import simulate_step
from wmr_design.sim.probes import CenterHistory, CenterRecorder, ProbeError

CFG = Config()
DURATION = 0.6  # s: 601 HLC steps of the 1 rad orientation step


@pytest.fixture(scope="module")
def recorded():
    rec = CenterRecorder(AFTPD.from_config(CFG))
    loop = simulate_step(CFG, rec, duration=DURATION)
    return rec, loop


def test_recorder_is_transparent(recorded):
    rec, loop = recorded
    plain = simulate_step(CFG, AFTPD.from_config(CFG), duration=DURATION)
    np.testing.assert_array_equal(loop.series["theta"], plain.series["theta"])
    np.testing.assert_array_equal(loop.gains["kp_theta"], plain.gains["kp_theta"])


def test_history_shape_times_and_final(recorded):
    rec, loop = recorded
    h = rec.history()
    n = loop.series["t"].size
    assert h.t.shape == (n,)
    np.testing.assert_allclose(np.diff(h.t), CFG.hlc.sample_time, rtol=0, atol=1e-12)
    assert set(h.centers) == set(rec.controller.centers)
    for name, c in h.centers.items():
        assert c.shape == (n, 3)
        assert h.final()[name] == pytest.approx(rec.controller.centers[name], abs=0.0)


def test_centres_move_and_stay_ordered_in_range(recorded):
    h = recorded[0].history()
    ls = CFG.hlc.least_squares
    start = np.array([0.0, 0.5, 1.0])
    # the heading step excites the theta tuners: their centres leave the initial (0, 0.5, 1)
    assert np.max(np.abs(h.centers["kp_theta"][-1] - start)) > 1e-3
    for c in h.centers.values():
        assert np.all(c >= ls.center_low - 1e-12) and np.all(c <= ls.center_high + 1e-12)
        assert np.all(np.diff(c, axis=1) >= -1e-12)   # S <= M <= B


def test_every_decimates_and_reset_clears():
    rec = CenterRecorder(AFTPD.from_config(CFG), every=10)
    loop = simulate_step(CFG, rec, duration=0.1)
    n = loop.series["t"].size
    h = rec.history()
    assert h.t.size == -(-n // 10)
    np.testing.assert_allclose(h.t[:3], [0.0, 10 * CFG.hlc.sample_time, 20 * CFG.hlc.sample_time])
    rec.reset()
    with pytest.raises(ProbeError, match="no controller step"):
        rec.history()


def test_bad_inputs():
    with pytest.raises(ProbeError, match="FixedPD has no adapted centres"):
        CenterRecorder(FixedPD.from_config(CFG))
    with pytest.raises(ProbeError, match="every"):
        CenterRecorder(AFTPD.from_config(CFG), every=0)


def test_to_dict_and_plot(recorded):
    h = recorded[0].history()
    d = h.to_dict()
    assert len(d["t"]) == h.t.size and len(d["centers"]["kd_x"][0]) == 3
    fig = h.plot()
    assert len(fig.axes) == 6
    assert [len(ax.lines) for ax in fig.axes] == [3] * 6
    import matplotlib.pyplot as plt
    plt.close(fig)


def test_final_of_one_row():
    h = CenterHistory(t=np.zeros(1), centers={"kp_x": np.array([[0.0, 0.5, 1.0]])})
    assert h.final() == {"kp_x": (0.0, 0.5, 1.0)}
