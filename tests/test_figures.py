"""The figures and the comparison commands, end to end on tiny inputs."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from mi_gabor import scenes as bundled
from mi_gabor.app.cli import main
from mi_gabor.image_io import read_image, write_image

EXAMPLES = bundled.root() / "examples"


@pytest.fixture
def tiny_examples(tmp_path):
    folder = tmp_path / "examples"
    folder.mkdir()
    write_image(folder / "granite.png", read_image(EXAMPLES / "granite.png")[:40, :40])
    write_image(folder / "wood.png", read_image(EXAMPLES / "wood.png")[:32, :32])
    return folder


def test_figure3_end_to_end(tiny_examples, tmp_path):
    from mi_gabor.comparisons.figure3 import METHODS, run_figure3

    out = tmp_path / "fig3"
    results = run_figure3(out, examples=tiny_examples, size=48, seed=2, fast=True)
    assert [r.name for r in results] == ["granite", "wood"]  # the paper's order
    for name in ("figure3.png", "metrics.csv", "metrics.md", "report.html"):
        assert (out / name).is_file()
    fig = read_image(out / "figure3.png")
    assert fig.shape[0] > 2 * 48 and fig.shape[1] > 5 * 48
    rows = list(csv.DictReader(open(out / "metrics.csv")))
    assert len(rows) == 2 * (len(METHODS) + 2)
    assert {r["method"] for r in rows} == set(METHODS) | {"rpn_pair", "white_noise"}
    for r in rows:
        assert float(r["log_spectrum"]) >= 0
    md = (out / "metrics.md").read_text()
    table = [ln for ln in md.splitlines() if ln.startswith("| granite") or ln.startswith("| wood")]
    assert len(table) == len(rows)
    assert md.count("**") >= 2 * 2 * 5  # a best value per column and texture
    html = (out / "report.html").read_text()
    # self-contained: every image embedded, none linked (the files are still written)
    assert "images/" not in html and "figure3.png" not in html
    assert html.count("<img src='data:image/png;base64,") == len(results) * (1 + len(METHODS))
    assert html.count("<figcaption>") == len(results) * (1 + len(METHODS))
    assert "floor row" in html and "ceiling row" in html
    for r in results:
        for m in ("input", *METHODS):
            assert (out / "images" / f"{r.name}_{m}.png").is_file()
        h, w = r.example.shape[:2]
        assert f"input, {w}x{h} px, 1:1" in html
    # Gray examples stay gray, colour ones stay colour, for every method.
    assert read_image(out / "images" / "granite_ours.png").ndim == 2
    assert read_image(out / "images" / "wood_ours.png").ndim == 3
    # The same seed gives the same images.
    again = tmp_path / "again"
    run_figure3(again, examples=tiny_examples, size=48, seed=2, fast=True)
    for p in sorted((out / "images").glob("*.png")):
        assert np.array_equal(read_image(p), read_image(again / "images" / p.name)), p.name


def test_figure1_shows_the_spectra(tmp_path, capsys):
    assert main(["figure", "1", "--out", str(tmp_path), "--size", "64"]) == 0
    img = read_image(tmp_path / "figure1.png")
    assert img.shape[1] > 4 * 64 and img.shape[0] > 2 * 64
    assert img.std() > 0.1  # spectra and noises, not a blank page


def test_log_spectrum_image_finds_a_cosine():
    from mi_gabor.measure import log_spectrum_image

    x = np.arange(64)
    img = np.cos(2 * np.pi * 8 * x / 64)[None, :] * np.ones((64, 1))
    spec = log_spectrum_image(img)
    i, j = np.unravel_index(np.argmax(spec), spec.shape)
    assert i == 32 and abs(j - 32) == 8


def test_baseline_and_metrics_commands(tmp_path, capsys):
    ex = EXAMPLES / "wood.png"
    for method in ("quilting", "tsvq", "rpn"):
        out = tmp_path / f"{method}.png"
        assert main(["baseline", method, str(ex), "-o", str(out), "--size", "64", "48"]) == 0
        assert read_image(out).shape == (48, 64, 3)
    capsys.readouterr()
    assert main(["metrics", str(ex), str(tmp_path / "rpn.png"), "--json"]) == 0

    def strict(name):
        raise ValueError(f"{name} is not JSON")

    m = json.loads(capsys.readouterr().out, parse_constant=strict)
    for key in ("log_spectrum", "radial_profile", "angular_profile", "wasserstein1", "ciede2000",
                "structure", "structure_ratio"):
        assert key in m and m[key] >= 0
    assert main(["metrics", str(ex), str(ex), "--json"]) == 0
    same = json.loads(capsys.readouterr().out)
    assert same["log_spectrum"] == pytest.approx(0, abs=1e-9)
    assert same["structure"] == same["structure_ratio"] == 0.0


def test_comparison_errors_are_one_line(tmp_path, capsys):
    gray = EXAMPLES / "granite.png"
    rc = main(["metrics", str(gray), str(EXAMPLES / "wood.png")])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and len(err.splitlines()) == 1 and "gray" in err
    rc = main(["baseline", "quilting", str(tmp_path / "none.png"), "-o", str(tmp_path / "o.png")])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and "no such image file" in err and not (tmp_path / "o.png").exists()
    rc = main(["figure", "3", "--examples", str(tmp_path / "nowhere"), "--out", str(tmp_path)])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and "no such folder" in err


def test_montage_captions_wrap_inside_their_cells():
    from mi_gabor.comparisons.montage import LABEL_H, PAD, ROW_LABEL_W, Cell, montage

    long = "a caption much longer than its small cell is wide, in several words"
    img = montage([[Cell(np.full((64, 64), 0.5), long) for _ in range(3)]], cell=64,
                  row_labels=["a row label that is long too"], title="T " * 60)
    gray = img.mean(axis=2)
    assert img.shape[1] >= 2 * PAD + 60 * 6  # widened to the title
    below_title = PAD + LABEL_H
    for j in range(3):  # the gaps between the cells stay white, captions included
        gap = ROW_LABEL_W + j * (64 + PAD) + 65
        assert gray[below_title:, gap:gap + PAD - 2].min() > 0.99, j  # borders excluded
    assert (gray[below_title + 70:, ROW_LABEL_W:] < 0.5).any()  # captions, on lines below


def test_metrics_table_aligns_every_value(capsys):
    ex = EXAMPLES / "wood.png"
    assert main(["metrics", str(ex), str(ex)]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.strip()]
    starts = {len(line) - len(line.split()[-1]) for line in rows}
    assert len(rows) > 10 and len(starts) == 1  # one column for the values


def test_figure7_compares_the_structure_of_ours_with_and_without_lines(tmp_path, monkeypatch):
    import json

    from mi_gabor.comparisons import figures

    monkeypatch.setattr(figures, "FIGURE7_EXAMPLES", ("marble_veins",))
    monkeypatch.setattr(figures, "FIGURE7_SEEDS", (0,))
    paths = figures.figure7(tmp_path, size=64, seed=0)
    assert [p.name for p in paths] == ["figure7.png", "figure7.json"]
    data = json.loads(paths[1].read_text())
    ratios = data["textures"]["marble_veins"]["structure_ratio"]
    assert set(ratios) == {"oracle", "today", "ours"} and ratios["oracle"] == 1.0
    assert all(0.1 < r < 5 for r in ratios.values())
    fig = read_image(paths[0])
    assert fig.shape[1] > 5 * 64  # example, oracle, two of ours, the plot
