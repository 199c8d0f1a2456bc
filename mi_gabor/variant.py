"""Choosing a Mitsuba variant, with one clear sentence when its backend cannot start.

``MI_GABOR_LLVM_TARGET`` runs Dr.Jit's LLVM backend as on another CPU: its kernels are
compiled for that CPU's instruction set and vector width instead of this machine's
(``-march=native``). It is how the tests and CI check, on one AVX-512 machine, that an
AVX2 machine gets the same results. Values:

- ``native`` (or unset): this machine's CPU (Dr.Jit's default);
- ``avx2``: an AVX2 + FMA CPU without AVX-512 (LLVM's ``haswell``, 8 float lanes);
- ``CPU:FEATURES:WIDTH``: any LLVM target, e.g.
  ``haswell:+avx2,+fma,-avx512f:8`` (FEATURES may be empty).

It is applied once per process, before the first kernel, by :func:`ensure_variant` (the
command line, the batch workers, the tests) and by :func:`apply_llvm_target` (the
analysis's own Dr.Jit arithmetic); being an environment variable it reaches every
process they start (CLI subprocesses, pool and Dask workers started from that
environment). :func:`llvm_target` says what the backend compiles for.
"""

from __future__ import annotations

import ctypes
import os

from .errors import MiGaborError

#: The CPU default, and what CI runs.
DEFAULT_VARIANT = "llvm_ad_rgb"

#: The environment variable read by :func:`apply_llvm_target`.
LLVM_TARGET_ENV = "MI_GABOR_LLVM_TARGET"

#: Named targets: (LLVM CPU, LLVM features, float32 lanes per vector).
LLVM_TARGETS = {
    "avx2": (
        "haswell",
        "+avx2,+fma,+f16c,+popcnt,+sse4.2,+avx,-avx512f,-avx512vl,-avx512bw,-avx512dq,"
        "-avx512cd",
        8,
    ),
}

_applied: tuple[str, str, int] | None = None

_LLVM_HELP = (
    "Dr.Jit's LLVM backend could not start: it needs libLLVM 16 or newer "
    "(Debian 12: 'apt-get install libllvm19'; or set DRJIT_LIBLLVM_PATH to a libLLVM.so)."
)

_CUDA_HELP = (
    "Mitsuba variant '{variant}' needs Dr.Jit's CUDA backend, which could not start: no "
    "NVIDIA GPU or CUDA driver was found; use a CPU variant such as '-m llvm_ad_rgb'."
)


def ensure_variant(variant: str | None = None) -> str:
    """Make sure a Mitsuba variant is active and return its name.

    Parameters
    ----------
    variant : str, optional
        Variant to activate. Default: the active one if any, else ``$MI_GABOR_VARIANT``,
        else ``llvm_ad_rgb``.
    """
    import mitsuba as mi

    current = mi.variant()
    if variant is None:
        if current is not None:
            if current.startswith(("llvm", "scalar")):
                apply_llvm_target()
            return current
        variant = os.environ.get("MI_GABOR_VARIANT", DEFAULT_VARIANT)
    if variant == current:
        if current.startswith(("llvm", "scalar")):
            apply_llvm_target()
        return current
    if variant not in mi.variants():
        raise MiGaborError(
            f"unknown Mitsuba variant '{variant}', available: {', '.join(mi.variants())}."
        )
    if variant.startswith("cuda"):
        import drjit as dr

        # Ask first: a failed set_variant('cuda_...') only says jit_init_thread_state().
        if not dr.has_backend(dr.JitBackend.CUDA):
            raise MiGaborError(_CUDA_HELP.format(variant=variant))
    try:
        mi.set_variant(variant)
    except Exception as e:
        if variant.startswith("cuda") or "CUDA" in str(e):
            raise MiGaborError(_CUDA_HELP.format(variant=variant)) from e
        if "llvm" in variant.lower() or "LLVM" in str(e):
            raise MiGaborError(_LLVM_HELP) from e
        raise MiGaborError(f"Mitsuba variant '{variant}' could not start: {e}") from e
    if variant.startswith("llvm") or variant.startswith("scalar"):
        # scalar variants evaluate the noise through LLVM arrays of width 1
        _check_llvm()
        apply_llvm_target()
    return variant


def ensure_texture_backend() -> None:
    """What a command that evaluates textures but renders no scene needs (``analyze``):
    Dr.Jit's LLVM backend, with ``MI_GABOR_LLVM_TARGET`` applied, and no Mitsuba variant
    (importing Mitsuba and setting a variant cost 0.2-0.3 CPU-s of a cold analysis).
    With ``$MI_GABOR_VARIANT`` set, or a variant already active, :func:`ensure_variant`
    instead, so the texture evaluates on that variant's backend as before.
    """
    import sys

    mi = sys.modules.get("mitsuba")
    if os.environ.get("MI_GABOR_VARIANT") or (mi is not None and mi.variant() is not None):
        ensure_variant()
        return
    _check_llvm()
    apply_llvm_target()


def _check_llvm() -> None:
    import drjit as dr

    if not dr.has_backend(dr.JitBackend.LLVM):
        raise MiGaborError(_LLVM_HELP)


def _core() -> ctypes.CDLL:
    """Dr.Jit's core library (the copy the drjit module loaded)."""
    import drjit as dr

    return ctypes.CDLL(os.path.join(os.path.dirname(dr.__file__), "libdrjit-core.so"))


def _parse_target(spec: str) -> tuple[str, str, int] | None:
    """``(cpu, features, width)`` of a ``MI_GABOR_LLVM_TARGET`` value (None: native)."""
    s = spec.strip()
    if s in ("", "native"):
        return None
    if s in LLVM_TARGETS:
        return LLVM_TARGETS[s]
    parts = s.split(":")
    if len(parts) == 3 and parts[0] and parts[2].isdigit():
        width = int(parts[2])
        if 1 <= width <= 64 and width & (width - 1) == 0:
            return parts[0], parts[1], width
    raise MiGaborError(
        f"{LLVM_TARGET_ENV}={spec!r} is not a target: use native, "
        f"{', '.join(LLVM_TARGETS)} or CPU:FEATURES:WIDTH (WIDTH a power of two, e.g. "
        "haswell:+avx2,+fma,-avx512f:8)."
    )


def apply_llvm_target(spec: str | None = None) -> tuple[str, str, int] | None:
    """Compile Dr.Jit's LLVM kernels for another CPU (``$MI_GABOR_LLVM_TARGET``).

    Call it before the first kernel of the process: kernels compiled before stay as
    they are. Applying the same target again does nothing.

    Parameters
    ----------
    spec : str, optional
        A value as for the environment variable (module notes). Default: the variable,
        or ``native`` when it is unset.

    Returns
    -------
    (cpu, features, width) or None
        The target set, or None for the native one.

    Raises
    ------
    MiGaborError
        An unknown value, or a Dr.Jit without ``jit_llvm_set_target``.
    """
    global _applied
    target = _parse_target(os.environ.get(LLVM_TARGET_ENV, "") if spec is None else spec)
    if target is None or target == _applied:
        return target
    try:
        fn = _core()._Z19jit_llvm_set_targetPKcS0_j
    except (OSError, AttributeError) as e:
        raise MiGaborError(
            f"{LLVM_TARGET_ENV}: this Dr.Jit has no jit_llvm_set_target ({e})."
        ) from e
    import drjit as dr

    if not dr.has_backend(dr.JitBackend.LLVM):
        raise MiGaborError(_LLVM_HELP)
    fn.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_uint32]
    fn.restype = None
    cpu, features, width = target
    fn(cpu.encode(), features.encode() or None, width)
    _applied = target
    return target


def llvm_target() -> dict[str, object]:
    """What Dr.Jit's LLVM backend compiles for now: ``cpu``, ``features`` (LLVM's
    comma-separated flags) and ``width`` (float32 lanes per vector)."""
    lib = _core()
    lib._Z19jit_llvm_target_cpuv.restype = ctypes.c_char_p
    lib._Z24jit_llvm_target_featuresv.restype = ctypes.c_char_p
    lib._Z21jit_llvm_vector_widthv.restype = ctypes.c_uint32
    return {
        "cpu": (lib._Z19jit_llvm_target_cpuv() or b"").decode(),
        "features": (lib._Z24jit_llvm_target_featuresv() or b"").decode(),
        "width": int(lib._Z21jit_llvm_vector_widthv()),
    }
