"""MI_GABOR_LLVM_TARGET: Dr.Jit's kernels compiled as for another CPU, in every process."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from mi_gabor.errors import MiGaborError
from mi_gabor.variant import LLVM_TARGET_ENV, _parse_target, llvm_target

# What a process reports after going through the command line's own start-up (main ->
# ensure_variant), as a CLI subprocess of the tests does.
_CLI = """
import json, sys
from mi_gabor.app.cli import main
rc = main(["synth", sys.argv[1], "-o", sys.argv[2], "--size", "8", "8"])
from mi_gabor.variant import llvm_target
print(json.dumps(dict(llvm_target(), rc=rc)))
"""


def _run(code, *args, target):
    env = dict(os.environ)
    env.pop(LLVM_TARGET_ENV, None)
    if target is not None:
        env[LLVM_TARGET_ENV] = target
    out = subprocess.run([sys.executable, "-c", code, *map(str, args)], env=env,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_the_variable_reaches_a_command_line_process(tmp_path):
    from mi_gabor import scenes as bundled

    wood = bundled.descriptor("wood")
    avx2 = _run(_CLI, wood, tmp_path / "a.png", target="avx2")
    assert avx2["rc"] == 0
    assert (avx2["cpu"], avx2["width"]) == ("haswell", 8)
    assert "-avx512f" in avx2["features"]
    native = _run(_CLI, wood, tmp_path / "b.png", target=None)
    assert native["rc"] == 0
    # This process's own target is the native one unless the variable says otherwise.
    if os.environ.get(LLVM_TARGET_ENV, "native") == "native":
        assert (native["cpu"], native["width"]) == (llvm_target()["cpu"], llvm_target()["width"])


def test_the_raw_form_and_bad_values():
    assert _parse_target("native") is None and _parse_target("") is None
    assert _parse_target("haswell:+avx2,+fma:8") == ("haswell", "+avx2,+fma", 8)
    assert _parse_target("x86-64-v3::4") == ("x86-64-v3", "", 4)
    for bad in ("avx9", "haswell:+avx2:6", "haswell:+avx2", ":+avx2:8"):
        with pytest.raises(MiGaborError, match=LLVM_TARGET_ENV):
            _parse_target(bad)


def test_a_bad_value_is_one_line_from_the_command_line(tmp_path):
    from mi_gabor import scenes as bundled

    env = dict(os.environ, **{LLVM_TARGET_ENV: "avx9"})
    out = subprocess.run([sys.executable, "-m", "mi_gabor", "synth",
                          str(bundled.descriptor("wood")), "-o", str(tmp_path / "x.png"),
                          "--size", "8", "8"], env=env, capture_output=True, text=True)
    assert out.returncode == 1
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert LLVM_TARGET_ENV in out.stderr
    assert not (tmp_path / "x.png").exists()


_LIBRARY = """
import json, sys
import mi_gabor
from mi_gabor.descriptor import Descriptor
mi_gabor.synthesize(Descriptor.load(sys.argv[1]), 8, 8)  # no ensure_variant, no Mitsuba
from mi_gabor.variant import llvm_target
print(json.dumps(llvm_target()))
"""


def test_the_variable_reaches_a_library_user_who_only_synthesizes():
    from mi_gabor import scenes as bundled

    got = _run(_LIBRARY, bundled.descriptor("wood"), target="avx2")
    assert (got["cpu"], got["width"]) == ("haswell", 8)
