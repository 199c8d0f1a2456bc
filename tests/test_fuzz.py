"""A small seeded round of the fuzz benchmark (python -m mi_gabor.app.fuzz runs the long one)."""

from __future__ import annotations

import numpy as np

from mi_gabor.app.fuzz import Tally, _bundled_texts, descriptor_case, run_fuzz


def test_a_seeded_fuzz_round_finds_no_traceback_crash_hang_or_leftover():
    tally = run_fuzz(descriptors=16, images=5, seed=0, timeout=120)
    assert tally.tried == 21
    assert tally.bad() == 0, tally.failures
    assert tally.clean_errors > 0 and tally.accepted > 0  # both sides were exercised


def test_cases_are_seeded_and_hostile():
    bases = _bundled_texts()
    a = [descriptor_case(np.random.default_rng(3), bases) for _ in range(2)]
    assert a[0] == a[1]
    texts = [descriptor_case(np.random.default_rng(s), bases) for s in range(40)]
    assert len(set(texts)) > 30 and not any(t in bases for t in texts)
    # every format-4 kind is in a base (a lines layer: its fields get fuzzed too)
    from mi_gabor.kinds import LAYER_KINDS

    for kind in LAYER_KINDS:
        assert any(f'"kind":"{kind}"' in t for t in bases), kind


def test_the_tally_counts_each_kind():
    t = Tally()
    for outcome in ("ok", "clean", "traceback", "crash", "hang", "nonfinite"):
        t.add("c", outcome)
    assert (t.tried, t.accepted, t.clean_errors, t.bad()) == (6, 1, 1, 4)
    assert len(t.failures) == 4
