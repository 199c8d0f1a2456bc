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
from dataclasses import replace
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
import json, time, sys
c0, w0 = time.process_time(), time.perf_counter()
import drjit as dr
import mitsuba as mi
mi.set_variant('llvm_ad_rgb')
import numpy as np
from mi_gabor.render import load_scene
c1, w1 = time.process_time(), time.perf_counter()
dr.set_flag(dr.JitFlag.KernelHistory, True)
load = 0.0
for texture in sys.argv[1:]:
    t0 = time.process_time()
    scene = load_scene({scene!r}, {{"res": "{res}", "spp": "1", "texture": texture}})
    load += time.process_time() - t0
    np.asarray(mi.render(scene, spp=1))
c2, w2 = time.process_time(), time.perf_counter()
jit = [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]
print(json.dumps({{"import": c1 - c0, "first": c2 - c1, "wall": w2 - w1, "load": load,
                  "misses": sum(not k["cache_hit"] for k in jit),
                  "compile": sum(k.get("backend_time", 0.0) for k in jit) / 1000.0}}))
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
    """First render of scenes/plane.xml (1 spp) in a fresh process, with an empty kernel
    cache and with a warm one, then the kernel-cache misses of ``warm_processes`` fresh
    processes with the cache warm.

    CPU-seconds from after the imports (mitsuba, its variant, ``mi_gabor.render``) to
    the developed image: ``first_render_cold_s`` with an empty cache (of which
    ``_load_s`` is the scene load, the plugin's set-up included, and ``_compile_s``
    LLVM's compile time, wall, of the kernels Dr.Jit built), ``first_render_warm_cache_s``
    the fastest warm-cache process with the same descriptor. Dr.Jit keeps compiled
    kernels in ``$HOME/.drjit``; a temporary HOME empties it. The warm processes render
    the plane alternately with the bundled descriptor and with one of the same structure
    (other values and seed): a stable kernel hash means no miss. Each starts from its own
    copy of the cache the cold process left, so that a kernel one of them rebuilt cannot
    hide the same miss in the next (a miss that comes from something that differs
    between processes shows only in some of them: the figure is the most kernels any one
    process rebuilt, beside how many processes rebuilt one).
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

        def run(home: str, *textures: str) -> dict[str, float]:
            out = subprocess.run([sys.executable, "-c", code, *textures],
                                 env=dict(os.environ, HOME=home),
                                 capture_output=True, text=True, check=True)
            return json.loads(out.stdout.splitlines()[-1])

        cold = run(cold_home, str(wood))
        # One process per render: a second scene in one process gets other Mitsuba
        # object ids, which are literals of its kernel (that is Mitsuba's, not ours).
        warm = []
        for i in range(warm_processes):
            home = os.path.join(tmp, f"warm{i}")
            shutil.copytree(cold_home, home)
            warm.append((i % 2 == 0, run(home, str(wood) if i % 2 == 0 else other)))
            shutil.rmtree(home)
    same = [r["first"] for wood_again, r in warm if wood_again]
    misses = [int(r["misses"]) for _, r in warm]
    return {
        "first_render_cold_s": cold["first"],
        "first_render_cold_wall_s": cold["wall"],
        "first_render_cold_import_s": cold["import"],
        "first_render_cold_load_s": cold["load"],
        "first_render_cold_compile_s": cold["compile"],
        "first_render_cold_kernels_compiled": int(cold["misses"]),
        "first_render_warm_cache_s": min(same, default=float("nan")),
        "warm_cache_misses": max(misses, default=0),
        "warm_cache_processes": warm_processes,
        "warm_cache_processes_with_a_miss": sum(m > 0 for m in misses),
    }


_COLD_ANALYSIS = """
import json, time
c0, w0 = time.process_time(), time.perf_counter()
import drjit as dr
import mitsuba as mi
mi.set_variant('llvm_ad_rgb')
from mi_gabor.analysis import analyze
c1 = time.process_time()
dr.set_flag(dr.JitFlag.KernelHistory, True)
analyze({path!r})
jit = [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]
print(json.dumps({{"cpu": time.process_time() - c0, "wall": time.perf_counter() - w0,
                  "import": c1 - c0,
                  "compile": sum(k.get("backend_time", 0.0) for k in jit) / 1000.0}}))
"""


def _child_run(args: list[str], home: str) -> tuple[float, float, str]:
    """Run a fresh process with ``HOME=home``: (its CPU-seconds, wall seconds, stdout)."""
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(args, env=dict(os.environ, HOME=home), capture_output=True,
                         text=True, check=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, wall, out.stdout


def bench_cold_analysis(name: str = "carpet") -> dict[str, float]:
    """Analysis of one bundled 128 x 128 RGB example in fresh processes, imports
    included, with an empty Dr.Jit kernel cache (``_cold``) and then with the cache that
    process left (``_warm_cache``); CPU-seconds and wall.

    Twice: ``analyze()`` in a Python process that imports mitsuba and sets its variant
    (``analysis_128_rgb_*``; ``_import_s`` is the imports' share, ``_compile_s`` LLVM's,
    wall), and the command ``mi-gabor analyze EXAMPLE -o OUT.json -q`` as a user runs it
    (``analysis_cli_128_rgb_*``: the process's whole life, interpreter start-up
    included).
    """
    example = str(bundled.example(name))
    code = _COLD_ANALYSIS.format(path=example)
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for kind, args in (
            ("analysis_128_rgb", [sys.executable, "-c", code]),
            ("analysis_cli_128_rgb", [sys.executable, "-m", "mi_gabor", "analyze", example,
                                      "-o", os.path.join(tmp, "out.json"), "-q"]),
        ):
            home = os.path.join(tmp, kind)
            os.mkdir(home)
            for cache in ("cold", "warm_cache"):
                cpu, wall, stdout = _child_run(args, home)
                if kind == "analysis_128_rgb":
                    r = json.loads(stdout.splitlines()[-1])
                    cpu, wall = r["cpu"], r["wall"]
                    if cache == "cold":
                        out[f"{kind}_cold_import_s"] = r["import"]
                        out[f"{kind}_cold_compile_s"] = r["compile"]
                out[f"{kind}_{cache}_s"] = cpu
                out[f"{kind}_{cache}_wall_s"] = wall
    return out


def _llvm_target() -> str:
    """Dr.Jit's LLVM target as its compiled kernels see it: CPU name and lanes per packet
    (read from libdrjit-core; ``"unknown"`` where that library does not say)."""
    import ctypes

    import drjit as dr

    try:
        dr.zeros(dr.llvm.Float, 1)
        lib = ctypes.CDLL(os.path.join(os.path.dirname(dr.__file__), "libdrjit-core.so"))
        cpu = lib._Z19jit_llvm_target_cpuv
        cpu.restype = ctypes.c_char_p
        width = lib._Z21jit_llvm_vector_widthv
        width.restype = ctypes.c_uint32
        return f"{cpu().decode()}, {width()} lanes"
    except (OSError, AttributeError):
        return "unknown"


def bench_layers_cost(size: int = 512, repeats: int = 5) -> dict[str, dict[str, float]]:
    """The cost per lookup of the bundled descriptors' format-4 layers (issue 17's lines):
    per descriptor with layers, the CPU-seconds of a point-sampled ``size``^2 synthesis
    (RGB) with them and with them removed (the same noises), the two alternated in one
    process; ``ratio`` is the fastest over the fastest (issue 17's target: <= 1.5), with
    the impulse-point pairs of both."""
    from ..descriptor import Descriptor
    from ..texture import ProceduralTexture, synthesize
    from ..variant import ensure_variant
    from .bench_fidelity import impulse_pairs

    ensure_variant()
    out: dict[str, dict[str, float]] = {}
    for name in bundled.names("descriptor"):
        d = Descriptor.load(bundled.descriptor(name))
        if not any(c.layers for c in d.channels):
            continue
        plain = d.replace(channels=tuple(replace(c, layers=()) for c in d.channels))
        texs = {"with": ProceduralTexture(d), "without": ProceduralTexture(plain)}
        times: dict[str, list[float]] = {k: [] for k in texs}
        for t in texs.values():
            t.unroll_rows = True
            synthesize(t, size, size)  # compile and warm
        for rep in range(repeats):
            for k in (("with", "without") if rep % 2 == 0 else ("without", "with")):
                t0 = time.process_time()
                synthesize(texs[k], size, size)
                times[k].append(time.process_time() - t0)
        out[name] = {"with_cpu_s": min(times["with"]), "without_cpu_s": min(times["without"]),
                     "ratio": min(times["with"]) / min(times["without"]),
                     "pairs_with": impulse_pairs(d), "pairs_without": impulse_pairs(plain)}
    return out


def run_bench(as_json: bool = False, analysis: bool = True, render: bool = True) -> dict[str, Any]:
    """Run the benchmarks and print them (a table, or one JSON object)."""
    import drjit as dr

    results: dict[str, Any] = {"threads": dr.thread_count(),
                               "llvm_target": _llvm_target(),
                               "load_average_start": list(os.getloadavg())}
    d = bench_descriptor()
    results["descriptor"] = (
        f"{d.n_noises()} noises (6/2/2) + {d.n_cosines()} cosines, "
        f"{d.channels[0].noises[0].impulses_per_cell} impulses/cell"
    )
    results.update(bench_first_call())
    results.update(bench_throughput())
    results["layers_lookup_cost"] = bench_layers_cost()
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
    results["load_average_end"] = list(os.getloadavg())
    if as_json:
        print(json.dumps(results, indent=1, default=float))
    else:
        _print_table(results)
    return results


def _print_table(r: dict[str, Any]) -> None:
    load = "/".join(f"{v:.1f}" for v in r["load_average_start"])
    print(f"machine     LLVM target {r['llvm_target']}, {r['threads']} threads, load average "
          f"{load} at the start")
    print(f"evaluator   {r['descriptor']}")
    print(f"  points/CPU-s             {r['points_per_s']:.3g}  "
          f"({r['size']}^2 in {r['steady_s']:.3f} CPU-s)")
    print(f"  kernel evaluations/s     {r['kernel_evals_per_s']:.3g}  "
          f"({r['kernel_evals_per_point']} per point)   target >= 1e9")
    print(f"  vs 8185dc7's evaluator   {r['points_per_s_vs_8185dc7']:.2f}x  (median "
          f"{r['points_per_s_vs_8185dc7_median']:.2f}x; 8185dc7 {r['steady_8185dc7_s']:.3f} "
          "CPU-s)   target >= 1.5x")
    for name, c in r.get("layers_lookup_cost", {}).items():
        print(f"  {name} with its layers  {c['ratio']:.2f}x the CPU-s without them  "
              f"({c['pairs_with']} / {c['pairs_without']} impulse pairs)   target <= 1.5x")
    print(f"  first call, empty cache  {r['first_call_s']:.2f}s  (import {r['import_s']:.2f}s)"
          f"   target <= 2 s")
    print(f"  first call, warm cache   {r['first_call_warm_cache_s']:.2f}s")
    if "render_ratio_vs_bitmap" in r:
        print(f"render      plane 512^2 16 spp: gabor {r['render_gabor_s']:.2f}s, bitmap "
              f"{r['render_bitmap_s']:.2f}s, ratio {r['render_ratio_vs_bitmap']:.2f}   "
              "target <= 1.5 (CPU-s)")
        print(f"            plane 512^2 1 spp: gabor {r['render_gabor_1spp_s']:.3f}s, bitmap "
              f"{r['render_bitmap_1spp_s']:.3f}s, ratio {r['render_ratio_vs_bitmap_1spp']:.2f}"
              "   target <= 1.5")
        print(f"            point-sampled (path, filter=none): ratio "
              f"{r['render_ratio_point_sampled_vs_bitmap']:.2f} at 16 spp, "
              f"{r['render_ratio_point_sampled_vs_bitmap_1spp']:.2f} at 1 spp")
        print(f"            first renders (compile): gabor {r['render_gabor_first_s']:.2f}s, "
              f"bitmap {r['render_bitmap_first_s']:.2f}s")
        print(f"            fresh process, plane 256^2 1 spp, load + render after the imports: "
              f"empty kernel cache {r['first_render_cold_s']:.2f} CPU-s "
              f"({r['first_render_cold_wall_s']:.2f}s wall; load "
              f"{r['first_render_cold_load_s']:.2f}, LLVM compile "
              f"{r['first_render_cold_compile_s']:.2f}s of "
              f"{r['first_render_cold_kernels_compiled']} kernels; imports "
              f"{r['first_render_cold_import_s']:.2f}s before)   target <= 1.0;"
              f" warm cache {r['first_render_warm_cache_s']:.2f} CPU-s")
        print(f"            warm cache, same descriptor and one of the same structure: "
              f"at most {r['warm_cache_misses']} kernels rebuilt per process "
              f"({r['warm_cache_processes_with_a_miss']} of {r['warm_cache_processes']} "
              "fresh processes rebuilt one)   target 0")
    if "analysis_128_rgb_cold_s" in r:
        print(f"analysis    carpet 128^2 RGB, fresh process, imports included: empty kernel cache "
              f"{r['analysis_128_rgb_cold_s']:.2f} CPU-s ({r['analysis_128_rgb_cold_wall_s']:.2f}s"
              f" wall; imports {r['analysis_128_rgb_cold_import_s']:.2f}, LLVM compile "
              f"{r['analysis_128_rgb_cold_compile_s']:.2f}s), warm cache "
              f"{r['analysis_128_rgb_warm_cache_s']:.2f} CPU-s "
              f"({r['analysis_128_rgb_warm_cache_wall_s']:.2f}s wall)")
        print(f"            mi-gabor analyze, whole process: empty cache "
              f"{r['analysis_cli_128_rgb_cold_s']:.2f} CPU-s "
              f"({r['analysis_cli_128_rgb_cold_wall_s']:.2f}s wall)   target <= 1.5 s wall; "
              f"warm cache {r['analysis_cli_128_rgb_warm_cache_s']:.2f} CPU-s "
              f"({r['analysis_cli_128_rgb_warm_cache_wall_s']:.2f}s wall)")
    if isinstance(r.get("analysis"), list):
        print("analysis    per example (seconds; noises/cosines per channel)")
        for row in r["analysis"]:
            stages = "  ".join(
                f"{k}={v:.2f}" for k, v in row.get("stages", {}).items() if isinstance(v, float)
            )
            print(f"  {row.get('name', '?'):14s} {row.get('size', '')!s:9s} "
                  f"total={row.get('total_s', float('nan')):.2f}s  {row.get('counts', '')}"
                  f"  {stages}")
