"""``mi-gabor bench --structure``: the structure distance of every method (issue 17's table).

On the bundled examples and the unseen crops of :mod:`mi_gabor.comparisons.unseen`, at
256^2 and seeds ``SEEDS`` (every method is random; ours is analysed once, synthesized per
seed), each method's structure distance (:func:`mi_gabor.measure.structure_distance`,
mean over the seeds), its ``structure_ratio`` (over the Gaussian oracle's mean on the
same example), its log-spectrum distance and spectrum TV (means) and its share of 8 x 8
patches copied from the example (max over the seeds). The methods (``METHODS``):

- ``rpn_hist``: random-phase noise of the example, then the example's exact histogram per
  PCA channel (:func:`mi_gabor.comparisons.gaussian_oracle.exact_histogram`): the Gaussian
  ceiling with the example's periodogram;
- ``oracle``: the stationary Gaussian oracle with H
  (:func:`mi_gabor.comparisons.gaussian_oracle.oracle_structure`'s, the ratio's
  denominator: its ratio is 1 on average, and the spread of its seeds is the noise of the
  denominator, printed as ``oracle_rel_std``);
- ``spectral`` and ``sampled``: ours, the default analysis and ``--method sampled``;
  ``gaussian``: the default analysis without its lines layers (``lines=False``, a
  Gaussian field through H: the spectral method before issue 17's kind);
- ``tsvq`` and ``quilting``: the example-based baselines (they copy).

An example where the oracle's distance is at least ``OFF`` times quilting's is one where
the oracle is *measurably off* (quilting copies, so it shows what is reachable): the table
names them.
"""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

#: Seeds of every random method.
SEEDS = (0, 1, 2, 3)
#: Methods, in the table's order.
METHODS = ("rpn_hist", "oracle", "gaussian", "spectral", "sampled", "tsvq", "quilting")
#: The oracle is measurably off where its distance is at least this times quilting's.
OFF = 2.0


def texture_names() -> list[str]:
    """The bundled examples, then the unseen crops."""
    from mi_gabor import scenes
    from mi_gabor.comparisons.unseen import CROPS

    return [p.stem for p in scenes.examples()] + list(CROPS)


def load_example(name: str) -> np.ndarray:
    """A bundled example or an unseen crop, by name."""
    from mi_gabor import scenes
    from mi_gabor.comparisons.unseen import CROPS, unseen_example
    from mi_gabor.image_io import read_image

    if name in CROPS:
        return unseen_example(name)
    return read_image(scenes.example(name), min_size=16)


def _generators(example: np.ndarray, size: int) -> dict[str, Callable[[int], np.ndarray]]:
    """Per method, ``seed -> image`` (ours analysed here, once)."""
    from mi_gabor.analysis import analyze
    from mi_gabor.comparisons.baselines import run_baseline
    from mi_gabor.comparisons.gaussian_oracle import (
        STRUCTURE_ORACLE,
        exact_histogram,
        gaussian_oracle,
    )
    from mi_gabor.comparisons.random_phase import random_phase_noise
    from mi_gabor.texture import synthesize

    shape = (size, size)

    def ours(method: str, **options: Any) -> Callable[[int], np.ndarray]:
        desc = analyze(example, method=method, seed=0, **options)

        def make(seed: int) -> np.ndarray:
            img = np.clip(synthesize(desc, size, size, seed=seed), 0.0, 1.0)
            return img[..., 0] if example.ndim == 2 else img
        return make

    return {
        "rpn_hist": lambda s: exact_histogram(random_phase_noise(example, shape, s), example),
        "oracle": lambda s: gaussian_oracle(example, shape, s, **STRUCTURE_ORACLE),
        "gaussian": ours("spectral", lines=False),
        "spectral": ours("spectral"),
        "sampled": ours("sampled"),
        "tsvq": lambda s: run_baseline("tsvq", example, shape, seed=s),
        "quilting": lambda s: run_baseline("quilting", example, shape, seed=s),
    }


def measure_texture(name: str, size: int = 256,
                    seeds: tuple[int, ...] = SEEDS) -> dict[str, Any]:
    """Every method on one example: per method the means (``structure``, ``log_spectrum``,
    ``spectrum_tv``), ``structure_seeds``, ``verbatim_max`` and ``structure_ratio``."""
    from mi_gabor.comparisons.fidelity import spectrum_tv, verbatim_fraction
    from mi_gabor.measure import band_statistics, spectral_distances, structure_distance

    example = load_example(name)
    ref = band_statistics(example)
    row: dict[str, Any] = {"name": name, "size": list(example.shape[:2])}
    t0 = time.process_time()
    for method, make in _generators(example, size).items():
        d, logs, tvs, copies = [], [], [], []
        for seed in seeds:
            img = make(seed)
            d.append(structure_distance(ref, img))
            logs.append(spectral_distances(example, img)["log_spectrum"])
            tvs.append(spectrum_tv(example, img))
            copies.append(verbatim_fraction(example, np.clip(img, 0.0, 1.0)))
        row[method] = {"structure": float(np.mean(d)), "structure_seeds": d,
                       "log_spectrum": float(np.mean(logs)), "spectrum_tv": float(np.mean(tvs)),
                       "verbatim_max": float(max(copies))}
    oracle = row["oracle"]["structure"]
    for method in METHODS:
        row[method]["structure_ratio"] = row[method]["structure"] / oracle
    row["oracle_rel_std"] = float(np.std(row["oracle"]["structure_seeds"], ddof=1) / oracle)
    row["oracle_off"] = oracle >= OFF * row["quilting"]["structure"]
    row["cpu_s"] = time.process_time() - t0
    return row


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Medians over the textures per method, and where the oracle is measurably off."""
    out: dict[str, Any] = {}
    for m in METHODS:
        out[m] = {k: statistics.median(r[m][k] for r in rows)
                  for k in ("structure", "structure_ratio", "log_spectrum", "spectrum_tv")}
        out[m]["verbatim_max"] = max(r[m]["verbatim_max"] for r in rows)
    off = [r["name"] for r in rows if r["oracle_off"]]
    out["oracle_off"] = off
    for m in ("spectral", "gaussian"):
        out[f"{m}_ratio_where_off"] = {r["name"]: r[m]["structure_ratio"]
                                       for r in rows if r["oracle_off"]}
        out[m]["median_ratio_where_off"] = statistics.median(
            out[f"{m}_ratio_where_off"].values()) if off else None
    return out


def run_bench_structure(as_json: bool = False, size: int = 256,
                        names: list[str] | None = None,
                        seeds: tuple[int, ...] = SEEDS) -> dict[str, Any]:
    """Measure every texture, print the table (or JSON) and return it."""
    names = names or texture_names()
    rows = [measure_texture(n, size, seeds) for n in names]
    result = {"size": size, "seeds": list(seeds), "rows": rows, "summary": summary(rows)}
    if as_json:
        print(json.dumps(result, indent=1, default=float))
    else:
        _print(result)
    return result


def _print(result: dict[str, Any]) -> None:
    print(f"structure distance / structure_ratio at {result['size']}^2, means over seeds "
          f"{result['seeds']} (ratio: over the Gaussian oracle's mean; * oracle measurably "
          f"off: >= {OFF:g}x quilting's)")
    print(f"{'texture':14s} " + " ".join(f"{m:>12s}" for m in METHODS) + "  oracle sd")
    for r in result["rows"]:
        star = "*" if r["oracle_off"] else " "
        print(f"{r['name'] + star:14s} " + " ".join(
            f"{r[m]['structure']:.3f}/{r[m]['structure_ratio']:.2f}".rjust(12)
            for m in METHODS) + f"  {r['oracle_rel_std']:8.1%}")
    s = result["summary"]
    print(f"\n{'method':10s} {'structure':>9s} {'ratio':>6s} {'log spec':>8s} {'TV':>6s} "
          f"{'copied max':>10s}  (medians over {len(result['rows'])} textures)")
    for m in METHODS:
        v = s[m]
        print(f"{m:10s} {v['structure']:9.3f} {v['structure_ratio']:6.2f} "
              f"{v['log_spectrum']:8.3f} {v['spectrum_tv']:6.3f} {v['verbatim_max']:10.1%}")
    print(f"oracle measurably off on {len(s['oracle_off'])}: {', '.join(s['oracle_off'])}")
