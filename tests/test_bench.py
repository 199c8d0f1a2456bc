"""The benchmark's inputs are what the issue asks for (its figures are printed, not tested)."""

import pytest

from mi_gabor.app.bench import bench_descriptor, bench_throughput, kernel_evaluations_per_point


def test_bench_descriptor_has_the_papers_size():
    d = bench_descriptor()
    assert [len(c.noises) for c in d.channels] == [6, 2, 2]
    assert d.n_cosines() == 4
    assert kernel_evaluations_per_point(d) == 10 * 9 * 8
    assert kernel_evaluations_per_point(d, dim=3) == 10 * 27 * 8


def test_throughput_runs_on_a_small_grid():
    r = bench_throughput(repeats=1, size=64)
    assert r["size"] == 64 and r["kernel_evals_per_point"] == 720
    assert r["steady_s"] > 0 and r["first_call_warm_cache_s"] > 0
    assert r["original_steady_s"] > 0 and r["points_per_s_vs_original"] > 0


def test_reference_kernel_is_the_original_noise():
    # The yardstick is a unit-variance noise of the same spectrum (else its speed-up
    # compares different work), and the swap leaves the current kernel in place.
    import numpy as np

    from mi_gabor import noise
    from mi_gabor.app.reference_kernel import original_kernel
    from mi_gabor.descriptor import (
        Channel,
        ColorTransform,
        Descriptor,
        ExampleInfo,
        GaborNoise,
        HistogramMap,
    )
    from mi_gabor.texture import synthesize

    kernel = noise.gabor_noise
    n = GaborNoise(1.0, 0.08, 0.7, (2.0, 1.0), 0.3, 0.06, 8)
    d = Descriptor(ExampleInfo(64, 64, 1), ColorTransform((0.5,) * 3, ((1.0,),) * 3),
                   (Channel((n,), (), HistogramMap.identity()),), seed=1)
    with original_kernel():
        old = synthesize(d, 256, 256, zoom=0.5, stage="noise")[..., 0]
    new = synthesize(d, 256, 256, zoom=0.5, stage="noise")[..., 0]
    assert noise.gabor_noise is kernel
    assert old.var() == pytest.approx(1.0, abs=0.15) and new.var() == pytest.approx(1.0, abs=0.15)
    assert np.abs(old - new).max() > 0.1  # other impulses: it is another kernel


def test_render_bench_times_the_shipped_and_the_point_sampled_plane():
    from mi_gabor.app.bench import bench_render

    r = bench_render(spp=1, res=16, repeats=1)
    for key in ("gabor", "point", "bitmap"):
        assert r[f"render_{key}_s"] > 0
    assert r["render_ratio_point_sampled_vs_bitmap"] == r["render_point_s"] / r["render_bitmap_s"]


def test_pairs_per_lookup_counts_the_sub_cells():
    from mi_gabor.app.bench_fidelity import impulse_pairs
    from mi_gabor.noise import SUBDIVISION, pairs_per_lookup

    # 2D: 5 x 5 sub-cells of side r / 2 with N / 4 impulses each; 3D and 4D: 3^D cells.
    assert SUBDIVISION[2] == 2 and pairs_per_lookup(8, 2) == 50.0
    assert pairs_per_lookup(8, 3) == 216.0 and pairs_per_lookup(4, 4) == 324.0
    assert impulse_pairs(bench_descriptor()) == 10 * 50
