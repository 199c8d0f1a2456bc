"""The exported OSL in Blender: ``bpy`` (Blender as a Python module, its own venv:
``./setup.sh --with-blender`` makes ``.venv-blender``; CI does) renders, with Cycles on
the CPU and OSL on, an orthographic emission-only plane carrying the material that
``mi-gabor export --blender`` builds, at 64^2 (one render per descriptor: Gabor noises and
cosines; a sampled-frequency noise and cosines; the widest sampled tables, 3 x 8320 bins
as OSL constant arrays; lines layers on two channels); compared with ``synth`` on the same
grid. Skips, saying why,
where no Python with ``bpy`` is found (``$MI_GABOR_BLENDER_PYTHON``, else
``.venv-blender/bin/python``)."""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from mi_gabor import scenes as bundled
from mi_gabor.app import blender_render
from mi_gabor.app.cli import main
from mi_gabor.descriptor import Descriptor
from mi_gabor.filtering import srgb_to_linear
from mi_gabor.texture import synthesize

from .export_data import lines_burlap, sampled_burlap, widest_tables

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


DESCRIPTORS = {"burlap": lambda: Descriptor.load(bundled.descriptor("burlap")),
               "sampled": sampled_burlap, "widest": widest_tables, "lines": lines_burlap}


@pytest.mark.parametrize("name", list(DESCRIPTORS))
def test_blender_renders_the_values_of_synth(tmp_path, name):
    size, uv = 64, 0.25
    d = DESCRIPTORS[name]()
    desc = tmp_path / f"{name}.json"
    d.save(desc)
    script = tmp_path / f"{name}.py"
    assert main(["export", str(desc), "--blender", str(script)]) == 0
    out = tmp_path / "grid.npy"
    t = time.perf_counter()
    r = subprocess.run([PYTHON, blender_render.__file__, "grid", str(script), str(out),
                        str(size), str(uv)], capture_output=True, text=True, timeout=600)
    wall = time.perf_counter() - t
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    img = np.load(out)
    W, H = d.example.width, d.example.height
    assert W == H  # synth's zoom is isotropic
    # UVs [0, uv]^2 over the 64 pixels; the OSL node reads row (1 - v) H (Blender's v is up).
    ref = srgb_to_linear(synthesize(d, size, size, offset=(0.0, H * (1 - uv)),
                                    zoom=size / (uv * W)))
    err = np.abs(img - ref).max(axis=-1)
    print(f"Blender {name} {size}^2: share within 1e-3 {np.mean(err <= 1e-3):.4f}, max "
          f"{err.max():.2e}; {script.stat().st_size} bytes of script, {wall:.1f} s wall "
          "(Blender start, OSL compile, render)")
    assert np.mean(err <= 1e-3) >= 0.99
    assert np.std(ref) > 0.01


def test_a_shader_that_does_not_compile_is_said_so(tmp_path):
    script = tmp_path / "broken.py"
    assert main(["export", "wood", "--blender", str(script), "--name", "broken"]) == 0
    text = script.read_text()
    assert "return v;" in text
    script.write_text(text.replace("return v;", "return undefined_name;", 1))
    r = subprocess.run([PYTHON, blender_render.__file__, "grid", str(script),
                        str(tmp_path / "g.npy"), "8", "0.25"], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode != 0
    assert "the OSL shader 'broken' did not compile" in r.stderr, r.stderr[-2000:]
