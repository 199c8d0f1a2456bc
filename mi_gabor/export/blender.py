"""A Blender script that builds a material from an exported OSL shader: the second of the
two steps (``mi-gabor export DESC --blender tex.py``, then run ``tex.py`` in Blender).

The script carries the OSL source; run by Blender (Scripting workspace: open it, Run
Script; or ``blender scene.blend --python tex.py``) it switches the scene to Cycles on the
CPU with Open Shading Language on (Cycles runs OSL on the CPU only), adds the material
``<name>`` (Texture Coordinate UV -> Script node -> Principled BSDF base colour) and gives
it to the selected objects (a UV-mapped plane if none is selected)."""

from __future__ import annotations

_TEMPLATE = '''"""Blender: the mi-gabor texture {name!r} as a material with an OSL Script node.

Made by `mi-gabor export --blender` from {source}. Run it in Blender (Scripting
workspace: open, Run Script; or `blender file.blend --python this.py`): the scene renders
with Cycles on the CPU with Open Shading Language on, and the material {name!r} goes to
the selected objects (a plane is added if none is selected). UV [0, 1]^2 covers one
example ({width}x{height} pixels), as an Image Texture node of the example would.
"""

import bpy

NAME = {name!r}
OSL_SOURCE = {osl!r}


def enable_osl(scene):
    """Cycles, CPU, OSL on (a Script node needs them)."""
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.shading_system = True


def build_material(emission=False, raw=False):
    """The material NAME (made again if it exists). ``emission``: an Emission shader of
    strength 1 instead of the Principled BSDF (what the tests render)."""
    text = bpy.data.texts.get(NAME + ".osl") or bpy.data.texts.new(NAME + ".osl")
    text.clear()
    text.write(OSL_SOURCE)
    old = bpy.data.materials.get(NAME)
    if old is not None:
        bpy.data.materials.remove(old)
    mat = bpy.data.materials.new(NAME)
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    coords = nodes.new("ShaderNodeTexCoord")
    script = nodes.new("ShaderNodeScript")
    script.mode = "INTERNAL"
    script.script = text
    if hasattr(bpy.ops.node, "script_update"):
        try:  # compiles the sockets in now (Blender does it at render time too)
            with bpy.context.temp_override(node=script):
                bpy.ops.node.script_update()
        except Exception:
            pass
    if "Color" not in script.outputs:
        raise RuntimeError(f"mi-gabor: the OSL shader {{NAME!r}} did not compile (Blender "
                           "printed why above); the Script node has no sockets.")
    out = nodes.new("ShaderNodeOutputMaterial")
    if "UV" in script.inputs:
        links.new(coords.outputs["UV"], script.inputs["UV"])
    else:
        links.new(coords.outputs["Object"], script.inputs["Position"])
    if "Raw" in script.inputs:
        script.inputs["Raw"].default_value = 1 if raw else 0
    if emission:
        shader = nodes.new("ShaderNodeEmission")
        shader.inputs["Strength"].default_value = 1.0
        links.new(script.outputs["Color"], shader.inputs["Color"])
        links.new(shader.outputs["Emission"], out.inputs["Surface"])
    else:
        shader = nodes.new("ShaderNodeBsdfPrincipled")
        links.new(script.outputs["Color"], shader.inputs["Base Color"])
        links.new(shader.outputs["BSDF"], out.inputs["Surface"])
    coords.location, script.location = (-500, 0), (-250, 0)
    shader.location, out.location = (50, 0), (350, 0)
    return mat


def main():
    scene = bpy.context.scene
    enable_osl(scene)
    mat = build_material()
    targets = [o for o in bpy.context.selected_objects if o.type == "MESH"]
    if not targets:
        bpy.ops.mesh.primitive_plane_add(size=2.0)
        targets = [bpy.context.active_object]
    for obj in targets:
        if obj.data.materials:
            obj.data.materials[0] = mat
        else:
            obj.data.materials.append(mat)
    print(f"mi-gabor: material {{NAME!r}} on {{', '.join(o.name for o in targets)}}")


if __name__ == "__main__":
    main()
'''


def blender_script(osl_source: str, name: str, source: str, width: int, height: int) -> str:
    """The script (Python source) for Blender's ``bpy``."""
    return _TEMPLATE.format(name=name, osl=osl_source, source=source, width=width,
                            height=height)
