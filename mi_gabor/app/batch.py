"""Batch analysis: many examples -> one descriptor each, on a process pool or a Dask cluster.

``mi-gabor analyze A.png B.png folder/ -o OUTDIR/`` lands here. Every example is one task
(:func:`analyze_task`): it reads the image, analyses it and returns the descriptor's JSON
text and a row of figures; the client writes the descriptors, so a worker never writes
into the output folder and a failed example leaves no file. A task's error is a row of
the summary (``summary.csv``), not the end of the batch.

Tasks run on a local process pool (``jobs`` processes, spawned: Dr.Jit's threads do not
survive a fork) or, with ``scheduler``, on a Dask distributed cluster (``pip install
mi-gabor[distributed]``; workers must see the inputs at the same paths). Every task runs
with the same number of Dr.Jit threads wherever it runs, and the analysis is
deterministic, so both give byte-identical descriptors.
"""

from __future__ import annotations

import csv
import io
import os
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import MiGaborError

#: Image files a folder contributes (what ``analyze`` reads).
EXAMPLE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff")

#: Seconds to wait for a Dask scheduler before giving up.
CONNECT_TIMEOUT = 10.0

#: Columns of ``summary.csv``.
SUMMARY_FIELDS = ("example", "descriptor", "status", "error", "seconds", "channels", "noises",
                  "sampled_noises", "cosines", "file_bytes", "evaluator_bytes")


@dataclass(frozen=True)
class Task:
    """One example to analyse: where it is, what to call its descriptor, the options."""

    example: str
    descriptor: str
    options: tuple[tuple[str, Any], ...] = ()
    indent: int | None = None
    threads: int = 1


def collect_examples(inputs: Sequence[str | os.PathLike]) -> list[Path]:
    """Image files named, and the images of the folders named (not recursive), in order.

    Raises
    ------
    MiGaborError
        A missing input, a folder without images, nothing at all.
    """
    found: list[Path] = []
    for arg in inputs:
        path = Path(arg)
        if path.is_dir():
            images = sorted(p for p in path.iterdir()
                            if p.is_file() and p.suffix.lower() in EXAMPLE_SUFFIXES)
            if not images:
                raise MiGaborError(f"{path}: no PNG, JPEG or TIFF example in this folder.")
            found += images
        elif path.is_file():
            found.append(path)
        else:
            raise MiGaborError(f"{path}: no such example image or folder.")
    return found


def plan(examples: Sequence[Path], out_dir: Path, options: dict[str, Any] | None = None,
         indent: int | None = None, threads: int = 1) -> list[Task]:
    """One task per example, its descriptor ``OUTDIR/<stem>.json``.

    Raises
    ------
    MiGaborError
        Two examples that would write the same descriptor.
    """
    seen: dict[str, Path] = {}
    tasks = []
    opts = tuple(sorted((options or {}).items()))
    for ex in examples:
        target = out_dir / f"{ex.stem}.json"
        if target.name in seen:
            raise MiGaborError(
                f"{ex}: would write the same descriptor {target} as {seen[target.name]}; "
                "rename one of them."
            )
        seen[target.name] = ex
        tasks.append(Task(str(ex), str(target), opts, indent, threads))
    return tasks


def analyze_task(task: Task) -> dict[str, Any]:
    """Analyse one example (runs in a worker). Returns the summary row and, when it
    worked, the descriptor's JSON text under ``"json"``; never raises for a bad example."""
    import drjit as dr

    from mi_gabor.analysis import analyze

    from ..variant import ensure_texture_backend

    row: dict[str, Any] = {"example": task.example, "descriptor": task.descriptor}
    start = time.perf_counter()
    try:
        ensure_texture_backend()
        # The same thread count everywhere keeps the work (and its timing) comparable.
        before = dr.thread_count()
        dr.set_thread_count(task.threads)
        try:
            d = analyze(task.example, **dict(task.options))
        finally:
            dr.set_thread_count(before)
        text = d.to_json(task.indent) + "\n"
        row.update(status="ok", error="", channels=d.n_channels, noises=d.n_noises(),
                   sampled_noises=d.n_sampled(), cosines=d.n_cosines(),
                   file_bytes=len(text.encode()), evaluator_bytes=d.nbytes()["total"],
                   json=text)
    except MiGaborError as e:
        row.update(status="error", error=str(e))
    except MemoryError:
        row.update(status="error", error=f"{task.example}: out of memory.")
    except Exception as e:  # a bug must not take the batch down; the row says what it was
        row.update(status="error", error=f"{task.example}: {type(e).__name__}: {e}")
    row["seconds"] = round(time.perf_counter() - start, 3)
    return row


def _pool_results(tasks: Sequence[Task], jobs: int) -> Iterable[dict[str, Any]]:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    if jobs <= 1:
        for t in tasks:
            yield analyze_task(t)
        return
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
        futures = [pool.submit(analyze_task, t) for t in tasks]
        try:
            for f in as_completed(futures):
                yield f.result()
        except BaseException:
            for f in futures:
                f.cancel()
            raise


def _dask_results(tasks: Sequence[Task], scheduler: Any) -> Iterable[dict[str, Any]]:
    try:
        from distributed import Client, as_completed
    except ImportError as e:
        raise MiGaborError(
            "--scheduler needs Dask distributed: pip install 'mi-gabor[distributed]'."
        ) from e
    own = not hasattr(scheduler, "submit")
    try:
        client = Client(scheduler, timeout=CONNECT_TIMEOUT) if own else scheduler
    except (OSError, TimeoutError, ValueError) as e:
        raise MiGaborError(f"cannot reach the Dask scheduler at {scheduler} ({e}).") from e
    try:
        futures = client.map(analyze_task, list(tasks), pure=False)
        for f in as_completed(futures):
            yield f.result()
    finally:
        if own:
            client.close()


def run_batch(
    tasks: Sequence[Task],
    *,
    jobs: int = 1,
    scheduler: Any = None,
    progress: Callable[[int, int, str], None] | None = None,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run the tasks and write each descriptor that worked; return the rows, in task order.

    Parameters
    ----------
    tasks : sequence of Task
    jobs : int
        Local worker processes (1: in this process). Ignored with ``scheduler``.
    scheduler : str or distributed.Client, optional
        A Dask scheduler address (``tcp://host:8786``) or a connected client.
    progress : callable, optional
        ``progress(done, total, example)`` after each example.
    on_row : callable, optional
        Called with each row as it arrives (errors reported as they happen).
    """
    from ..atomic import atomic_write

    results = _dask_results(tasks, scheduler) if scheduler is not None else (
        _pool_results(tasks, jobs))
    rows: dict[str, dict[str, Any]] = {}
    for row in results:
        text = row.pop("json", None)
        if text is not None:
            try:
                atomic_write(Path(row["descriptor"]), lambda tmp, text=text: tmp.write_text(text))
            except OSError as e:
                row.update(status="error",
                           error=f"{row['descriptor']}: cannot write the descriptor "
                                 f"({e.strerror or e}).")
        if row["status"] != "ok":
            row["descriptor"] = ""  # none was written
        rows[row["example"]] = row
        if on_row is not None:
            on_row(row)
        if progress is not None:
            progress(len(rows), len(tasks), Path(row["example"]).name)
    return [rows[t.example] for t in tasks]


def summary_csv(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as CSV text with the header :data:`SUMMARY_FIELDS`."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=SUMMARY_FIELDS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: r.get(k, "") for k in SUMMARY_FIELDS})
    return buf.getvalue()


def write_summary(rows: Sequence[dict[str, Any]], path: Path) -> None:
    """Write :func:`summary_csv` atomically."""
    from ..atomic import atomic_write

    text = summary_csv(rows)
    atomic_write(path, lambda tmp: tmp.write_text(text))
