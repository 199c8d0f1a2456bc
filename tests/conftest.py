"""Shared fixture: every test runs in one Mitsuba variant, the CPU one that CI runs
(``llvm_ad_rgb``) unless ``$MI_GABOR_TEST_VARIANT`` names another (``tests/gpu/run.sh``
sets ``cuda_ad_rgb``); a variant that cannot start stops the run with one sentence."""

from __future__ import annotations

import os

import pytest

#: The variant the tests run in.
TEST_VARIANT = os.environ.get("MI_GABOR_TEST_VARIANT") or "llvm_ad_rgb"


def pytest_configure(config):
    from mi_gabor.errors import MiGaborError
    from mi_gabor.variant import ensure_variant

    try:
        ensure_variant(TEST_VARIANT)
    except MiGaborError as e:
        pytest.exit(f"MI_GABOR_TEST_VARIANT={TEST_VARIANT}: {e}", returncode=2)


@pytest.fixture(autouse=True)
def _test_variant():
    import mitsuba as mi

    from mi_gabor.variant import ensure_variant

    ensure_variant(TEST_VARIANT)
    yield
    if mi.variant() != TEST_VARIANT:
        mi.set_variant(TEST_VARIANT)
