"""Controller files (TOML) and the import hygiene of wmr_design.runtime."""

import numpy as np
import pytest
from import_check import loaded_after

from wmr_design.config import Config
from wmr_design.runtime import (AFTPD, PSOPD, ControllerFileError, FixedPD, LowLevelController,
                                Reference, load_controller, save_controller)

CFG = Config()


def _drive(ctl, n=50, seed=0):
    rng = np.random.default_rng(seed)
    if isinstance(ctl, LowLevelController):
        return [ctl.step(*row) for row in rng.uniform(-1, 1, (n, 4)) * (0.1, 1.0, 3.0, 3.0)]
    ref = Reference(0.0, 0.0, 0.0, 0.1, 0.2)
    return [ctl.step(tuple(p), ref) for p in rng.normal(0, 0.05, (n, 3))]


@pytest.mark.parametrize("make", [
    lambda: FixedPD.from_config(CFG),
    lambda: PSOPD.from_config(CFG, gains=[0.4, 0.0, 1.2, 0.1, 1.9, 0.02]),
    lambda: PSOPD.from_config(CFG, online=True),
    lambda: AFTPD.from_config(CFG),
    lambda: LowLevelController.from_config(CFG, use_offset=False),
])
def test_save_load_round_trip(tmp_path, make):
    ctl = make()
    path = tmp_path / "controller.toml"
    save_controller(ctl, path)
    text = path.read_text()
    assert 'format = "wmr-design-controller"' in text
    loaded = load_controller(path)
    assert type(loaded) is type(ctl)
    assert loaded.to_dict() == ctl.to_dict()
    assert _drive(loaded, 30) == _drive(make(), 30)


def test_adapted_centres_are_saved(tmp_path):
    ctl = AFTPD.from_config(CFG)
    _drive(ctl, 300)
    save_controller(ctl, tmp_path / "a.toml")
    loaded = load_controller(tmp_path / "a.toml").centers
    assert loaded.keys() == ctl.centers.keys()
    for name, centres in ctl.centers.items():   # approx() takes no nested dicts in pytest >= 9.2
        assert loaded[name] == pytest.approx(centres, rel=1e-12), name


@pytest.mark.parametrize("text, match", [
    ('type = "mpc"\n', "type"),
    ('format = "other"\ntype = "llc"\n', "format"),
    ('version = 7\ntype = "llc"\n', "version"),
    ('type = "fixed-pd"\nsample_time = 0.001\n', "missing field 'gains'"),
    ('type = "llc"\n[pi_left]\nkp = -1.0\n', "kp"),
    ('type = "aft-pd"\nsample_time = 0.001\n[gains.x]\nkp = 1.0\nkd = 0.0\n'
     '[gains.y]\nkp = 1.0\nkd = 0.0\n[gains.theta]\nkp = 1.0\nkd = 0.0\n[fuzzy]\nbogus = 1\n',
     "bogus"),
    ("type = [", "not valid TOML"),
])
def test_bad_files_name_the_problem(tmp_path, text, match):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ControllerFileError, match=match) as info:
        load_controller(path)
    assert "bad.toml" in str(info.value)


def test_missing_file():
    with pytest.raises(ControllerFileError, match="cannot read"):
        load_controller("/nonexistent/controller.toml")


def test_runtime_imports_nothing_heavy(tmp_path):
    """A fresh interpreter that imports wmr_design.runtime, loads a controller file and
    runs every controller (including the online PSO-PD re-tune) has none of casadi,
    control, scipy, matplotlib, cv2 in sys.modules."""
    save_controller(AFTPD.from_config(CFG), tmp_path / "aft.toml")
    code = f"""
import wmr_design.runtime as rt
from wmr_design.config import Config
cfg = Config()
ref = rt.Reference(0.0, 0.0, 0.0, 0.1, 0.0)
for ctl in (rt.load_controller({str(tmp_path / 'aft.toml')!r}), rt.FixedPD.from_config(cfg),
            rt.PSOPD.from_config(cfg, online=True)):
    ctl.step((0.01, 0.02, 0.1), ref)
rt.LowLevelController.from_config(cfg).step(0.1, 0.1, 0.0, 0.0)
"""
    assert loaded_after(code) == []


def test_speed_corrected_file_round_trip(tmp_path):
    from wmr_design.runtime import SpeedCorrected

    ctl = SpeedCorrected(PSOPD.from_config(CFG, gains=[0.4, 0.0, 1.2, 0.1, 1.9, 0.02]))
    save_controller(ctl, tmp_path / "s.toml")
    loaded = load_controller(tmp_path / "s.toml")
    assert isinstance(loaded, SpeedCorrected) and loaded.to_dict() == ctl.to_dict()
    assert _drive(loaded, 20) == _drive(ctl, 20)
