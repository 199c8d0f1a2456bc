"""The bundled descriptors are what the default analysis gives, byte for byte.

A change of the analysis (or of the evaluator, whose synthesis makes H) that forgets
``scenes/descriptors/`` fails here: re-make them with ``python -m
mi_gabor.analysis.bundle``. ``.ci/run`` runs this file a second time as on an AVX2 CPU
(OpenBLAS's Haswell kernels, numpy without its AVX-512 loops, Dr.Jit compiled for
AVX2): the same files must come out there too (issue 18). The two hand-made
descriptors have no example and are not checked.
"""

from __future__ import annotations

import pytest

from mi_gabor import scenes as bundled
from mi_gabor.analysis import analyze

EXAMPLES = bundled.names("example")


def test_every_example_has_its_descriptor():
    assert len(EXAMPLES) >= 10
    missing = [n for n in EXAMPLES if not (bundled.root() / "descriptors" / f"{n}.json").is_file()]
    assert not missing


@pytest.mark.parametrize("name", EXAMPLES)
def test_reanalysis_gives_the_bundled_file(name):
    path = bundled.root() / "descriptors" / f"{name}.json"
    got = analyze(bundled.example(name)).to_json() + "\n"
    assert got == path.read_text(), (
        f"{path.name} is not what the analysis gives now: re-make the bundled descriptors "
        "with 'python -m mi_gabor.analysis.bundle'"
    )
