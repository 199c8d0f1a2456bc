"""Metric reports of Figure 3: metrics.csv (data), metrics.md (to read), report.html
(self-contained: its images are embedded, it opens alone, moved or mailed).

Every distance is lower-is-better; so are bytes and seconds. In the Markdown and HTML
tables the best value of each column *per texture* is bold, among the methods (the two
reference rows, the estimator's floor and the ceiling, are shown in italics and never
win).
"""

from __future__ import annotations

import csv
import html
import math
from pathlib import Path
from typing import Any

from mi_gabor.image_io import atomic_write

#: Figure 3's methods, in its column order, and their labels.
METHODS = ("quilting", "tsvq", "ours_paper", "ours", "rpn")
LABELS = {
    "input": "input",
    "quilting": "image quilting [EF01]",
    "tsvq": "TSVQ [WL00]",
    "ours_paper": "ours, paper's analysis",
    "ours": "ours (Gabor noise)",
    "rpn": "random phase [GGM11]",
}

#: (metric key, column title, format)
COLUMNS = [
    ("log_spectrum", "log spectrum", "{:.3f}"),
    ("radial_profile", "radial profile", "{:.3f}"),
    ("angular_profile", "angular profile", "{:.3f}"),
    ("spectrum_tv", "spectrum TV", "{:.3f}"),
    ("radial_frequency_ratio", "radial freq. ratio", "{:.2f}"),
    ("anisotropy_difference", "Δ anisotropy", "{:+.3f}"),
    ("orientation_difference_deg", "Δ orientation °", "{:.1f}"),
    ("structure", "structure", "{:.3f}"),
    ("structure_ratio", "structure ratio", "{:.2f}"),
    ("verbatim_fraction", "copied 8x8", "{:.0%}"),
    ("out_of_gamut_fraction", "out of gamut", "{:.1%}"),
    ("wasserstein1", "W1", "{:.4f}"),
    ("ciede2000", "ΔE00", "{:.2f}"),
    ("bytes", "bytes", "{:.0f}"),
    ("seconds", "seconds", "{:.2f}"),
]
REFERENCES = {
    "rpn_pair": "floor: two random-phase noises",
    "white_noise": "ceiling: histogram-matched white noise",
}


def _rows(results: list[Any]) -> list[dict[str, Any]]:
    rows = []
    for r in results:
        for m in METHODS:
            row = {"texture": r.name, "method": m, "label": LABELS[m], "reference": False}
            row.update(r.metrics[m])
            if m in ("ours", "ours_paper"):
                row["analysis_s"] = r.analysis_s[m]
                row["noises+cosines"] = r.counts[m]
            rows.append(row)
        for key, label in REFERENCES.items():
            row = {"texture": r.name, "method": key, "label": label, "reference": True}
            row.update(r.references[key])
            rows.append(row)
    return rows


def _fmt(value: Any, fmt: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return fmt.format(value)


def _badness(key: str, value: float) -> float:
    """How far a value is from right: 1 for the frequency ratio, 0 for the others."""
    if key == "radial_frequency_ratio":
        return abs(math.log(value)) if value > 0 else math.inf
    if key == "anisotropy_difference":
        return abs(value)
    return value


def _best(rows: list[dict[str, Any]]) -> set[tuple[str, str, str]]:
    """(texture, method, key) of the best value per texture and column."""
    best = set()
    for texture in dict.fromkeys(r["texture"] for r in rows):
        cands = [r for r in rows if r["texture"] == texture and not r["reference"]]
        for key, _, _ in COLUMNS:
            vals = [(_badness(key, r[key]), r["method"]) for r in cands
                    if isinstance(r.get(key), float) and not math.isnan(r[key])]
            if vals:
                low = min(v for v, _ in vals)
                best |= {(texture, m, key) for v, m in vals if v == low}
    return best


def write_tables(results: list[Any], out: str | Path) -> None:
    """Write metrics.csv, metrics.md and report.html into ``out``."""
    out = Path(out)
    rows = _rows(results)
    best = _best(rows)
    # Fixed column order (the table's columns, then the rest by name): same seed, same file.
    known = [c[0] for c in COLUMNS]
    extra = sorted({k for r in rows for k in r} - {"texture", "method", "reference", "label"}
                   - set(known))
    keys = ["texture", "method", "reference", *known, *extra]

    def write_csv(tmp: Path) -> None:
        with open(tmp, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
            w.writeheader()
            for r in rows:
                w.writerow(r)

    atomic_write(out / "metrics.csv", write_csv)
    md = _markdown(rows, best)
    atomic_write(out / "metrics.md", lambda tmp: tmp.write_text(md))
    page = _html(results, rows, best)
    atomic_write(out / "report.html", lambda tmp: tmp.write_text(page))


#: What each column measures (the Markdown and HTML tables say it under the table).
METRICS_NOTE = (
    "Spectral distances compare Welch power spectra (log10: decades); "
    "W1 is the mean per-channel Wasserstein-1 distance of pixel values on [0, 1]; ΔE00 "
    "is CIEDE2000 between mean colours; structure is the distance of the band statistics "
    "a Gaussian field cannot match (kurtosis and magnitude spread of oriented band-pass "
    "responses of the luminance, their correlations across scales and orientations), and "
    "structure ratio the same over the example's Gaussian oracle's (a Gaussian field with "
    "the example's smoothed spectrum and histogram, mean of 4 seeds): 1 is the best a "
    "Gaussian model can expect, 0 the example's statistics; bytes are what each method "
    "must store (the "
    "example for quilting, TSVQ and random phase; the descriptor for ours); seconds "
    "are synthesis times (ours excludes the one-time analysis)."
)


def _markdown(rows: list[dict[str, Any]], best: set) -> str:
    head = "| texture | method | " + " | ".join(t for _, t, _ in COLUMNS) + " |"
    lines = [
        "# Figure 3: metrics",
        "",
        "Lower is better in every column. **Bold**: best method for that texture. *Italic* "
        "rows are references on the same example, not methods: two random-phase noises "
        "(the spectral estimator's floor) and white noise with the example's histogram "
        "(the ceiling). " + METRICS_NOTE,
        "",
        head,
        "|" + "---|" * (len(COLUMNS) + 2),
    ]
    for r in rows:
        cells = []
        for key, _, fmt in COLUMNS:
            text = _fmt(r.get(key), fmt)
            if (r["texture"], r["method"], key) in best:
                text = f"**{text}**"
            cells.append(text)
        label = f"*{r['label']}*" if r["reference"] else r["label"]
        lines.append(f"| {r['texture']} | {label} | " + " | ".join(cells) + " |")
    lines += ["", "Analysis of each example (ours, one time): ", ""]
    for r in rows:
        if r["method"] in ("ours", "ours_paper"):
            lines.append(f"- {r['texture']} ({r['label']}): {r['analysis_s']:.2f} s, "
                         f"noises+cosines per channel {r['noises+cosines']}")
    return "\n".join(lines) + "\n"


def _data_uri(image: Any) -> str:
    """A PNG data URI of an image in [0, 1] (so the page needs no other file)."""
    import base64

    import imageio.v3 as iio
    import numpy as np

    data = (np.clip(np.asarray(image, dtype=np.float64), 0, 1) * 255.0 + 0.5).astype(np.uint8)
    png = iio.imwrite("<bytes>", data, extension=".png")
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


#: The sentence under the metrics table that says what the reference rows mean.
REFERENCE_NOTE = (
    "The floor row compares two independent random-phase noises of the example with each "
    "other: two textures with the same spectrum and colours, so its values are what the "
    "estimators measure for a perfect result at this size; the ceiling row is white noise "
    "with the example's histogram, the right colours and no structure at all, so a method "
    "at or above it has not reproduced the texture."
)


def _html(results: list[Any], rows: list[dict[str, Any]], best: set) -> str:
    """A self-contained page: every image is embedded as a data URI."""
    e = html.escape
    parts = [
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>"
        "<title>Figure 3 report</title>",
        "<style>body{font-family:sans-serif;margin:2em;max-width:90em}"
        "td,th{padding:2px 8px;text-align:right}td:first-child,td:nth-child(2),"
        "th:first-child,th:nth-child(2){text-align:left}.ref{font-style:italic;color:#555}"
        "figure{display:inline-block;margin:4px 6px;vertical-align:top}"
        "figcaption{font-size:0.85em;text-align:center;max-width:16em}"
        "img{image-rendering:pixelated;border:1px solid #ccc;display:block}"
        "caption{caption-side:bottom;text-align:left;padding-top:0.5em;font-size:0.9em}"
        "</style></head><body>",
        "<h1>Figure 3: noisy textures by example</h1>",
        "<p>Each row is one example texture; each column a method. All images are shown at "
        "the same scale, one example pixel per screen pixel (1:1), so a small input sits "
        "beside larger syntheses of the same texture.</p>",
        "<h2>Metrics</h2>",
        "<table><caption>Every column is lower-is-better; <b>bold</b>: the best method per "
        f"texture; <i>italic</i>: the two references. {e(REFERENCE_NOTE)} "
        f"{e(METRICS_NOTE)}</caption>",
        "<tr><th>texture</th><th>method</th>",
    ]
    parts += [f"<th>{e(t)}</th>" for _, t, _ in COLUMNS]
    parts.append("</tr>")
    for r in rows:
        cls = " class='ref'" if r["reference"] else ""
        parts.append(f"<tr{cls}><td>{e(r['texture'])}</td><td>{e(r['label'])}</td>")
        for key, _, fmt in COLUMNS:
            text = e(_fmt(r.get(key), fmt))
            if (r["texture"], r["method"], key) in best:
                text = f"<b>{text}</b>"
            parts.append(f"<td>{text}</td>")
        parts.append("</tr>")
    parts.append("</table><h2>Images</h2>")
    for r in results:
        parts.append(f"<h3>{e(r.name.replace('_', ' '))}</h3><div>")
        for m in ("input", *METHODS):
            img = r.example if m == "input" else r.images[m]
            h, w = img.shape[:2]
            label = f"{LABELS[m]}, {w}x{h} px, 1:1"
            parts.append(f"<figure><img src='{_data_uri(img)}' width='{w}' height='{h}' "
                         f"alt='{e(r.name)}: {e(LABELS[m])}'>"
                         f"<figcaption>{e(label)}</figcaption></figure>")
        parts.append("</div>")
    parts.append("</body></html>")
    return "\n".join(parts)
