"""The structure benchmarks' inputs and verdicts: the unseen crops are what they say, and
"measurably off" and the targets follow their definitions (the figures themselves are
printed by ``mi-gabor bench --structure`` and ``--fidelity``, not tested)."""

from __future__ import annotations

import numpy as np
import pytest

from mi_gabor.app.bench_fidelity import structure_targets
from mi_gabor.app.bench_structure import METHODS, summary, texture_names
from mi_gabor.comparisons.unseen import CROPS, unseen_example
from mi_gabor.errors import MiGaborError


def test_unseen_crops():
    names = texture_names()
    assert len(names) >= 15 and set(CROPS) <= set(names)
    for name, (_, (_, _, h, w), _) in CROPS.items():
        img = unseen_example(name)
        assert img.shape[:2] == (h, w) and 0 <= img.min() < img.max() <= 1
        assert img.std() > 0.02  # a texture, not a flat window
    assert unseen_example("brick").ndim == 2 and unseen_example("coffee_wood").shape[2] == 3
    with pytest.raises(MiGaborError, match="unknown unseen example 'x'"):
        unseen_example("x")


def _row(name, oracle, quilting, ours, std=0.004):
    seeds = [oracle - 1.5 * std, oracle - 0.5 * std, oracle + 0.5 * std, oracle + 1.5 * std]
    return {"name": name, "oracle_structure": {"structure": oracle,
                                               "structure_std": float(np.std(seeds, ddof=1)),
                                               "structure_seeds": seeds},
            "quilting_structure": quilting, "spectral_seeds": {"structure": ours}}


def test_structure_targets_follow_their_definitions():
    rows = [_row("off", 0.10, 0.04, 0.055),      # oracle 2.5x quilting's: needs <= 0.6
            _row("fine", 0.10, 0.08, 0.1025),    # not off: within 2 standard errors of 1
            _row("worse", 0.10, 0.08, 0.11)]     # not off, 10 % above the oracle
    t = structure_targets(rows)
    assert t["oracle_off"] == ["off"]
    per = t["per_texture"]
    assert per["off"]["ratio"] == pytest.approx(0.55) and per["off"]["met"]
    assert per["fine"]["met"] and not per["worse"]["met"]
    assert t["median_ratio"] == pytest.approx(1.025) and not t["median_met"] and not t["met"]
    rows[0]["spectral_seeds"]["structure"] = 0.07  # 0.7 > 0.6 where the oracle is off
    assert not structure_targets(rows)["per_texture"]["off"]["met"]


def test_structure_summary_medians_and_off():
    def row(name, oracle, quilting):
        r = {"name": name, "oracle_off": oracle >= 2 * quilting}
        for k, m in enumerate(METHODS):
            d = quilting if m == "quilting" else oracle * (1 + 0.1 * k)
            r[m] = {"structure": d, "structure_ratio": d / oracle, "log_spectrum": 0.2,
                    "spectrum_tv": 0.1, "verbatim_max": 0.5 if m == "quilting" else 0.0}
        return r
    s = summary([row("a", 0.1, 0.03), row("b", 0.2, 0.15), row("c", 0.3, 0.1)])
    assert s["oracle_off"] == ["a", "c"]
    assert s["oracle"]["structure"] == pytest.approx(0.22)  # median of 0.11, 0.22, 0.33
    assert s["oracle"]["structure_ratio"] == pytest.approx(1.1)
    assert s["quilting"]["verbatim_max"] == 0.5 and s["rpn_hist"]["verbatim_max"] == 0.0
    assert set(s["spectral_ratio_where_off"]) == {"a", "c"}
