"""The exported OSL in Blender: ``bpy`` (Blender as a Python module, its own venv:
``./setup.sh --with-blender`` makes ``.venv-blender``; CI does) renders, with Cycles on
the CPU and OSL on, an orthographic emission-only plane carrying the material that
``mi-gabor export --blender`` builds, at 64^2 (one render for the module); compared with
``synth`` on the same grid. Skips, saying why, where no Python with ``bpy`` is found
(``$MI_GABOR_BLENDER_PYTHON``, else ``.venv-blender/bin/python``)."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from mi_gabor import scenes as bundled
from mi_gabor.app import blender_render
from mi_gabor.app.cli import main
from mi_gabor.descriptor import Descriptor
from mi_gabor.filtering import srgb_to_linear
from mi_gabor.texture import synthesize

REPO = Path(__file__).resolve().parent.parent


def _blender_python() -> tuple[str | None, str]:
    cand = os.environ.get("MI_GABOR_BLENDER_PYTHON") or str(REPO / ".venv-blender/bin/python")
    if not Path(cand).is_file():
        return None, f"no Python with bpy at {cand} (./setup.sh --with-blender makes one)"
    r = subprocess.run([cand, "-c", "import bpy"], capture_output=True, text=True)
    if r.returncode:
        return None, f"{cand} cannot import bpy ({r.stderr.strip().splitlines()[-1:]})"
    return cand, ""


PYTHON, WHY = _blender_python()
pytestmark = pytest.mark.skipif(PYTHON is None, reason=WHY)


def test_blender_renders_the_values_of_synth(tmp_path):
    name, size, uv = "burlap", 64, 0.25  # 3 channels, Gabor noises of both kinds, cosines
    script = tmp_path / f"{name}.py"
    assert main(["export", name, "--blender", str(script)]) == 0
    out = tmp_path / "grid.npy"
    r = subprocess.run([PYTHON, blender_render.__file__, "grid", str(script), str(out),
                        str(size), str(uv)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    img = np.load(out)
    d = Descriptor.load(bundled.descriptor(name))
    W, H = d.example.width, d.example.height
    assert W == H  # synth's zoom is isotropic
    # UVs [0, uv]^2 over the 64 pixels; the OSL node reads row (1 - v) H (Blender's v is up).
    ref = srgb_to_linear(synthesize(d, size, size, offset=(0.0, H * (1 - uv)),
                                    zoom=size / (uv * W)))
    err = np.abs(img - ref).max(axis=-1)
    print(f"Blender {size}^2: share within 1e-3 {np.mean(err <= 1e-3):.4f}, max {err.max():.2e}")
    assert np.mean(err <= 1e-3) >= 0.99
    assert np.std(ref) > 0.01
