"""The self-contained WebGL2 viewer page of an exported texture (``mi-gabor export
--html``, ``mi-gabor view``).

One canvas, two views drawn by the same shader: on the left the texture plane seen from
above (drag to pan, wheel to zoom about the cursor, from 1e-3 to 1e4 example pixels per
screen pixel), on the right an infinite plane seen at a grazing angle (it pans with the
left view). Filtering on (the footprint of each screen pixel from ``dFdx`` / ``dFdy``, the
filtered kernels and the prefiltered H of :mod:`mi_gabor.filtering`) or off (point
samples). The frame time (draw and finish) is shown. The example image is embedded when
it is known, its absence said otherwise. Everything is in the file: no network, no
external script.
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

from ..descriptor import Descriptor
from ..errors import MiGaborError
from .shader import Options, glsl, table_texture
from .webgl import COMMON_JS, table_argument

#: Zoom range of the flat view, example pixels per screen pixel.
ZOOM_RANGE = (1e-3, 1e4)
#: The flat view's zoom when the page opens, example pixels per screen pixel.
OPENING_SCALE = 0.25

_MAIN = r"""
uniform vec2 u_origin;
uniform vec2 u_size;
uniform float u_mode;
uniform vec2 u_center;
uniform float u_scale;
uniform float u_filter;
out vec4 o;
void main() {
    vec2 p = gl_FragCoord.xy - u_origin - 0.5 * u_size;
    vec2 X;
    float sky = 0.0;
    if (u_mode < 0.5) {
        X = u_center + vec2(p.x, -p.y) * u_scale;
    } else {
        // Camera 1.6 example widths above the plane, looking 12 degrees below the horizon.
        float f = 0.9 * u_size.x;
        float c = cos(0.21), s = sin(0.21);
        vec3 d = normalize(vec3(p.x, s * p.y + c * f, c * p.y - s * f));
        sky = d.z > -1e-3 ? 1.0 : 0.0;
        float t = 1.6 / max(-d.z, 1e-3);
        X = u_center + vec2(d.x, -d.y) * (t * EXTENT);
    }
    vec3 col;
    if (u_filter > 0.5) {
        vec2 a0, a1;
        NAME_screen_footprint(X, a0, a1);
        vec3 var;
        col = NAME_filtered_encoded(X, a0, a1, var);
    } else {
        col = NAME_encoded(X);
    }
    col = mix(clamp(col, 0.0, 1.0), vec3(0.62, 0.72, 0.86), sky);
    o = vec4(col, 1.0);
}
"""

_PAGE_JS = r"""
const CFG = JSON.parse(document.getElementById('mg-config').textContent);
const canvas = document.getElementById('view');
const info = document.getElementById('info');
const status = {frames: 0, frame_ms: null, filtering: true, scale: CFG.scale, error: null};
window.mgStatus = status;
let gl, prog, view = {cx: CFG.center[0], cy: CFG.center[1], scale: CFG.scale, filter: true};
function draw() {
  const w = canvas.width / 2, h = canvas.height;
  gl.viewport(0, 0, canvas.width, canvas.height);
  const u = (n) => gl.getUniformLocation(prog, n);
  gl.uniform2f(u('u_center'), view.cx, view.cy);
  gl.uniform1f(u('u_scale'), view.scale);
  gl.uniform1f(u('u_filter'), view.filter ? 1 : 0);
  gl.uniform2f(u('u_size'), w, h);
  const t0 = performance.now();
  for (const mode of [0, 1]) {
    gl.uniform1f(u('u_mode'), mode);
    gl.uniform2f(u('u_origin'), mode * w, 0);
    gl.enable(gl.SCISSOR_TEST);
    gl.scissor(mode * w, 0, w, h);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
  }
  gl.finish();
  const px = new Uint8Array(4);
  gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
  const ms = performance.now() - t0;
  status.frames++;
  status.frame_ms = ms;
  status.filtering = view.filter;
  status.scale = view.scale;
  info.textContent = `frame ${ms.toFixed(1)} ms (${canvas.width}x${canvas.height}) | ` +
    `${view.scale.toPrecision(3)} example px per screen px | filtering ` +
    `${view.filter ? 'on' : 'off'} | ${gl.getParameter(gl.RENDERER)}`;
}
let pending = false;
function redraw() {
  if (pending) return;
  pending = true;
  requestAnimationFrame(() => { pending = false; draw(); });
}
function start() {
  const n = parseInt(new URLSearchParams(location.hash.slice(1)).get('size') || CFG.size);
  canvas.width = 2 * n; canvas.height = n;
  gl = canvas.getContext('webgl2', {antialias: false, preserveDrawingBuffer: true});
  if (!gl) throw new Error('this browser has no WebGL2');
  prog = mgProgram(gl, document.getElementById('mg-shader').textContent);
  gl.useProgram(prog);
  mgTriangle(gl);
  mgTableTexture(gl, CFG.table);
  gl.uniform1i(gl.getUniformLocation(prog, CFG.name + '_tables'), 0);
  let drag = null;
  canvas.addEventListener('pointerdown', (e) => { drag = [e.clientX, e.clientY];
    canvas.setPointerCapture(e.pointerId); });
  canvas.addEventListener('pointerup', () => { drag = null; });
  canvas.addEventListener('pointermove', (e) => {
    if (!drag) return;
    const k = canvas.width / canvas.clientWidth;
    view.cx -= (e.clientX - drag[0]) * k * view.scale;
    view.cy -= (e.clientY - drag[1]) * k * view.scale;
    drag = [e.clientX, e.clientY];
    redraw();
  });
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    const k = canvas.width / canvas.clientWidth;
    const r = canvas.getBoundingClientRect();
    const half = canvas.width / 4;
    const px = (e.clientX - r.left) * k, py = (e.clientY - r.top) * k;
    const dx = (px < 2 * half ? px : px - 2 * half) - half, dy = py - canvas.height / 2;
    const before = view.scale;
    view.scale = Math.min(CFG.zoom[1], Math.max(CFG.zoom[0],
                          view.scale * Math.exp(0.0015 * e.deltaY)));
    view.cx += dx * (before - view.scale);
    view.cy += dy * (before - view.scale);
    redraw();
  }, {passive: false});
  document.getElementById('filter').addEventListener('change', (e) => {
    view.filter = e.target.checked; redraw(); });
  document.getElementById('zoom-in').addEventListener('click', () => {
    view.scale = Math.max(CFG.zoom[0], view.scale / 4); redraw(); });
  document.getElementById('zoom-out').addEventListener('click', () => {
    view.scale = Math.min(CFG.zoom[1], view.scale * 4); redraw(); });
  draw();
}
try { start(); } catch (e) { status.error = String(e); info.textContent = String(e); throw e; }
"""

#: Nothing is fetched: the page may only use what it carries.
_CSP = ("default-src 'none'; img-src data:; style-src 'unsafe-inline'; "
        "script-src 'unsafe-inline'")

_CSS = """
body { font: 14px sans-serif; margin: 12px; background: #f4f4f4; color: #222; }
#view { width: 960px; max-width: 100%; aspect-ratio: 2 / 1; cursor: grab;
        image-rendering: pixelated; display: block; background: #888; }
.row { display: flex; gap: 16px; align-items: flex-start; flex-wrap: wrap; }
#example img { image-rendering: pixelated; border: 1px solid #999; }
#info { font-family: monospace; margin: 6px 0; }
"""


def find_example(descriptor_path: str | Path, d: Descriptor) -> Path | None:
    """The example image next to a descriptor file: ``<name>.png`` (the example's name as
    the descriptor remembers it, or the descriptor's stem; ``.jpg``, ``.jpeg`` too) in the
    descriptor's folder or a sibling ``examples/`` folder (the bundled layout)."""
    path = Path(descriptor_path)
    stems = [s for s in dict.fromkeys((d.example.name, path.stem)) if s]
    for folder in (path.parent, path.parent.parent / "examples"):
        for stem in stems:
            for ext in (".png", ".jpg", ".jpeg"):
                cand = folder / f"{stem}{ext}"
                if cand.is_file():
                    return cand
    return None


def viewer_fragment(d: Descriptor, opts: Options, source: str = "descriptor") -> str:
    """The page's fragment shader: the exported GLSL and a ``main`` that draws the view
    of its uniforms (``u_mode`` 0: seen from above, centred on ``u_center``, ``u_scale``
    example pixels per screen pixel; 1: the plane at a grazing angle; ``u_filter``,
    ``u_origin`` and ``u_size`` of the view's rectangle, screen pixels)."""
    main = _MAIN.replace("NAME", opts.name).replace("EXTENT", f"{float(d.example.width)!r}")
    return "#version 300 es\n" + glsl(d, opts, source) + main


#: What the page can embed: the first bytes of each format, its MIME type.
_IMAGE_MAGIC = ((b"\x89PNG\r\n\x1a\n", "image/png"), (b"\xff\xd8\xff", "image/jpeg"))


def example_data_uri(path: str | Path) -> str:
    """The example image as a ``data:`` URI (a PNG or JPEG file, as it is)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise MiGaborError(f"{path}: cannot read the example image ({e.strerror or e}).") from e
    mime = next((m for magic, m in _IMAGE_MAGIC if data.startswith(magic)), None)
    if mime is None:
        raise MiGaborError(f"{path}: not a PNG or JPEG image (the page embeds the example "
                           "as it is).")
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def viewer_html(d: Descriptor, opts: Options | None = None, source: str = "descriptor",
                example: Path | None = None, size: int = 480) -> str:
    """The page (text). ``example``: the example image to show beside the views (PNG or
    JPEG), or None (the page says it is absent)."""
    opts = opts or Options()
    fragment = viewer_fragment(d, opts, source)
    ex = d.example
    cfg = {"name": opts.name, "center": [0.5 * ex.width, 0.5 * ex.height],
           "scale": OPENING_SCALE, "zoom": list(ZOOM_RANGE), "size": int(size),
           "table": table_argument(table_texture(d, opts))}
    title = html.escape(ex.name or Path(source).stem)
    if example is not None:
        zoom = max(1, 256 // max(ex.width, ex.height))
        shown = (f'<img alt="example" src="{example_data_uri(example)}" '
                 f'width="{ex.width * zoom}" height="{ex.height * zoom}">'
                 f"<div>the example, {ex.width}x{ex.height} pixels, shown at {zoom}:1</div>")
    else:
        shown = (f"<div>The example image ({ex.width}x{ex.height} pixels) is absent: no "
                 f"{html.escape(ex.name or 'example')}.png next to {html.escape(source)}."
                 "</div>")
    seed = d.seed if opts.seed is None else opts.seed
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="{_CSP}">
<title>mi-gabor: {title}</title><style>{_CSS}</style></head>
<body>
<h1>{title}</h1>
<p>Procedural texture from {html.escape(source)} (seed {seed}), evaluated in a WebGL2
fragment shader exported by <code>mi-gabor export --html</code>. Left: the texture seen
from above (drag to pan, wheel to zoom, {ZOOM_RANGE[0]:g} to {ZOOM_RANGE[1]:g} example
pixels per screen pixel). Right: an infinite plane at a grazing angle.</p>
<div><label><input type="checkbox" id="filter" checked> filtering (footprint of each
pixel from its screen derivatives, prefiltered H)</label>
<button id="zoom-in">zoom in</button> <button id="zoom-out">zoom out</button></div>
<div id="info">loading (compiling the shader)...</div>
<div class="row"><canvas id="view"></canvas><div id="example">{shown}</div></div>
<script type="x-shader/x-fragment" id="mg-shader">{fragment}</script>
<script type="application/json" id="mg-config">{json.dumps(cfg)}</script>
<script>{COMMON_JS}{_PAGE_JS}</script>
</body></html>
"""
