"""Render an exported texture with Blender's ``bpy`` (Cycles, CPU, OSL), run as a script by
the Python that has ``bpy`` (its own venv: ``./setup.sh --with-blender`` makes
``.venv-blender``). It imports nothing of mi-gabor: it runs the script that
``mi-gabor export --blender`` wrote.

    python blender_render.py grid SCRIPT OUT.npy SIZE UV_SCALE
        An orthographic camera on an emission-only plane whose UVs span [0, UV_SCALE]^2,
        SIZE x SIZE pixels, 1 sample per pixel with a 0.01-pixel box filter (the pixel's
        centre): the linear colour as float32 (SIZE, SIZE, 3), top row first.
    python blender_render.py picture SCRIPT OUT.png SIZE
        The texture's material on a large plane seen at a grazing angle under a sun: a
        picture of the result (the README's).
"""

from __future__ import annotations

import math
import runpy
import sys
import tempfile
from pathlib import Path


def _reset(bpy):
    # Blender as a module leaves its bundled site-packages (oslquery, which the Script
    # node needs to read a compiled shader's sockets) off sys.path; Blender itself has it.
    for p in Path(bpy.utils.resource_path("LOCAL")).glob("python/lib/python3*/site-packages"):
        if str(p) not in sys.path:
            sys.path.append(str(p))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene


def _load(script: str) -> dict:
    return runpy.run_path(script, run_name="mi_gabor_export")


def grid(script: str, out: str, size: int, uv_scale: float) -> None:
    import bpy
    import numpy as np

    scene = _reset(bpy)
    g = _load(script)
    g["enable_osl"](scene)
    mat = g["build_material"](emission=True)
    bpy.ops.mesh.primitive_plane_add(size=2.0)
    plane = bpy.context.active_object
    plane.data.materials.append(mat)
    for loop in plane.data.uv_layers.active.data:
        loop.uv = (loop.uv[0] * uv_scale, loop.uv[1] * uv_scale)
    cam_data = bpy.data.cameras.new("camera")
    cam_data.type = "ORTHO"
    cam_data.ortho_scale = 2.0
    cam = bpy.data.objects.new("camera", cam_data)
    cam.location = (0.0, 0.0, 1.0)
    scene.collection.objects.link(cam)
    scene.camera = cam
    r = scene.render
    r.resolution_x = r.resolution_y = size
    r.resolution_percentage = 100
    c = scene.cycles
    c.samples = 1
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.pixel_filter_type = "BOX"
    c.filter_width = 0.01
    c.seed = 0
    scene.view_settings.view_transform = "Standard"
    with tempfile.TemporaryDirectory() as tmp:
        path = str(Path(tmp) / "grid.exr")
        r.image_settings.file_format = "OPEN_EXR"
        r.image_settings.color_depth = "32"
        r.filepath = path
        bpy.ops.render.render(write_still=True)
        img = bpy.data.images.load(path)
        px = np.array(img.pixels[:], dtype=np.float32).reshape(size, size, 4)
    np.save(out, px[::-1, :, :3])


def picture(script: str, out: str, size: int) -> None:
    import bpy

    scene = _reset(bpy)
    g = _load(script)
    g["enable_osl"](scene)
    mat = g["build_material"]()
    bpy.ops.mesh.primitive_plane_add(size=200.0)
    plane = bpy.context.active_object
    plane.data.materials.append(mat)
    for loop in plane.data.uv_layers.active.data:  # one example per 2 units
        loop.uv = (loop.uv[0] * 100.0, loop.uv[1] * 100.0)
    cam_data = bpy.data.cameras.new("camera")
    cam_data.lens = 35.0
    cam = bpy.data.objects.new("camera", cam_data)
    cam.location = (0.0, -12.0, 1.6)
    cam.rotation_euler = (math.radians(80.0), 0.0, math.radians(-20.0))
    scene.collection.objects.link(cam)
    scene.camera = cam
    sun_data = bpy.data.lights.new("sun", "SUN")
    sun_data.energy = 3.0
    sun = bpy.data.objects.new("sun", sun_data)
    sun.rotation_euler = (math.radians(35.0), math.radians(20.0), 0.0)
    scene.collection.objects.link(sun)
    world = bpy.data.worlds.new("world")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.6, 0.7, 0.9, 1.0)
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.4
    scene.world = world
    r = scene.render
    r.resolution_x, r.resolution_y = size, size * 9 // 16
    r.resolution_percentage = 100
    scene.cycles.samples = 16
    scene.cycles.use_denoising = False
    scene.view_settings.view_transform = "Standard"
    r.image_settings.file_format = "PNG"
    r.filepath = str(Path(out).resolve())
    bpy.ops.render.render(write_still=True)


if __name__ == "__main__":
    mode, *rest = sys.argv[1:]
    if mode == "grid":
        grid(rest[0], rest[1], int(rest[2]), float(rest[3]))
    elif mode == "picture":
        picture(rest[0], rest[1], int(rest[2]))
    else:
        sys.exit(f"blender_render: unknown mode {mode!r} (grid, picture)")
