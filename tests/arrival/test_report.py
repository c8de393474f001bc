"""What the arrival report counts per group, on a hand-made set."""

from __future__ import annotations

import numpy as np
import pytest

from quadtrav.arrival.stage import set_report
from quadtrav.dataset.records import PatchSet


def test_each_group_has_its_share_balance_d_and_classifier_figures():
    n = 8
    patch_set = PatchSet(patches=np.zeros((n, 2, 2)), label=np.array([1, 1, 1, 1, 0, 1, 0, 0]),
                         advancement=np.zeros(n), terrain=np.zeros(n, int),
                         family=np.array([0, 0, 0, 0, 1, 1, 1, 1]), pose=np.zeros((n, 3)),
                         meta={"terrains": ["m"], "families": ["flat", "rough"]})
    state = np.array([0, 0, 0, 0, 0, 2, 2, 1])              # 5 nominal, 2 slow, 1 warm-up
    found = {"neighbours": np.array([2, 2, 0, 0, 1, 1, 1, 0]),
             "disagree": np.array([0, 1, 0, 0, 0, 1, 1, 0])}
    prob = np.array([0.9, 0.8, 0.7, 0.9, 0.2, 0.3, 0.1, 0.9])
    out = set_report(patch_set, found, state, {"cnn": prob}, threshold=0.5)
    nominal, rest = out["states"]["nominal"], out["states"]["rest"]
    assert (nominal["samples"], rest["samples"]) == (5, 3)
    assert nominal["share"] == pytest.approx(5 / 8, abs=1e-4)
    assert nominal["traversable_share"] == pytest.approx(4 / 5)
    assert nominal["pose_matched_d"] == pytest.approx((0 + 0.5 + 0) / 3, abs=1e-4)  # 3 of 5
    assert nominal["pose_matched_coverage"] == pytest.approx(3 / 5)
    assert rest["pose_matched_d"] == pytest.approx(1.0)
    assert nominal["classifiers"]["cnn"]["accuracy"] == pytest.approx(1.0)
    assert rest["classifiers"]["cnn"]["accuracy"] == pytest.approx(1 / 3, abs=1e-4)
    assert out["states"]["slow"]["samples"] == 2 and out["states"]["tilted"]["samples"] == 0
    assert out["states"]["tilted"]["classifiers"]["cnn"] is None
    rough = out["families"]["rough"]
    assert rough["nominal"]["share"] == pytest.approx(1 / 4)   # of the family's samples
