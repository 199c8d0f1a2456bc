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


def test_dask_workers_on_two_kinds_of_kernels_give_the_bundled_descriptors(tmp_path):
    # Issue 18: a cluster whose workers are different CPUs gives one descriptor per
    # example whichever worker took it. Two worker processes on one scheduler: one with
    # this machine's kernels, one as on an AVX2 CPU (helpers.OTHER_CPU, set before the
    # worker imports numpy); the command line's --scheduler; the bundled files.
    import json
    import os
    import subprocess
    import sys

    distributed = pytest.importorskip("distributed")
    from .helpers import OTHER_CPU, native_env

    native = native_env()
    # Four of the ten (all ten are checked both ways by test_bundled_descriptors).
    names = ("animal_skin", "carpet", "denim", "wood")
    folder = tmp_path / "in"
    folder.mkdir()
    for n in names:
        shutil.copy(bundled.example(n), folder / f"{n}.png")
    with distributed.LocalCluster(n_workers=0, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        workers = [subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", cluster.scheduler_address,
             "--nthreads", "1", "--nworkers", "1", "--no-dashboard", "--name", name],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            for name, env in (("native", native), ("avx2", dict(native, **OTHER_CPU)))]
        try:
            client.wait_for_workers(2, timeout=120)

            def kernels():
                import numpy as np
                from threadpoolctl import threadpool_info

                from mi_gabor.variant import ensure_variant, llvm_target

                ensure_variant()
                found = np._core._multiarray_umath.__cpu_features__
                return {"llvm": llvm_target()["width"], "avx512": bool(found.get("X86_V4")),
                        "blas": threadpool_info()[0]["architecture"],
                        "env": os.environ.get("MI_GABOR_LLVM_TARGET", "")}

            by_name = {client.scheduler_info()["workers"][a]["name"]: k
                       for a, k in client.run(kernels).items()}
            other = by_name["avx2"]
            assert other["env"] == "avx2" and other["llvm"] == 8 and not other["avx512"]
            assert other["blas"] == "Haswell"
            out = tmp_path / "out"
            with distributed.get_task_stream(client) as stream:
                assert main(["analyze", str(folder), "-o", str(out), "-q", "--scheduler",
                             cluster.scheduler_address]) == 0
            ran = {e["worker"] for e in stream.data if "analyze_task" in str(e["key"])}
            assert len(ran) == 2, "both workers analysed examples"
        finally:
            for w in workers:
                w.terminate()
            for w in workers:
                w.wait(timeout=30)
    for n in names:
        got = (out / f"{n}.json").read_bytes()
        assert got == (bundled.root() / "descriptors" / f"{n}.json").read_bytes(), n
    rows = list(csv.DictReader(open(out / "summary.csv", newline="")))
    assert len(rows) == len(names) and {r["status"] for r in rows} == {"ok"}
    assert json.loads(got)["format"] == "mi-gabor-descriptor"
