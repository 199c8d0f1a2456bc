"""The benchmark's inputs are what the issue asks for (its figures are printed, not tested)."""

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
    assert r["steady_8185dc7_s"] > 0 and r["points_per_s_vs_8185dc7"] > 0


#: Pixels (row, column) of commit 8185dc7's own ``synthesize(bench_descriptor(), 64, 48)``,
#: printed by that commit's tree (``git archive 8185dc7``) with AVX-512; restricted to
#: AVX2 the commit's values moved by at most 1.2e-7.
_PIXELS_8185DC7 = {
    (0, 0): (0.4740614891052246, 0.43060317635536194, 0.11165846139192581),
    (5, 17): (0.41241657733917236, 0.2566084861755371, 0.3018925189971924),
    (23, 40): (0.5777199864387512, 0.40407323837280273, 0.5084265470504761),
    (47, 63): (0.4491894841194153, 0.30332228541374207, 0.37953025102615356),
    (31, 2): (0.5480078458786011, 0.5185531377792358, 0.46909958124160767),
}
_MEAN_8185DC7 = (0.49808916449546814, 0.40051499009132385, 0.29752662777900696)


def test_reference_is_the_evaluator_of_8185dc7(monkeypatch):
    # The yardstick gives the commit's values, and it does not run today's noise: with
    # today's kernel and texture made unusable it still does.
    import numpy as np

    from mi_gabor import noise, texture
    from mi_gabor.app import reference_kernel as reference
    from mi_gabor.variant import ensure_variant

    ensure_variant()

    def broken(*args, **kwargs):
        raise AssertionError("the yardstick called today's evaluator")

    monkeypatch.setattr(noise, "gabor_noise", broken)
    monkeypatch.setattr(texture, "synthesize", broken)
    img = reference.synthesize(reference.ReferenceTexture(bench_descriptor()), 64, 48)
    assert img.shape == (48, 64, 3)
    for (i, j), rgb in _PIXELS_8185DC7.items():
        np.testing.assert_allclose(img[i, j], rgb, rtol=0, atol=1e-6)
    np.testing.assert_allclose(img.mean(axis=(0, 1)), _MEAN_8185DC7, rtol=0, atol=1e-6)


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


def test_lookup_cost_by_distance_splits_the_lookups_by_distance():
    import math

    import numpy as np

    import mi_gabor
    from mi_gabor.app import bench_filtering as bf

    mi_gabor.register()
    scene = bf._load("plane", 32, "path_footprint", "gabor")
    sensor = scene.sensors()[0]
    dist, _ = bf._geometry(scene, sensor)
    textured = np.isfinite(dist)
    (tex,) = bf._textures(scene)
    r = bf.lookup_cost_by_distance(scene, sensor, tex, textured, dist, spp=1, repeats=1,
                                   min_lookups=4096)
    bands = r["bands"]
    assert len(bands) == 4 and sum(b["lookups"] for b in bands) == textured.sum()
    assert r["near"]["lookups"] + r["far"]["lookups"] == textured.sum()
    # nearest first, each band beyond the one before; the far half begins at the median
    assert all(a["distance"][1] <= b["distance"][0] for a, b in zip(bands, bands[1:]))
    median = np.median(dist[textured])
    assert r["near"]["distance"][1] < median <= r["far"]["distance"][0]
    n_noises = sum(len(c.noises) for c in tex.tex.descriptor.channels)
    for b in [*bands, r["near"], r["far"]]:
        assert 0 < b["noises_per_lookup"] <= n_noises
        assert b["pairs_per_lookup"] == 25 * b["noises_per_lookup"]  # N = 4: 5 x 5 sub-cells
        assert math.isfinite(b["cpu_ns_per_lookup"]) and b["cpu_ns_per_lookup"] > 0
    # the filter fades noises whose footprint is wide: fewer far away than near
    assert bands[-1]["noises_per_lookup"] < bands[0]["noises_per_lookup"]
    assert r["far_over_near_cpu"] == r["far"]["cpu_ns_per_lookup"] / r["near"]["cpu_ns_per_lookup"]


def test_the_layers_cost_is_measured_on_the_bundled_descriptors_with_layers():
    from mi_gabor.app.bench import bench_layers_cost

    r = bench_layers_cost(size=64, repeats=1)
    assert r and all(c["pairs_with"] > c["pairs_without"] and c["with_cpu_s"] > 0
                     for c in r.values())
