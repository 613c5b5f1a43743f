"""Fuzzy gain tuners (Tables 2-4, eq 11-14) against hand calculations and simpful."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from wmr_design.runtime import K_RULES, KD_RULES, KP_RULES, ControllerError, FuzzyGainTuner
from wmr_design.runtime.fuzzy import input_memberships

GRID = (-1.0, -0.5, 0.0, 0.5, 1.0)
CENTRE = {"S": 0.0, "M": 0.5, "B": 1.0}

# The tables as printed in the paper, one string per row (rows = first input NB..PB).
PRINTED = {
    "kp": ["B M S M B", "M M S M M", "S S S S S", "M M S M M", "B M S M B"],
    "kd": ["M S S S M", "B M S M B", "B B M B B", "B M S M B", "M S S S M"],
    "k": ["B B M B B", "B M S M B", "M S S S M", "B M S M B", "B B M B B"],
}
TABLES = {"kp": KP_RULES, "kd": KD_RULES, "k": K_RULES}


@pytest.mark.parametrize("name", ["kp", "kd", "k"])
def test_tables_verbatim_cell_by_cell(name):
    table = TABLES[name]
    for r, row in enumerate(PRINTED[name]):
        for c, cell in enumerate(row.split()):
            assert table[r][c] == cell, (name, r, c)


@pytest.mark.parametrize("name", ["kp", "kd", "k"])
def test_grid_points_give_the_cell_centre(name):
    tuner = FuzzyGainTuner(TABLES[name], centers=(0.1, 0.45, 0.9))
    centre = {"S": 0.1, "M": 0.45, "B": 0.9}
    for (r, e), (c, de) in itertools.product(enumerate(GRID), enumerate(GRID)):
        assert tuner.evaluate(e, de) == pytest.approx(centre[TABLES[name][r][c]], abs=1e-12)
        d = tuner.strengths(e, de)
        assert d.tolist() == pytest.approx([float(TABLES[name][r][c] == s) for s in "SMB"])


def test_hand_computed_between_grid_points():
    # e = 0.1: ZE 0.8, PS 0.2; de = 0.6: PS 0.8, PB 0.2; strengths (min):
    # (ZE,PS) 0.8, (ZE,PB) 0.2, (PS,PS) 0.2, (PS,PB) 0.2; sum 1.4
    kp = FuzzyGainTuner(KP_RULES)   # S, S, M, M
    assert kp.evaluate(0.1, 0.6) == pytest.approx((0.2 * 0.5 + 0.2 * 0.5) / 1.4, abs=1e-12)
    assert kp.strengths(0.1, 0.6) == pytest.approx([1.0 / 1.4, 0.4 / 1.4, 0.0], abs=1e-12)
    kd = FuzzyGainTuner(KD_RULES)   # B, B, M, B
    assert kd.evaluate(0.1, 0.6) == pytest.approx((0.8 + 0.2 + 0.1 + 0.2) / 1.4, abs=1e-12)
    k = FuzzyGainTuner(K_RULES)     # S, M, M, B
    assert k.evaluate(0.1, 0.6) == pytest.approx((0.1 + 0.1 + 0.2) / 1.4, abs=1e-12)
    # e = 0.25: ZE 0.5, PS 0.5; de = -0.75: NB 0.5, NS 0.5 -> S, S, M, M equally
    assert kp.evaluate(0.25, -0.75) == pytest.approx(0.25, abs=1e-12)


def test_inputs_are_saturated():
    kp = FuzzyGainTuner(KP_RULES)
    assert kp.evaluate(7.0, -3.0) == kp.evaluate(1.0, -1.0) == 1.0
    assert input_memberships(-0.6).tolist() == pytest.approx([0.2, 0.8, 0, 0, 0], abs=1e-12)


unit = st.floats(-1.2, 1.2, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(unit, unit)
def test_symmetries(e, de):
    for table in (KP_RULES, KD_RULES, K_RULES):
        t = FuzzyGainTuner(table)
        u = t.evaluate(e, de)
        assert t.evaluate(-e, de) == pytest.approx(u, abs=1e-12)
        assert t.evaluate(e, -de) == pytest.approx(u, abs=1e-12)
        assert t.evaluate(-e, -de) == pytest.approx(u, abs=1e-12)
    for table in (KP_RULES, K_RULES):   # these two tables are also symmetric matrices
        t = FuzzyGainTuner(table)
        assert t.evaluate(de, e) == pytest.approx(t.evaluate(e, de), abs=1e-12)


centres = st.lists(st.floats(-5, 5, allow_nan=False), min_size=3, max_size=3)


@settings(max_examples=300, deadline=None)
@given(unit, unit, centres)
def test_output_within_centres_and_eq14(e, de, c):
    for table in (KP_RULES, KD_RULES, K_RULES):
        t = FuzzyGainTuner(table, c)
        u = t.evaluate(e, de)
        assert min(c) - 1e-12 <= u <= max(c) + 1e-12
        d = t.strengths(e, de)
        assert d.shape == (3,) and np.all(d >= 0) and d.sum() == pytest.approx(1.0, abs=1e-12)
        assert u == pytest.approx(float(d @ np.array(c)), abs=1e-9)      # eq 14 / 15


def test_evaluate_array_matches_scalar():
    rng = np.random.default_rng(0)
    e, de = rng.uniform(-1.3, 1.3, (2, 500))
    t = FuzzyGainTuner(KD_RULES, (0.05, 0.4, 0.95))
    assert t.evaluate_array(e, de) == pytest.approx([t.evaluate(a, b) for a, b in zip(e, de)],
                                                    abs=1e-12)


def _simpful_system(table, centers):
    from simpful import FuzzySystem, LinguisticVariable, TriangleFuzzySet

    fs = FuzzySystem(show_banner=False, verbose=False)
    for var in ("e", "de"):
        sets = [TriangleFuzzySet(c - 0.5, c, c + 0.5, term=name)
                for name, c in zip(("NB", "NS", "ZE", "PS", "PB"), GRID)]
        fs.add_linguistic_variable(var, LinguisticVariable(sets, universe_of_discourse=[-1, 1]))
    for name, c in zip("SMB", centers):
        fs.set_crisp_output_value(name, c)
    rules = []
    for (r, a), (c, b) in itertools.product(enumerate(("NB", "NS", "ZE", "PS", "PB")), repeat=2):
        rules.append(f"IF (e IS {a}) AND (de IS {b}) THEN (u IS {table[r][c]})")
    fs.add_rules(rules)
    return fs


@pytest.mark.parametrize("name", ["kp", "kd", "k"])
def test_agrees_with_simpful_zero_order_sugeno(name):
    centers = (0.12, 0.47, 0.83)
    fs = _simpful_system(TABLES[name], centers)
    tuner = FuzzyGainTuner(TABLES[name], centers)
    rng = np.random.default_rng(42)
    for e, de in rng.uniform(-1.0, 1.0, (150, 2)):
        fs.set_variable("e", e)
        fs.set_variable("de", de)
        ref = fs.Sugeno_inference(["u"])["u"]
        assert tuner.evaluate(e, de) == pytest.approx(ref, abs=1e-9)


@pytest.mark.parametrize("rules, centers, match", [
    (KP_RULES[:4], (0, 0.5, 1), "5 x 5"),
    ([list(r) for r in KP_RULES[:4]] + [["S", "S", "X", "S", "S"]], (0, 0.5, 1),
     r"rules\[4\]\[2\]"),
    (KP_RULES, (0, 1), "centers"),
    (KP_RULES, (0, float("nan"), 1), "centers"),
])
def test_bad_tuner_arguments(rules, centers, match):
    with pytest.raises(ControllerError, match=match):
        FuzzyGainTuner(rules, centers)


def test_round_trip_dict():
    t = FuzzyGainTuner(K_RULES, (0.0, 0.5, 0.9))
    t2 = FuzzyGainTuner.from_dict(t.to_dict())
    assert t2.rules == t.rules and t2.centers == t.centers
