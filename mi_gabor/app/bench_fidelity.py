"""``mi-gabor bench --fidelity``: the fidelity targets of the analysis, measured.

On every bundled example (the six of Figure 3 among them), at 256^2 and seed 0: the
default (``spectral``), the ``paper`` and the ``sampled`` analysis, each synthesized
through the evaluator, against random-phase noise of the example (the model's ceiling: a
Gaussian field with the example's exact spectrum), with the metrics of
:func:`mi_gabor.comparisons.metrics.compare`. Printed per texture, then the targets (for
``spectral``, and the same targets for ``sampled``, ``targets_sampled``):

- median log-spectrum distance and spectrum TV within 10 % of random phase's; ours at
  or below random phase on log-spectrum distance on at least 4 of the 6 Figure 3
  textures;
- per texture: mean radial frequency within 10 % of the example's, structure-tensor
  anisotropy within 0.05, dominant orientation within 5 degrees (only judged where the
  example's anisotropy is at least ``ORIENTED``: a round texture has no orientation),
  out-of-gamut fraction <= 1 %, no 8 x 8 patch copied, W1 and Delta E00 no worse than
  the paper method's (within ``SAME`` of it: two seeds of one descriptor differ that
  much), the evaluator's bytes at most twice the paper's, and impulse-point pairs per
  lookup (the kernel's sub-cells x impulses, summed over the noises) no more than the paper's;
- analysis CPU seconds per example (``time.process_time``, this process; the first
  analysis also pays the evaluator's compilation).

Structure (issue 17): every method's ``structure`` distance and ``structure_ratio``
(:func:`mi_gabor.measure.structure_distance`, over the Gaussian oracle's mean distance
on the example, ``oracle_structure``: seeds ``ORACLE_SEEDS``, with their spread); for
``spectral`` also the mean over those seeds (``spectral_seeds``) and for image quilting
(``quilting_structure``, the same seeds: quilting copies, so it shows what is reachable).
The structure targets (``targets["structure"]``, for ``spectral``'s seed means): median
ratio <= ``STRUCTURE_MEDIAN``; on each example where the oracle is measurably off (its
distance at least ``OFF`` times quilting's) ratio <= ``STRUCTURE_OFF``; elsewhere no
worse than the oracle (ratio <= 1 plus twice the standard error of the oracle's mean).

Beside random phase, the stationary Gaussian oracle
(:mod:`mi_gabor.comparisons.gaussian_oracle`): the best any stationary model of the
analysis's family (independent PCA channels with a smooth expected spectrum, through a
histogram map) can score, since random phase copies the example's periodogram with its
estimation noise. Its log-spectrum distance and TV are means over ``ORACLE_SEEDS``
(random phase's over the same seeds beside them), for each of ``ORACLES``.
"""

from __future__ import annotations

import json
import statistics
import time
from typing import Any

import numpy as np

#: Examples whose anisotropy is below this have no orientation to judge.
ORIENTED = 0.1
#: W1 and Delta E00 count as "no worse" within this factor of the paper's (plus a floor).
SAME = 1.25
SAME_FLOOR = {"wasserstein1": 0.001, "ciede2000": 0.25}


def impulse_pairs(descriptor: Any, dim: int = 2) -> int:
    """Impulse-point pairs a lookup evaluates on average with today's kernel
    (:func:`mi_gabor.noise.pairs_per_lookup`: 6.25 N per noise in 2D), over all noises
    (a sampled-spectrum channel's noise counts as one, a lines layer's field noises as
    noises)."""
    from mi_gabor.noise import pairs_per_lookup

    counts = [n.impulses_per_cell for c in descriptor.channels for n in c.noises]
    counts += [c.spectrum.impulses_per_cell for c in descriptor.channels
               if c.spectrum is not None]
    # format-4 layers that sum Gabor noises (a lines layer's field)
    counts += [n.impulses_per_cell for c in descriptor.channels for layer in c.layers
               for n in getattr(layer, "noises", ())]
    return round(sum(pairs_per_lookup(n, dim) for n in counts))

#: Structure targets: the median ratio, the ratio where the oracle is measurably off (its
#: distance >= OFF x quilting's).
STRUCTURE_MEDIAN = 0.5
STRUCTURE_OFF = 0.6
OFF = 2.0

#: Seeds of the oracle's (and random phase's) realisations, averaged.
ORACLE_SEEDS = (0, 1, 2, 3)
#: The oracles scored: the periodogram smoothed as the analysis smooths it (1.5 bins)
#: with the example's histogram per PCA channel (the model's family, H included), and
#: the best of a sweep (0, 0.75, 1.5, 3 bins, with and without the histogram): 0.75
#: bins, a Gaussian field.
ORACLES = {"oracle": {"smoothing": 1.5, "histogram": True},
           "oracle_075": {"smoothing": 0.75, "histogram": False}}

#: Analysis methods measured (the first is "ours" in the targets); ``sampled`` is the
#: sampled-frequency noise (mi_gabor.analysis.sampled_spectrum), a row for comparison;
#: ``gaussian`` the default analysis without its lines layers (``lines=False``: the
#: spectral method before issue 17's kind, a Gaussian field through H).
METHODS = ("spectral", "paper", "sampled", "gaussian")
#: The analysis options of each method.
ANALYSES = {"spectral": {}, "paper": {"method": "paper"}, "sampled": {"method": "sampled"},
            "gaussian": {"lines": False}}
#: Methods also scored over ORACLE_SEEDS (``<method>_seeds``).
SEEDED = ("spectral", "gaussian")


def measure_texture(name: str, size: int = 256, seed: int = 0) -> dict[str, Any]:
    """Both methods and random phase on one bundled example."""
    from mi_gabor import scenes
    from mi_gabor.analysis import analyze
    from mi_gabor.comparisons.gaussian_oracle import oracle_structure
    from mi_gabor.comparisons.metrics import compare
    from mi_gabor.comparisons.random_phase import random_phase_noise
    from mi_gabor.image_io import read_image
    from mi_gabor.texture import synthesize

    example = read_image(scenes.example(name), min_size=16)
    row: dict[str, Any] = {"name": name, "size": list(example.shape[:2])}
    row["oracle_structure"] = oracle_structure(example, (size, size), ORACLE_SEEDS)
    ref = row["oracle_structure"]["structure"]
    for method in METHODS:
        t0 = time.process_time()
        desc = analyze(example, seed=seed, name=name, **ANALYSES[method])
        cpu = time.process_time() - t0
        img = np.clip(synthesize(desc, size, size, seed=seed), 0.0, 1.0)
        if example.ndim == 2:
            img = img[..., 0]
        m = compare(example, img, nbytes=desc.nbytes()["total"], oracle_structure=ref)
        m["analysis_cpu_s"] = cpu
        m["impulse_pairs"] = impulse_pairs(desc)
        m["noises"] = desc.n_noises()
        m["lines"] = desc.n_layers().get("lines", 0)
        row[method] = m
        if method in SEEDED:
            row[method + "_seeds"] = _seed_scores(
                example, [np.clip(synthesize(desc, size, size, seed=s), 0.0, 1.0)
                          for s in ORACLE_SEEDS])
    row["rpn"] = compare(example, random_phase_noise(example, (size, size), seed=seed),
                         oracle_structure=ref)
    row["quilting_structure"] = _quilting_structure(example, size)
    row.update(oracle_rows(example, size))
    return row


def oracle_rows(example: np.ndarray, size: int = 256,
                seeds: tuple[int, ...] = ORACLE_SEEDS) -> dict[str, dict[str, Any]]:
    """The oracles' and random phase's spectral scores, means over ``seeds``."""
    from mi_gabor.comparisons.gaussian_oracle import oracle_scores
    from mi_gabor.comparisons.random_phase import random_phase_noise

    out = {k: oracle_scores(example, (size, size), seeds, **o) for k, o in ORACLES.items()}
    out["rpn_seeds"] = _seed_scores(
        example, [random_phase_noise(example, (size, size), seed=s) for s in seeds])
    return out


def _quilting_structure(example: np.ndarray, size: int,
                        seeds: tuple[int, ...] = ORACLE_SEEDS) -> float:
    """Image quilting's mean structure distance over ``seeds``."""
    from mi_gabor.comparisons.baselines import run_baseline
    from mi_gabor.measure import band_statistics, structure_distance

    ref = band_statistics(example)
    return float(np.mean([structure_distance(ref, run_baseline("quilting", example,
                                                                (size, size), seed=s))
                          for s in seeds]))


def structure_targets(rows: list[dict[str, Any]], key: str = "spectral_seeds"
                      ) -> dict[str, Any]:
    """Issue 17's structure targets for the seed means under ``key``."""
    per, off = {}, []
    for r in rows:
        o = r["oracle_structure"]
        ratio = r[key]["structure"] / o["structure"]
        sem = o["structure_std"] / np.sqrt(len(o["structure_seeds"])) / o["structure"]
        is_off = o["structure"] >= OFF * r["quilting_structure"]
        off += [r["name"]] if is_off else []
        per[r["name"]] = {"ratio": ratio, "oracle_off": is_off,
                          "met": ratio <= (STRUCTURE_OFF if is_off else 1.0 + 2.0 * sem)}
    median = statistics.median(p["ratio"] for p in per.values())
    return {"median_ratio": median, "median_met": median <= STRUCTURE_MEDIAN,
            "oracle_off": off, "per_texture": per,
            "met": median <= STRUCTURE_MEDIAN and all(p["met"] for p in per.values())}


def _seed_scores(example: np.ndarray, images: list[np.ndarray]) -> dict[str, float]:
    """Mean log-spectrum distance, TV and structure distance of several realisations to
    the example."""
    from mi_gabor.comparisons.fidelity import spectrum_tv
    from mi_gabor.measure import band_statistics, spectral_distances, structure_distance

    if example.ndim == 2:
        images = [z[..., 0] if z.ndim == 3 else z for z in images]
    ref = band_statistics(example)
    return {"log_spectrum": float(np.mean([spectral_distances(example, z)["log_spectrum"]
                                           for z in images])),
            "spectrum_tv": float(np.mean([spectrum_tv(example, z) for z in images])),
            "structure": float(np.mean([structure_distance(ref, z) for z in images]))}


def targets(rows: list[dict[str, Any]], figure3: tuple[str, ...],
            method: str = "spectral") -> dict[str, Any]:
    """Which targets hold, overall and per texture, for ``method``'s descriptors."""
    ours = {r["name"]: r[method] for r in rows}
    paper = {r["name"]: r["paper"] for r in rows}
    rpn = {r["name"]: r["rpn"] for r in rows}
    med = {k: (statistics.median(o[k] for o in ours.values()),
               statistics.median(p[k] for p in rpn.values()))
           for k in ("log_spectrum", "spectrum_tv")}
    f3 = [n for n in figure3 if n in ours]
    at_or_below = [n for n in f3 if ours[n]["log_spectrum"] <= rpn[n]["log_spectrum"]]
    per: dict[str, dict[str, bool]] = {}
    for r in rows:
        n, o, p = r["name"], ours[r["name"]], paper[r["name"]]
        checks = {
            "radial_frequency": abs(o["radial_frequency_ratio"] - 1.0) <= 0.1,
            "anisotropy": abs(o["anisotropy_difference"]) <= 0.05,
            "orientation": (r.get("example_anisotropy", 1.0) < ORIENTED
                            or o["orientation_difference_deg"] <= 5.0),
            "out_of_gamut": o["out_of_gamut_fraction"] <= 0.01,
            "verbatim": o["verbatim_fraction"] == 0.0,
            "bytes": o["bytes"] <= 2 * p["bytes"],
            "cost": o["impulse_pairs"] <= p["impulse_pairs"],
        }
        for k, floor in SAME_FLOOR.items():
            checks[k] = o[k] <= max(SAME * p[k], p[k] + floor)
        per[n] = checks
    ceilings = {k: {m: statistics.median(r[k][m] for r in rows if k in r)
                    for m in ("log_spectrum", "spectrum_tv")}
                for k in ("spectral_seeds", *ORACLES, "rpn_seeds") if all(k in r for r in rows)}
    return {
        "median_log_spectrum": {"ours": med["log_spectrum"][0], "rpn": med["log_spectrum"][1],
                                "met": med["log_spectrum"][0] <= 1.1 * med["log_spectrum"][1]},
        "median_spectrum_tv": {"ours": med["spectrum_tv"][0], "rpn": med["spectrum_tv"][1],
                               "met": med["spectrum_tv"][0] <= 1.1 * med["spectrum_tv"][1]},
        "ceilings": ceilings,
        "figure3_at_or_below_rpn": {"textures": at_or_below, "met": len(at_or_below) >= 4},
        "per_texture": per,
        **({"structure": structure_targets(rows, method + "_seeds")}
           if all(method + "_seeds" in r for r in rows) else {}),
    }


def lines_against_gaussian(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The default analysis against itself without lines layers (``gaussian``): medians
    over the seeds' means of the log-spectrum distance and TV, and their ratios (issue
    17: at most 1.05), the structure ratios, and which examples got a lines layer."""
    out: dict[str, Any] = {}
    for m in ("log_spectrum", "spectrum_tv", "structure"):
        a = statistics.median(r["spectral_seeds"][m] for r in rows)
        b = statistics.median(r["gaussian_seeds"][m] for r in rows)
        out[m] = {"spectral": a, "gaussian": b, "ratio": a / b}
    out["with_lines"] = [r["name"] for r in rows if r["spectral"].get("lines", 0)]
    return out


def run_bench_fidelity(as_json: bool = False, size: int = 256, seed: int = 0,
                       names: list[str] | None = None) -> dict[str, Any]:
    """Measure every bundled example, print the table and the targets."""
    from mi_gabor import scenes
    from mi_gabor.comparisons.fidelity import structure
    from mi_gabor.comparisons.figure3 import FIGURE3_EXAMPLES
    from mi_gabor.image_io import read_image

    names = names or [p.stem for p in scenes.examples()]
    rows = []
    for n in names:
        row = measure_texture(n, size, seed)
        row["example_anisotropy"] = structure(read_image(scenes.example(n), min_size=16))[0]
        rows.append(row)
    result = {"size": size, "seed": seed, "rows": rows,
              "targets": targets(rows, FIGURE3_EXAMPLES),
              "targets_sampled": targets(rows, FIGURE3_EXAMPLES, "sampled"),
              "lines_against_gaussian": lines_against_gaussian(rows)}
    if as_json:
        print(json.dumps(result, indent=1, default=float))
    else:
        _print(result, FIGURE3_EXAMPLES)
    return result


def _print(result: dict[str, Any], figure3: tuple[str, ...]) -> None:
    cols = [("log_spectrum", "logS", "{:.3f}"), ("spectrum_tv", "TV", "{:.3f}"),
            ("radial_frequency_ratio", "rad", "{:.2f}"),
            ("anisotropy_difference", "dAn", "{:+.3f}"),
            ("orientation_difference_deg", "dOr", "{:.1f}"),
            ("out_of_gamut_fraction", "gamut", "{:.3f}"), ("verbatim_fraction", "copy", "{:.2f}"),
            ("structure", "struct", "{:.3f}"), ("structure_ratio", "sRatio", "{:.2f}"),
            ("wasserstein1", "W1", "{:.4f}"), ("ciede2000", "dE00", "{:.2f}")]
    print(f"fidelity at {result['size']}^2, seed {result['seed']} "
          "(ours = spectral, paper = --method paper, gaussian = ours without lines layers, "
          "rpn = random phase)")
    head = f"{'texture':14s} {'method':8s} " + " ".join(f"{t:>7s}" for _, t, _ in cols)
    print(head + f" {'bytes':>6s} {'pairs':>5s} {'cpu s':>6s}")
    for r in result["rows"]:
        star = "*" if r["name"] in figure3 else " "
        for method in (*METHODS, "rpn"):
            m = r[method]
            vals = " ".join(f"{f.format(m[k]):>7s}" for k, _, f in cols)
            extra = ""
            if method != "rpn":
                extra = f" {m['bytes']:6.0f} {m['impulse_pairs']:5d} {m['analysis_cpu_s']:6.2f}"
            label = r["name"] + star if method == "spectral" else ""
            print(f"{label:14s} {method:8s} {vals}{extra}")
    t = result["targets"]
    print("* Figure 3 texture")
    for k in ("median_log_spectrum", "median_spectrum_tv"):
        v = t[k]
        print(f"{k}: ours {v['ours']:.3f}, random phase {v['rpn']:.3f} (target <= 1.1x): "
              f"{'met' if v['met'] else 'NOT met'}")
    key = {"median_log_spectrum": "log_spectrum", "median_spectrum_tv": "spectrum_tv"}
    for k, v in t["ceilings"].items():
        print(f"{k} (mean of seeds {list(ORACLE_SEEDS)}): median log spectrum "
              f"{v['log_spectrum']:.3f}, median TV {v['spectrum_tv']:.3f}")
    print(f"{'per texture':14s} " + " ".join(f"{k:>13s}" for k in t["ceilings"])
          + "  (log spectrum/TV, means over the seeds)")
    for r in result["rows"]:
        print(f"{r['name']:14s} " + " ".join(
            f"{r[k]['log_spectrum']:6.3f}/{r[k]['spectrum_tv']:.3f}" for k in t["ceilings"]))
    for method in METHODS[1:]:
        meds = [statistics.median(r[method][m] for r in result["rows"]) for m in key.values()]
        print(f"--method {method}: median log spectrum {meds[0]:.3f}, median TV {meds[1]:.3f}")
    st = t["structure"]
    print(f"structure (issue 17), spectral, means of seeds {list(ORACLE_SEEDS)}: median ratio "
          f"{st['median_ratio']:.2f} (target <= {STRUCTURE_MEDIAN}): "
          f"{'met' if st['median_met'] else 'NOT met'}; oracle measurably off (>= {OFF:g}x "
          f"quilting's) on {', '.join(st['oracle_off']) or 'none'}")
    print(f"{'':14s} {'ratio':>6s} {'oracle':>7s} {'+-sd':>6s} {'quilting':>8s} {'off':>4s} met")
    for r in result["rows"]:
        p, o = st["per_texture"][r["name"]], r["oracle_structure"]
        print(f"{r['name']:14s} {p['ratio']:6.2f} {o['structure']:7.3f} "
              f"{o['structure_std']:6.3f} {r['quilting_structure']:8.3f} "
              f"{'yes' if p['oracle_off'] else '':>4s} {'yes' if p['met'] else 'NO'}")
    lg = result.get("lines_against_gaussian")
    if lg:
        print("lines layers (issue 17), spectral against gaussian (lines off), medians of "
              "the seeds' means: " + ", ".join(
                  f"{k} {v['spectral']:.4f} / {v['gaussian']:.4f} = {v['ratio']:.3f}"
                  for k, v in lg.items() if k != "with_lines")
              + f" (spectrum target <= 1.05); with lines: {', '.join(lg['with_lines']) or 'none'}")
    f3 = t["figure3_at_or_below_rpn"]
    print(f"Figure 3 textures at or below random phase on log spectrum: "
          f"{len(f3['textures'])} of 6 {f3['textures']} (target >= 4): "
          f"{'met' if f3['met'] else 'NOT met'}")
    for tt, title in ((t, "per texture"), (result["targets_sampled"], "sampled")):
        keys = list(next(iter(tt["per_texture"].values())))
        print(f"{title:14s} " + " ".join(f"{k[:10]:>10s}" for k in keys))
        for n, checks in tt["per_texture"].items():
            print(f"{n:14s} " + " ".join(f"{'yes' if checks[k] else 'NO':>10s}" for k in keys))
    ts = result["targets_sampled"]
    print(f"sampled, Figure 3 textures at or below random phase on log spectrum: "
          f"{len(ts['figure3_at_or_below_rpn']['textures'])} of 6 "
          f"{ts['figure3_at_or_below_rpn']['textures']}")
