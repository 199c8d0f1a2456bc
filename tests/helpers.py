"""Small descriptors built in code, and spectrum measurements used by several tests."""

from __future__ import annotations

import math
import os

import numpy as np

from mi_gabor.descriptor import (
    Channel,
    ColorTransform,
    CosineWave,
    Descriptor,
    ExampleInfo,
    GaborNoise,
    HistogramMap,
)

#: The environment that runs this process's code as on a CPU with AVX2 and no AVX-512
#: (issue 18; .ci/run runs the analysis and evaluator tests in it): OpenBLAS's Haswell
#: kernels, numpy without its AVX-512 loops, Dr.Jit compiled for AVX2. On an AVX2 CPU it
#: changes nothing.
OTHER_CPU = {
    "OPENBLAS_CORETYPE": "Haswell",
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL",
    "MI_GABOR_LLVM_TARGET": "avx2",
}


def native_env() -> dict[str, str]:
    """This process's environment without the variables of :data:`OTHER_CPU`."""
    return {k: v for k, v in os.environ.items() if k not in OTHER_CPU}


def gray_descriptor(noises, cosines=(), histogram=None, seed=1, size=64) -> Descriptor:
    """One-channel descriptor; H is the identity unless given."""
    return Descriptor(
        ExampleInfo(size, size, 1, "test"),
        ColorTransform((0.5, 0.5, 0.5), ((1.0,), (1.0,), (1.0,))),
        (Channel(tuple(noises), tuple(cosines), histogram or HistogramMap.identity(-6, 6)),),
        seed=seed,
    )


def rgb_descriptor(seed=3) -> Descriptor:
    """A small three-channel descriptor with an anisotropic noise and a cosine."""
    basis = ((0.7, -0.55, 0.45), (0.57, 0.1, -0.82), (0.43, 0.83, 0.36))
    return Descriptor(
        ExampleInfo(64, 48, 3, "rgb test"),
        ColorTransform((0.6, 0.45, 0.3), basis),
        (
            Channel(
                (GaborNoise(0.12, 0.05, 0.3, (3.0, 1.0), 0.4, 0.05, 8),),
                (CosineWave(0.04, (0.0, 0.0625), 0.5),),
                HistogramMap.identity(-0.5, 0.5),
            ),
            Channel((GaborNoise(0.04, 0.0, 0.0, (1.0, 1.0), 0.0, 0.08, 8),), (),
                    HistogramMap.identity(-0.2, 0.2)),
            Channel((GaborNoise(0.02, 0.0, 0.0, (2.0, 1.0), 1.0, 0.1, 8),), (),
                    HistogramMap.identity(-0.1, 0.1)),
        ),
        seed=seed,
    )


def legacy_v1_dict(d: Descriptor) -> dict:
    """The version 1 JSON form of ``d`` (objects per noise, H as 128 floats, float64), as
    files written before the compact version 2 hold it: a test oracle for old files."""
    return {
        "format": "mi-gabor-descriptor",
        "version": 1,
        "seed": d.seed,
        "example": {"width": d.example.width, "height": d.example.height,
                    "channels": d.example.channels, "name": d.example.name},
        "color": {"mean": list(d.color.mean), "basis": [list(r) for r in d.color.basis]},
        "channels": [
            {
                "noises": [
                    {"weight": n.weight, "frequency": n.frequency, "orientation": n.orientation,
                     "scale": list(n.scale), "rotation": n.rotation, "bandwidth": n.bandwidth,
                     "impulses_per_cell": n.impulses_per_cell}
                    for n in c.noises
                ],
                "cosines": [{"amplitude": w.amplitude, "frequency": list(w.frequency),
                             "phase": w.phase} for w in c.cosines],
                "histogram": {"input_range": list(c.histogram.input_range),
                              "values": list(c.histogram.values)},
            }
            for c in d.channels
        ],
    }


def anisotropic_noise(**kw) -> GaborNoise:
    """A noise whose spectral ellipse is well away from the origin: centre (0.12, 0.07),
    radii (0.024, 0.008), axis at 30 degrees."""
    args = dict(centre=(0.12, 0.07), radii=(0.024, 0.008), angle=math.radians(30.0))
    args.update(kw)
    return GaborNoise.from_spectral_ellipse(**args)


def blob_moments(P, fx, fy, direction) -> tuple[np.ndarray, np.ndarray]:
    """Power-weighted centroid (2,) and covariance (2, 2) of the spectrum in the half-plane
    ``f . direction > 0`` (one of the two mirrored blobs)."""
    mask = (fx * direction[0] + fy * direction[1]) > 0
    w = P * mask
    w = w / w.sum()
    c = np.array([(w * fx).sum(), (w * fy).sum()])
    dx, dy = fx - c[0], fy - c[1]
    cov = np.array([[(w * dx * dx).sum(), (w * dx * dy).sum()],
                    [(w * dx * dy).sum(), (w * dy * dy).sum()]])
    return c, cov


def smooth_texture(shape: tuple[int, ...], sigma: float, seed: int) -> np.ndarray:
    """Gaussian-filtered white noise (periodic, so it tiles), rescaled to [0, 1] per
    channel: a test input for the example-based methods."""
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal(shape)
    fy = np.fft.fftfreq(shape[0])[:, None]
    fx = np.fft.fftfreq(shape[1])[None, :]
    g = np.exp(-2.0 * (np.pi * sigma) ** 2 * (fx**2 + fy**2))
    if len(shape) == 3:
        g = g[..., None]
    out = np.real(np.fft.ifft2(np.fft.fft2(noise, axes=(0, 1)) * g, axes=(0, 1)))
    lo, hi = out.min(axis=(0, 1)), out.max(axis=(0, 1))
    return (out - lo) / (hi - lo)


def border_jumps(tex, side: float):
    """Jumps of ``tex``'s noise sum across 400 random vertical cell borders ``x = k side``
    and across 400 random lines inside cells, each over ``x +- 1e-3``: a grid-dependent
    sum jumps at every border by the kernel's tail (~1e-2), a smooth one changes by
    ``|dv/dx| 2e-3`` (~1e-3) there as anywhere. Returns (at_border, elsewhere)."""
    import drjit.llvm.ad as m

    rng = np.random.default_rng(0)
    k = rng.integers(-50, 50, 400)
    y = rng.uniform(0, 100, 400)
    eps = 1e-3

    def jumps(x):
        lo = tex.noise_sum([m.Float(x - eps), m.Float(y)])[0]
        hi = tex.noise_sum([m.Float(x + eps), m.Float(y)])[0]
        return np.abs(np.asarray(hi) - np.asarray(lo))

    return jumps(k * side), jumps(k * side + rng.uniform(0.2, 0.8, 400) * side)
