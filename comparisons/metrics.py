"""Texture metrics that do not need pixel alignment.

A synthesized texture is a new realization of the example's process, so PSNR or SSIM
against the example mean nothing. These metrics compare statistics instead: the power
spectrum (estimated by Welch's method, compared in log scale and as radial and angular
energy profiles), the band statistics that a Gaussian field cannot match (the structure
distance of :func:`mi_gabor.measure.structure_distance`, raw and as a ratio to the
Gaussian oracle's), the per-channel value distributions (Wasserstein-1) and the mean
colour (CIEDE2000); storage size and synthesis time are recorded alongside.

Spectral figures are estimates: even a perfect spectrum measures above 0 on a finite
sample. :func:`references` gives the floor (random-phase noise, which has the example's
spectrum) and the ceiling (white noise with the example's histogram) to read them against.

The estimators and distances themselves live in :mod:`mi_gabor.measure`; this module
combines them into one report per texture (:func:`compare`) with colour and references.
"""

from __future__ import annotations

import warnings

import numpy as np

from mi_gabor.errors import MiGaborError
from mi_gabor.measure import (
    as_channels,
    check_pair,
    spectral_distances,
    structure_distance,
    wasserstein1,
)

from .fidelity import KEYS as FIDELITY_KEYS
from .fidelity import fidelity_metrics
from .random_phase import random_phase_noise

#: Keys of :func:`compare`'s result, besides one ``wasserstein1_ch<k>`` per channel.
KEYS = (
    "log_spectrum",
    "radial_profile",
    "angular_profile",
    *FIDELITY_KEYS,
    "structure",
    "structure_ratio",
    "wasserstein1",
    "ciede2000",
    "bytes",
    "seconds",
)


def ciede2000(a: np.ndarray, b: np.ndarray) -> float:
    """CIEDE2000 colour difference between the mean colours of two images.

    The pixels, sRGB-encoded and clipped to [0, 1] as displayed (gray as R = G = B), are
    converted to CIE XYZ (D65) and averaged, which averages linear light; the two means
    go to CIELAB (D65 white) and ``Delta E_00`` between them is returned (0 for equal
    means, 100 for black against white).
    """
    a, b = check_pair(a, b)
    return float(_delta_e00(_mean_lab(a), _mean_lab(b)))


def compare(
    example: np.ndarray,
    synthesized: np.ndarray,
    *,
    nbytes: int | None = None,
    seconds: float | None = None,
    oracle_structure: float | None = None,
) -> dict[str, float]:
    """Every metric of a synthesized texture against its example.

    Parameters
    ----------
    example : ndarray, shape (H, W) or (H, W, C)
        The reference (it sets the log spectrum's floor).
    synthesized : ndarray, shape (h, w) or (h, w, C)
        Any size, the same channels as ``example``.
    nbytes : int, optional
        Bytes needed to store the texture (descriptor, or the example for the
        example-based methods); recorded as given.
    seconds : float, optional
        Synthesis time; recorded as given.
    oracle_structure : float, optional
        The Gaussian oracle's structure distance on this example, the denominator of
        ``structure_ratio``; default: measured here by
        :func:`mi_gabor.comparisons.gaussian_oracle.oracle_structure` at the synthesized
        image's size (4 realisations, about 0.2 CPU-s each at 256^2). Pass it to score
        several images of one example against one estimate.

    Returns
    -------
    metrics : dict of str to float
        ``log_spectrum`` (:func:`log_spectrum_distance`), ``radial_profile``,
        ``angular_profile``, the keys of :func:`mi_gabor.comparisons.fidelity.fidelity_metrics`
        (spectrum TV, radial frequency ratio, anisotropy and orientation differences,
        verbatim-copy and out-of-gamut fractions), ``structure``
        (:func:`mi_gabor.measure.structure_distance`) and ``structure_ratio`` (over the
        oracle's: 1 is the Gaussian oracle, 0 identical band statistics), ``wasserstein1``
        (mean over channels) and
        ``wasserstein1_ch0``... (per channel), ``ciede2000``, ``bytes`` and ``seconds``
        (NaN when not given). Distances: 0 for identical images, larger is worse.

    Raises
    ------
    MiGaborError
        Images with different channels, non-finite values or a side below 16.
    """
    A, B = check_pair(example, synthesized)
    w1 = wasserstein1(A, B)
    out = spectral_distances(A, B)
    out.update(fidelity_metrics(A, B))
    out["structure"] = structure_distance(example, synthesized)
    if oracle_structure is None:
        from .gaussian_oracle import oracle_structure as measure_oracle

        gray = A[..., 0] if A.shape[2] == 1 else A
        oracle_structure = measure_oracle(gray, (B.shape[1], B.shape[0]))["structure"]
    out["structure_ratio"] = (out["structure"] / oracle_structure if oracle_structure > 0
                              else float("nan"))
    out["wasserstein1"] = float(w1.mean())
    out.update({f"wasserstein1_ch{k}": float(v) for k, v in enumerate(w1)})
    out["ciede2000"] = ciede2000(A, B)
    out["bytes"] = float("nan") if nbytes is None else float(nbytes)
    out["seconds"] = float("nan") if seconds is None else float(seconds)
    return out


def references(
    example: np.ndarray, size: tuple[int, int], seed: int = 0,
    oracle_structure: float | None = None,
) -> dict[str, dict[str, float]]:
    """What the metrics give for a perfect spectrum and for no spectrum at all.

    Parameters
    ----------
    example : ndarray, shape (H, W) or (H, W, C)
    size : tuple of int
        ``(width, height)`` of the synthesized textures that will be compared.
    seed : int
        Seed of the random textures.
    oracle_structure : float, optional
        As :func:`compare`'s (the pair's ratio is read against the example's oracle too).

    Returns
    -------
    references : dict
        ``"rpn"``: :func:`compare` (example, random-phase noise of ``size``), the floor
        of the estimator (the true spectrum is the example's); ``"rpn_pair"``: two
        random-phase realizations (seeds ``seed`` and ``seed + 1``) against each
        other; ``"white_noise"``: example against white noise of ``size`` whose pixels
        are drawn from the example's (same colour histogram, flat spectrum), the
        ceiling. Each holds the metrics of :func:`compare` without bytes and seconds.
    """
    A = as_channels(example)
    gray = np.ndim(example) == 2
    rpn0 = random_phase_noise(example, size, seed=seed)
    rpn1 = random_phase_noise(example, size, seed=seed + 1)
    width, height = np.shape(rpn0)[1], np.shape(rpn0)[0]
    pick = np.random.default_rng(seed).integers(A.shape[0] * A.shape[1], size=width * height)
    white = A.reshape(-1, A.shape[2])[pick].reshape(height, width, A.shape[2])
    if gray:
        white = white[..., 0]
    if oracle_structure is None:
        from .gaussian_oracle import oracle_structure as measure_oracle

        oracle_structure = measure_oracle(example, size)["structure"]
    refs = {
        "rpn": compare(example, rpn0, oracle_structure=oracle_structure),
        "rpn_pair": compare(rpn0, rpn1, oracle_structure=oracle_structure),
        "white_noise": compare(example, white, oracle_structure=oracle_structure),
    }
    for r in refs.values():
        del r["bytes"], r["seconds"]
    return refs


def _mean_lab(image: np.ndarray) -> np.ndarray:
    """CIELAB of the mean colour, averaged in XYZ (linear light)."""
    colour = _colour()
    img = np.clip(as_channels(image), 0.0, 1.0)
    if img.shape[2] == 1:
        img = np.repeat(img, 3, axis=2)
    elif img.shape[2] != 3:
        raise MiGaborError(f"ciede2000 needs gray or RGB images, got {img.shape[2]} channels.")
    xyz = colour.sRGB_to_XYZ(img.reshape(-1, 3)).mean(axis=0)
    return colour.XYZ_to_Lab(xyz)


def _delta_e00(lab1: np.ndarray, lab2: np.ndarray) -> float:
    return float(_colour().delta_E(lab1, lab2, method="CIE 2000"))


def _colour():
    """colour-science, imported on first use (it takes about a second to import)."""
    with warnings.catch_warnings():
        # It warns at import that matplotlib, which this project does not use, is absent.
        warnings.simplefilter("ignore")
        import colour
    return colour


