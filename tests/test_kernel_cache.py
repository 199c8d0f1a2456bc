"""Kernel reuse: a texture of the same structure compiles to the same kernel (hash)."""

from __future__ import annotations

import drjit as dr

from mi_gabor.texture import ProceduralTexture, synthesize

from .helpers import rgb_descriptor


def _jit_kernels(fn) -> list[dict]:
    dr.kernel_history()  # clears the history
    fn()
    return [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]


def test_textures_of_one_structure_share_one_kernel():
    # rgb_descriptor has channels of one noise: size-1 parameter arrays, whose scalar
    # loads used to take their alignment from numpy's buffer address (a new hash, a
    # recompile, on most textures).
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        hashes, hits = set(), []
        for seed in (3, 3, 4, 5, 6, 7):
            tex = ProceduralTexture(rgb_descriptor(seed=seed))
            kernels = _jit_kernels(lambda t=tex: synthesize(t, 16, 16))
            assert len(kernels) == 1
            hashes.add(kernels[0]["hash"])
            hits.append(bool(kernels[0]["cache_hit"]))
        tex.set_weights(0, [0.5])  # new parameter values: no new kernel either
        kernels = _jit_kernels(lambda: synthesize(tex, 16, 16))
        hashes.add(kernels[0]["hash"])
        hits.append(bool(kernels[0]["cache_hit"]))
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, False)
    assert len(hashes) == 1
    assert all(hits[1:])


def test_one_kernel_for_every_size_zoom_offset_and_tile():
    tex = ProceduralTexture(rgb_descriptor())
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        kernels = _jit_kernels(lambda: [
            synthesize(tex, 24, 16),
            synthesize(tex, 17, 40, zoom=0.5, offset=(3.0, -2.0)),
            synthesize(tex, 32, 32, tile_pixels=300),  # four tiles, the last one shorter
            synthesize(tex, 20, 20, stage="channels", zoom=2.0),
        ])
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, False)
    rgb = {k["hash"] for k in kernels[:-1]}
    assert len(kernels) == 1 + 1 + 4 + 1
    assert len(rgb) == 1  # the "channels" stage is another kernel, once


def test_descriptors_with_other_noise_counts_share_the_kernel():
    from mi_gabor.descriptor import GaborNoise

    from .helpers import anisotropic_noise, gray_descriptor

    def noises(n_gauss, n_gabor):
        return ([GaborNoise(0.5, 0.0, 0.0, (1.0 + i, 1.0), 0.3 * i, 0.05, 8)
                 for i in range(n_gauss)] + [anisotropic_noise()] * n_gabor)

    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        hashes = []
        # (A group of one noise gathers from arrays of one value: Dr.Jit compiles those
        # to scalar loads, another kernel; from two noises of a kind up, one kernel.)
        for counts in ((2, 2), (5, 3), (3, 7)):
            tex = ProceduralTexture(gray_descriptor(noises(*counts)))
            kernels = _jit_kernels(lambda t=tex: synthesize(t, 16, 16, stage="noise"))
            hashes.append(kernels[0]["hash"])
        other_kind = ProceduralTexture(gray_descriptor(noises(2, 0)))  # no Gabor noise
        kernels = _jit_kernels(lambda: synthesize(other_kind, 16, 16, stage="noise"))
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, False)
    assert len(set(hashes)) == 1
    assert kernels[0]["hash"] != hashes[0]  # kinds of noise are structure


def test_scene_objects_are_numbered_in_file_order(tmp_path):
    # Mitsuba bakes some object numbers into the render kernel (the environment
    # emitter's); loaded in parallel, an emitter whose child texture takes longer to
    # build gets its number after the next one, and in a fresh process plane.xml's two
    # emitters swapped numbers now and then: another kernel hash, a warm-cache miss.
    import mitsuba as mi
    import numpy as np

    from mi_gabor.render import load_scene

    mi.Bitmap(np.random.default_rng(0).random((32, 32, 3)).astype(np.float32)).write(
        str(tmp_path / "slow.exr"))
    (tmp_path / "two_lights.xml").write_text("""<scene version="3.0.0">
        <emitter type="spot"><texture type="bitmap" name="texture">
            <string name="filename" value="slow.exr"/></texture></emitter>
        <emitter type="point"><point name="position" x="0" y="0" z="1"/></emitter>
        <shape type="sphere"/>
    </scene>""")
    for _ in range(3):
        scene = load_scene(tmp_path / "two_lights.xml")
        ids = [int(dr.reinterpret_array(mi.UInt32, mi.EmitterPtr(e))[0])
               for e in scene.emitters()]
        assert [str(e).split("[")[0] for e in scene.emitters()] == ["SpotLight", "PointLight"]
        assert ids[0] < ids[1]
