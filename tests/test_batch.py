"""Batch analysis: many examples -> one descriptor each, process pool and Dask alike."""

from __future__ import annotations

import csv
import shutil

import numpy as np
import pytest

from mi_gabor import scenes as bundled
from mi_gabor.app import batch
from mi_gabor.app.cli import main
from mi_gabor.descriptor import Descriptor
from mi_gabor.errors import MiGaborError
from mi_gabor.image_io import write_image

from .helpers import smooth_texture

NAMES = ("granite", "denim", "marble_veins")


@pytest.fixture
def examples(tmp_path):
    """Three bundled examples and one file that is not an image, in a folder."""
    folder = tmp_path / "in"
    folder.mkdir()
    for n in NAMES:
        shutil.copy(bundled.example(n), folder / f"{n}.png")
    (folder / "broken.png").write_text("not an image")
    (folder / "notes.txt").write_text("ignored: not an image suffix")
    return folder


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_a_folder_gives_one_descriptor_per_example_and_a_summary(examples, tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["analyze", str(examples), "-o", f"{out}/", "--iterations", "0", "--jobs", "1",
               "--method", "paper"])
    assert rc == 1  # one example failed; the others were still analysed
    captured = capsys.readouterr()
    errors = captured.err.strip().splitlines()
    assert len(errors) == 1 and "broken.png" in errors[0] and "not a readable image" in errors[0]
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [f"{n}.json" for n in NAMES] + ["summary.csv"])
    for n in NAMES:
        d = Descriptor.load(out / f"{n}.json")
        assert d.example.name == n and d.n_noises() >= 1
        assert f"wrote {out / f'{n}.json'}" in captured.out
    assert f"wrote {out / 'summary.csv'}" in captured.out
    rows = {r["example"].rsplit("/", 1)[-1]: r for r in _rows(out / "summary.csv")}
    assert list(rows) == ["broken.png", "denim.png", "granite.png", "marble_veins.png"]
    assert rows["broken.png"]["status"] == "error" and rows["broken.png"]["descriptor"] == ""
    for n in NAMES:
        r = rows[f"{n}.png"]
        assert r["status"] == "ok" and float(r["seconds"]) > 0
        assert int(r["file_bytes"]) == (out / f"{n}.json").stat().st_size
        assert int(r["noises"]) == Descriptor.load(out / f"{n}.json").n_noises()


def test_several_files_and_the_single_file_form_agree(tmp_path, capsys):
    img = smooth_texture((40, 40), 2.0, seed=3)
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    write_image(a, img)
    write_image(b, img[::-1])
    for method in ("paper", "spectral"):  # every analysis option reaches the batch too
        out = tmp_path / method
        assert main(["analyze", str(a), str(b), "-o", str(out), "--iterations", "1",
                     "--jobs", "1", "--method", method]) == 0
        assert main(["analyze", str(a), "-o", str(out / "single.json"),
                     "--iterations", "1", "--method", method]) == 0
        assert (out / "a.json").read_text() == (out / "single.json").read_text()
        assert (out / "b.json").is_file()
    assert (tmp_path / "paper" / "a.json").read_text() != (
        tmp_path / "spectral" / "a.json").read_text()


def test_process_pool_and_dask_give_identical_descriptors(examples, tmp_path):
    distributed = pytest.importorskip("distributed")  # in the test extra: CI has it
    found = [p for p in batch.collect_examples([examples]) if p.name != "broken.png"]
    options = {"iterations": 1, "method": "paper"}  # the quicker method: same property
    pool_tasks = batch.plan(found, tmp_path / "pool", options, threads=1)
    dask_tasks = batch.plan(found, tmp_path / "dask", options, threads=1)
    (tmp_path / "pool").mkdir()
    (tmp_path / "dask").mkdir()
    pool_rows = batch.run_batch(pool_tasks, jobs=2)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        seen = []
        dask_rows = batch.run_batch(dask_tasks, scheduler=client,
                                    progress=lambda n, t, name: seen.append((n, t)))
        # the command line, by the scheduler's address
        folder = tmp_path / "some"
        folder.mkdir()
        for p in found[:2]:
            shutil.copy(p, folder / p.name)
        assert main(["analyze", str(folder), "-o", str(tmp_path / "cli"), "--iterations", "1",
                     "--method", "paper",
                     "--scheduler", cluster.scheduler_address]) == 0
    assert seen[-1] == (3, 3)
    assert [r["status"] for r in pool_rows] == [r["status"] for r in dask_rows] == ["ok"] * 3
    for p in found:
        a = (tmp_path / "pool" / f"{p.stem}.json").read_bytes()
        b = (tmp_path / "dask" / f"{p.stem}.json").read_bytes()
        assert a == b, p.name
    for p in found[:2]:
        assert (tmp_path / "cli" / f"{p.stem}.json").read_bytes() == (
            tmp_path / "pool" / f"{p.stem}.json").read_bytes()
    # and the same as one example analysed here, in this process
    from mi_gabor.analysis import analyze

    here = analyze(found[0], **options).to_json() + "\n"
    assert here == (tmp_path / "pool" / f"{found[0].stem}.json").read_text()


def test_an_unreachable_scheduler_is_one_sentence(examples, tmp_path, capsys, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(batch, "CONNECT_TIMEOUT", 0.5)
    rc = main(["analyze", str(examples), "-o", str(tmp_path / "o"),
               "--scheduler", "tcp://127.0.0.1:9"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1 and len(err) == 1 and "Dask scheduler" in err[0], err
    assert not any((tmp_path / "o").glob("*.json"))


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["{a}", "{b}", "-o", "{tmp}/x.json"], ["x.json", "output folder"]),
        (["{a}", "{b}", "-o", "{tmp}/o", "--report", "{tmp}/r"], ["--report", "batch"]),
        (["{a}", "{tmp}/none.png", "-o", "{tmp}/o"], ["none.png", "no such"]),
        (["{a}", "-o", "{tmp}/a.json", "--jobs", "2"], ["--jobs", "batch"]),
    ],
)
def test_batch_usage_errors_are_one_line(tmp_path, capsys, args, words):
    img = smooth_texture((32, 32), 2.0, seed=1)
    write_image(tmp_path / "a.png", img)
    write_image(tmp_path / "b.png", img)
    argv = ["analyze", *(x.format(a=tmp_path / "a.png", b=tmp_path / "b.png", tmp=tmp_path)
                         for x in args)]
    before = set(tmp_path.rglob("*"))
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and all(w in err[0] for w in words), err
    assert set(tmp_path.rglob("*")) == before


def test_two_examples_with_one_name_are_refused(tmp_path):
    (tmp_path / "x").mkdir()
    (tmp_path / "y").mkdir()
    img = smooth_texture((32, 32), 2.0, seed=2)
    write_image(tmp_path / "x" / "t.png", img)
    write_image(tmp_path / "y" / "t.png", np.clip(img * 0.5, 0, 1))
    found = batch.collect_examples([tmp_path / "x", tmp_path / "y"])
    with pytest.raises(MiGaborError, match="same descriptor"):
        batch.plan(found, tmp_path / "o")


def test_the_summary_and_info_count_sampled_noises(tmp_path, capsys):
    # A sampled descriptor has no noises in the sum: its channels' sampled noises are
    # counted apart (it looked empty: "noises 0").
    src = tmp_path / "a.png"
    write_image(src, smooth_texture((48, 48), 2.0, seed=5))
    write_image(tmp_path / "b.png", smooth_texture((48, 48), 3.0, seed=6))
    out = tmp_path / "out"
    assert main(["analyze", str(src), str(tmp_path / "b.png"), "-o", str(out),
                 "--jobs", "1", "--method", "sampled"]) == 0
    row = {r["example"].rsplit("/", 1)[-1]: r for r in _rows(out / "summary.csv")}["a.png"]
    d = Descriptor.load(out / "a.json")
    assert int(row["sampled_noises"]) == d.n_sampled() == d.n_channels >= 1
    assert int(row["noises"]) == d.n_noises()
    capsys.readouterr()
    assert main(["info", str(out / "a.json")]) == 0
    assert f"+ {d.n_sampled()} sampled" in capsys.readouterr().out
