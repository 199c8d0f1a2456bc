"""``mi-gabor bench``: speed figures of the evaluator, the plugin and the analysis.

It prints figures; it asserts nothing. Targets (issue 20; 2-core CPU, LLVM, with AVX-512
and restricted to AVX2 alike): the evaluator (point-sampled, bench descriptor) >= 1.5x
the evaluator of commit 8185dc7 in points per CPU-second, plane render <= 1.5x the
bitmap one at 16 and at 1 spp (CPU-seconds), first render in a fresh process <= 1.0 s,
no kernel rebuilt with a warm cache, a 128^2 RGB analysis in a fresh process <= 1.5 s
wall, imports included.

The "before" of ``points_per_s_vs_8185dc7`` is a frozen copy of 8185dc7's whole point
evaluator (:mod:`.reference_kernel`), verified against the commit's own tree: the same
LLVM kernel instruction for instruction, the same image bit for bit, and 0.97-1.07x the
commit's speed in alternated processes with AVX-512 and with AVX2 (the module's
docstring has the figures). The two are timed alternately in one process.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np

from .. import scenes as bundled
from ..descriptor import (
    Channel,
    ColorTransform,
    CosineWave,
    Descriptor,
    ExampleInfo,
    GaborNoise,
    HistogramMap,
)

BENCH_SIZE = 1024


def bench_descriptor(impulses_per_cell: int = 8) -> Descriptor:
    """An RGB descriptor the size of the paper's textures: 6/2/2 noises and 4 cosines.

    Parameters are drawn from a fixed seed in the ranges the analysis produces.
    """
    rng = np.random.default_rng(2010)

    def noise() -> GaborNoise:
        return GaborNoise(
            weight=float(rng.uniform(0.02, 0.1)),
            frequency=float(rng.uniform(0.0, 0.15)),
            orientation=float(rng.uniform(0, math.pi)),
            scale=(1.0, float(rng.uniform(1.0, 4.0))),
            rotation=float(rng.uniform(0, math.pi)),
            bandwidth=float(rng.uniform(0.03, 0.1)),
            impulses_per_cell=impulses_per_cell,
        )

    def cosine() -> CosineWave:
        return CosineWave(0.02, (float(rng.uniform(-0.2, 0.2)), float(rng.uniform(0, 0.2))),
                          float(rng.uniform(0, 2 * math.pi)))

    counts = [(6, 2), (2, 1), (2, 1)]
    channels = tuple(
        Channel(tuple(noise() for _ in range(k)), tuple(cosine() for _ in range(j)),
                HistogramMap.identity(-0.5, 0.5))
        for k, j in counts
    )
    basis = tuple(tuple(r) for r in np.linalg.qr(rng.normal(size=(3, 3)))[0].tolist())
    return Descriptor(ExampleInfo(128, 128, 3, "bench"), ColorTransform((0.5, 0.4, 0.3), basis),
                      channels, seed=1)


def kernel_evaluations_per_point(descriptor: Descriptor, dim: int = 2) -> int:
    """Impulse-point pairs per point as the kernel before issue 9 evaluated them (3^D
    cells x N impulses, summed over the noises): the bench descriptor's fixed workload
    (720). Today's kernel evaluates fewer (:func:`mi_gabor.noise.pairs_per_lookup`)."""
    return sum(3**dim * n.impulses_per_cell for ch in descriptor.channels for n in ch.noises)


def bench_throughput(repeats: int = 5, size: int = BENCH_SIZE) -> dict[str, float]:
    """Steady-state evaluation of the bench descriptor on a size x size grid (RGB stage),
    and its speed against the evaluator of commit 8185dc7 as it landed, before the speed
    work of issue 9 (:mod:`.reference_kernel`, a frozen copy verified against the commit
    for values and speed; its docstring says how).

    CPU-seconds (``time.process_time``, all threads; wall times on a shared machine
    say more about the neighbours): the first call, then the fastest of ``repeats``,
    the two evaluators alternated call by call on the same grid so that the neighbours'
    load weighs on both alike. ``points_per_s_vs_8185dc7`` is the ratio of the two
    fastest times (``_median`` of the medians). ``kernel_evals_per_point`` counts the
    pairs of 8185dc7's algorithm (3^D cells of side r); today's 2D evaluator computes
    fewer.
    """
    from ..texture import ProceduralTexture, synthesize
    from ..variant import ensure_variant
    from . import reference_kernel as reference

    ensure_variant()
    d = bench_descriptor()
    tex = ProceduralTexture(d)
    ref = reference.ReferenceTexture(d)

    def timed(old: bool) -> float:
        t0 = time.process_time()
        if old:
            reference.synthesize(ref, size, size)
        else:
            synthesize(tex, size, size)
        return time.process_time() - t0

    first = timed(False)
    timed(True)  # 8185dc7's compile
    times: dict[bool, list[float]] = {False: [], True: []}
    for i in range(repeats):
        for old in (bool(i % 2), not i % 2):
            times[old].append(timed(old))
    steady, old_s = float(min(times[False])), float(min(times[True]))
    points = size * size
    per_point = kernel_evaluations_per_point(d)
    return {
        "size": size,
        "first_call_warm_cache_s": first,
        "steady_s": steady,
        "points_per_s": points / steady,
        "kernel_evals_per_point": per_point,
        "kernel_evals_per_s": points * per_point / steady,
        "steady_8185dc7_s": old_s,
        "points_per_s_8185dc7": points / old_s,
        "points_per_s_vs_8185dc7": old_s / steady,
        "points_per_s_vs_8185dc7_median": float(np.median(times[True]) / np.median(times[False])),
    }


_FIRST_CALL = """
import time
t0 = time.perf_counter()
import mitsuba as mi
mi.set_variant('llvm_ad_rgb')
from mi_gabor.app.bench import bench_descriptor
from mi_gabor.texture import synthesize
t1 = time.perf_counter()
synthesize(bench_descriptor(), {size}, {size})
t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


def bench_first_call(size: int = BENCH_SIZE) -> dict[str, float]:
    """First evaluation in a fresh process whose Dr.Jit kernel cache is empty.

    Dr.Jit keeps compiled kernels in ``$HOME/.drjit``; a temporary HOME empties it.
    """
    with tempfile.TemporaryDirectory() as home:
        env = dict(os.environ, HOME=home)
        out = subprocess.run([sys.executable, "-c", _FIRST_CALL.format(size=size)], env=env,
                             capture_output=True, text=True, check=True)
    import_s, first_s = (float(v) for v in out.stdout.split()[-2:])
    return {"import_s": import_s, "first_call_s": first_s}


def bench_render(spp: int = 16, res: int = 512, repeats: int = 3) -> dict[str, float]:
    """Render times of scenes/plane.xml (gabor_noise) and scenes/plane_bitmap.xml.

    CPU-seconds (``time.process_time``, all threads), the scenes alternated ``repeats``
    times after one compiling render each; the fastest of each is kept and the ratio is
    the ratio of the two. ``gabor`` is the scene as shipped (``path_footprint``, filtered
    texture); ``point`` the same scene point-sampled (``path``, ``filter=none``): the
    noise kernel's own share, without the filtering's.
    """
    import drjit as dr
    import mitsuba as mi

    from ..render import load_scene

    scenes, out = {}, {}
    point = {"integrator": "path", "filter": "none"}
    for key, scene_file, extra in (("gabor", "plane.xml", {}), ("point", "plane.xml", point),
                                   ("bitmap", "plane_bitmap.xml", {})):
        scenes[key] = load_scene(bundled.scene(scene_file),
                                 {"res": str(res), "spp": str(spp), **extra})
        t0 = time.process_time()  # the first render compiles
        np.asarray(mi.render(scenes[key], spp=spp, seed=0))
        out[f"render_{key}_first_s"] = time.process_time() - t0
    times: dict[str, list[float]] = {key: [] for key in scenes}
    for i in range(repeats):
        for key, scene in scenes.items():
            t0 = time.process_time()
            img = mi.render(scene, spp=spp, seed=i + 1)
            dr.eval(img)
            np.asarray(img)
            times[key].append(time.process_time() - t0)
    for key in scenes:
        out[f"render_{key}_s"] = min(times[key])
    out["render_ratio_vs_bitmap"] = out["render_gabor_s"] / out["render_bitmap_s"]
    out["render_ratio_point_sampled_vs_bitmap"] = out["render_point_s"] / out["render_bitmap_s"]
    return out


_COLD_RENDER = """
import time, sys
c0, w0 = time.process_time(), time.perf_counter()
import drjit as dr
import mitsuba as mi
mi.set_variant('llvm_ad_rgb')
import numpy as np
from mi_gabor.render import load_scene
c1, w1 = time.process_time(), time.perf_counter()
dr.set_flag(dr.JitFlag.KernelHistory, True)
for texture in sys.argv[1:]:
    scene = load_scene({scene!r}, {{"res": "{res}", "spp": "1", "texture": texture}})
    np.asarray(mi.render(scene, spp=1))
c2, w2 = time.process_time(), time.perf_counter()
misses = sum(1 for k in dr.kernel_history()
             if k["type"] == dr.KernelType.JIT and not k["cache_hit"])
print(c1 - c0, c2 - c1, w2 - w1, misses)
"""


def _same_structure(descriptor: Descriptor) -> Descriptor:
    """Another descriptor of the same structure: other seed, weights and bandwidths."""
    from dataclasses import replace

    channels = tuple(
        replace(c, noises=tuple(replace(n, weight=n.weight * 0.9, bandwidth=n.bandwidth * 1.1)
                                for n in c.noises))
        for c in descriptor.channels
    )
    return descriptor.replace(channels=channels, seed=descriptor.seed + 1)


def bench_cold_render(res: int = 256, warm_processes: int = 8) -> dict[str, float]:
    """First render of scenes/plane.xml (1 spp) in a fresh process with an empty kernel
    cache, then the kernel-cache misses of ``warm_processes`` fresh processes with the
    cache warm.

    Dr.Jit keeps compiled kernels in ``$HOME/.drjit``; a temporary HOME empties it. The
    warm processes render the plane alternately with the bundled descriptor and with one
    of the same structure (other values and seed): a stable kernel hash means no miss.
    Each starts from its own copy of the cache the cold process left, so that a kernel
    one of them rebuilt cannot hide the same miss in the next (a miss that comes from
    something that differs between processes shows only in some of them: the figure is
    the most kernels any one process rebuilt, beside how many processes rebuilt one).
    """
    import shutil

    from ..descriptor import Descriptor

    scene = str(bundled.scene("plane.xml"))
    wood = bundled.descriptor("wood")
    code = _COLD_RENDER.format(scene=scene, res=res)
    with tempfile.TemporaryDirectory() as tmp:
        other = os.path.join(tmp, "same_structure.json")
        _same_structure(Descriptor.load(wood)).save(other)
        cold_home = os.path.join(tmp, "cold")
        os.mkdir(cold_home)

        def run(home: str, *textures: str) -> list[float]:
            out = subprocess.run([sys.executable, "-c", code, *textures],
                                 env=dict(os.environ, HOME=home),
                                 capture_output=True, text=True, check=True)
            return [float(v) for v in out.stdout.split()[-4:]]

        imports, cold, cold_wall, cold_misses = run(cold_home, str(wood))
        # One process per render: a second scene in one process gets other Mitsuba
        # object ids, which are literals of its kernel (that is Mitsuba's, not ours).
        warm_misses = []
        for i in range(warm_processes):
            home = os.path.join(tmp, f"warm{i}")
            shutil.copytree(cold_home, home)
            warm_misses.append(int(run(home, str(wood) if i % 2 == 0 else other)[-1]))
            shutil.rmtree(home)
    return {
        "first_render_cold_s": cold,
        "first_render_cold_wall_s": cold_wall,
        "first_render_cold_import_s": imports,
        "first_render_cold_kernels_compiled": int(cold_misses),
        "warm_cache_misses": max(warm_misses, default=0),
        "warm_cache_processes": warm_processes,
        "warm_cache_processes_with_a_miss": sum(m > 0 for m in warm_misses),
    }


_COLD_ANALYSIS = """
import time
c0, w0 = time.process_time(), time.perf_counter()
import mitsuba as mi
mi.set_variant('llvm_ad_rgb')
from mi_gabor.analysis import analyze
analyze({path!r})
print(time.process_time() - c0, time.perf_counter() - w0)
"""


def bench_cold_analysis(name: str = "carpet") -> dict[str, float]:
    """Analysis of one bundled 128 x 128 RGB example in a fresh process with an empty
    kernel cache, imports included (CPU-seconds, and wall)."""
    code = _COLD_ANALYSIS.format(path=str(bundled.example(name)))
    with tempfile.TemporaryDirectory() as home:
        out = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, HOME=home),
                             capture_output=True, text=True, check=True)
    cpu, wall = (float(v) for v in out.stdout.split()[-2:])
    return {"analysis_128_rgb_cold_s": cpu, "analysis_128_rgb_cold_wall_s": wall}


def run_bench(as_json: bool = False, analysis: bool = True, render: bool = True) -> dict[str, Any]:
    """Run the benchmarks and print them (a table, or one JSON object)."""
    import drjit as dr

    results: dict[str, Any] = {"threads": dr.thread_count()}
    d = bench_descriptor()
    results["descriptor"] = (
        f"{d.n_noises()} noises (6/2/2) + {d.n_cosines()} cosines, "
        f"{d.channels[0].noises[0].impulses_per_cell} impulses/cell"
    )
    results.update(bench_first_call())
    results.update(bench_throughput())
    if render:
        results.update(bench_render())
        one = bench_render(spp=1)
        results["render_gabor_1spp_s"] = one["render_gabor_s"]
        results["render_bitmap_1spp_s"] = one["render_bitmap_s"]
        results["render_ratio_vs_bitmap_1spp"] = one["render_ratio_vs_bitmap"]
        results["render_ratio_point_sampled_vs_bitmap_1spp"] = (
            one["render_ratio_point_sampled_vs_bitmap"])
        results.update(bench_cold_render())
    if analysis:
        results.update(bench_cold_analysis())
        try:
            from mi_gabor.analysis.bench import bench_analysis
        except ImportError:
            results["analysis"] = "not available"
        else:
            paths = bundled.examples()
            results["analysis"] = bench_analysis(paths)
    if as_json:
        print(json.dumps(results, indent=1, default=float))
    else:
        _print_table(results)
    return results


def _print_table(r: dict[str, Any]) -> None:
    print(f"evaluator   {r['descriptor']}, {r['threads']} threads")
    print(f"  points/CPU-s             {r['points_per_s']:.3g}  "
          f"({r['size']}^2 in {r['steady_s']:.3f} CPU-s)")
    print(f"  kernel evaluations/s     {r['kernel_evals_per_s']:.3g}  "
          f"({r['kernel_evals_per_point']} per point)   target >= 1e9")
    print(f"  vs 8185dc7's evaluator   {r['points_per_s_vs_8185dc7']:.2f}x  (median "
          f"{r['points_per_s_vs_8185dc7_median']:.2f}x; 8185dc7 {r['steady_8185dc7_s']:.3f} "
          "CPU-s)   target >= 1.5x")
    print(f"  first call, empty cache  {r['first_call_s']:.2f}s  (import {r['import_s']:.2f}s)"
          f"   target <= 2 s")
    print(f"  first call, warm cache   {r['first_call_warm_cache_s']:.2f}s")
    if "render_ratio_vs_bitmap" in r:
        print(f"render      plane 512^2 16 spp: gabor {r['render_gabor_s']:.2f}s, bitmap "
              f"{r['render_bitmap_s']:.2f}s, ratio {r['render_ratio_vs_bitmap']:.2f}   target <= 2"
              " (CPU-s)")
        print(f"            plane 512^2 1 spp: gabor {r['render_gabor_1spp_s']:.3f}s, bitmap "
              f"{r['render_bitmap_1spp_s']:.3f}s, ratio {r['render_ratio_vs_bitmap_1spp']:.2f}"
              "   target <= 2")
        print(f"            point-sampled (path, filter=none): ratio "
              f"{r['render_ratio_point_sampled_vs_bitmap']:.2f} at 16 spp, "
              f"{r['render_ratio_point_sampled_vs_bitmap_1spp']:.2f} at 1 spp")
        print(f"            first renders (compile): gabor {r['render_gabor_first_s']:.2f}s, "
              f"bitmap {r['render_bitmap_first_s']:.2f}s")
        print(f"            fresh process, empty kernel cache, plane 256^2 1 spp: load + render "
              f"{r['first_render_cold_s']:.2f} CPU-s ({r['first_render_cold_wall_s']:.2f}s wall, "
              f"imports {r['first_render_cold_import_s']:.2f}s)   target <= 1.5 s")
        print(f"            warm cache, same descriptor and one of the same structure: "
              f"at most {r['warm_cache_misses']} kernels rebuilt per process "
              f"({r['warm_cache_processes_with_a_miss']} of {r['warm_cache_processes']} "
              "fresh processes rebuilt one)   target 0")
    if "analysis_128_rgb_cold_s" in r:
        print(f"analysis    carpet 128^2 RGB, fresh process, empty cache, imports included: "
              f"{r['analysis_128_rgb_cold_s']:.2f} CPU-s ({r['analysis_128_rgb_cold_wall_s']:.2f}s"
              " wall)   target <= 2 s")
    if isinstance(r.get("analysis"), list):
        print("analysis    per example (seconds; noises/cosines per channel)")
        for row in r["analysis"]:
            stages = "  ".join(
                f"{k}={v:.2f}" for k, v in row.get("stages", {}).items() if isinstance(v, float)
            )
            print(f"  {row.get('name', '?'):14s} {row.get('size', '')!s:9s} "
                  f"total={row.get('total_s', float('nan')):.2f}s  {row.get('counts', '')}"
                  f"  {stages}")
