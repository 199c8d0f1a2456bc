"""WebGL2 scaffolding shared by the viewer page and the test and benchmark harness:
JavaScript that compiles an exported shader, uploads the prefiltered-H texture and
renders into float or integer targets (no network, no external script)."""

from __future__ import annotations

import base64

import numpy as np

#: Helpers every page gets: shader compilation with the log in the error, the
#: prefiltered-H texture from base64 float32 texels, a full-screen triangle.
COMMON_JS = r"""
function mgDecode(b64, Type) {
  const bin = atob(b64);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  return new Type(bytes.buffer);
}
function mgEncode(typed) {
  const bytes = new Uint8Array(typed.buffer, typed.byteOffset, typed.byteLength);
  let out = '';
  for (let i = 0; i < bytes.length; i += 0x8000)
    out += String.fromCharCode.apply(null, bytes.subarray(i, i + 0x8000));
  return btoa(out);
}
const MG_VERTEX = `#version 300 es
in vec2 pos; void main() { gl_Position = vec4(pos, 0.0, 1.0); }`;
function mgProgram(gl, fragment) {
  function compile(type, src) {
    const s = gl.createShader(type);
    gl.shaderSource(s, src);
    gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS))
      throw new Error('shader: ' + gl.getShaderInfoLog(s));
    return s;
  }
  const p = gl.createProgram();
  gl.attachShader(p, compile(gl.VERTEX_SHADER, MG_VERTEX));
  gl.attachShader(p, compile(gl.FRAGMENT_SHADER, fragment));
  gl.bindAttribLocation(p, 0, 'pos');
  gl.linkProgram(p);
  if (!gl.getProgramParameter(p, gl.LINK_STATUS))
    throw new Error('program: ' + gl.getProgramInfoLog(p));
  return p;
}
function mgTriangle(gl) {
  const b = gl.createBuffer();
  gl.bindBuffer(gl.ARRAY_BUFFER, b);
  gl.bufferData(gl.ARRAY_BUFFER, new Float32Array([-1, -1, 3, -1, -1, 3]), gl.STATIC_DRAW);
  gl.enableVertexAttribArray(0);
  gl.vertexAttribPointer(0, 2, gl.FLOAT, false, 0, 0);
}
function mgTableTexture(gl, table) {
  // table: {b64, width, height}: RGBA32F texels, read with texelFetch (no filtering).
  const t = gl.createTexture();
  gl.activeTexture(gl.TEXTURE0);
  gl.bindTexture(gl.TEXTURE_2D, t);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
  gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA32F, table.width, table.height, 0, gl.RGBA,
                gl.FLOAT, mgDecode(table.b64, Float32Array));
  return t;
}
function mgSetUniforms(gl, p, uniforms) {
  for (const [name, v] of Object.entries(uniforms || {})) {
    const at = gl.getUniformLocation(p, name);
    if (at === null) continue;
    if (typeof v === 'number') gl.uniform1f(at, v);
    else if (v.length === 2) gl.uniform2fv(at, v);
    else if (v.length === 3) gl.uniform3fv(at, v);
    else gl.uniform4fv(at, v);
  }
}
"""

#: The harness: ``mgRender({fragment, width, height, integer, table, tableName,
#: uniforms, repeats, readback})`` renders a fragment shader into an RGBA32F (or
#: RGBA32UI) target and returns its texels (base64, rows from the bottom: row r is
#: gl_FragCoord.y = r + 0.5; only one texel with ``readback`` false), the milliseconds
#: per frame of ``repeats`` more frames (each finished with a read of one texel) and the
#: renderer's name (the unmasked one where the browser tells it).
HARNESS_JS = COMMON_JS + r"""
function mgRender(a) {
  const canvas = document.createElement('canvas');
  const gl = canvas.getContext('webgl2');
  if (!gl) throw new Error('no WebGL2');
  if (!a.integer && !gl.getExtension('EXT_color_buffer_float'))
    throw new Error('no EXT_color_buffer_float');
  const p = mgProgram(gl, a.fragment);
  gl.useProgram(p);
  mgTriangle(gl);
  if (a.table) {
    mgTableTexture(gl, a.table);
    gl.uniform1i(gl.getUniformLocation(p, a.tableName), 0);
  }
  mgSetUniforms(gl, p, a.uniforms);
  const target = gl.createTexture();
  gl.activeTexture(gl.TEXTURE1);
  gl.bindTexture(gl.TEXTURE_2D, target);
  gl.texStorage2D(gl.TEXTURE_2D, 1, a.integer ? gl.RGBA32UI : gl.RGBA32F, a.width, a.height);
  const fb = gl.createFramebuffer();
  gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
  gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, target, 0);
  if (gl.checkFramebufferStatus(gl.FRAMEBUFFER) !== gl.FRAMEBUFFER_COMPLETE)
    throw new Error('incomplete framebuffer');
  gl.viewport(0, 0, a.width, a.height);
  const n = (a.readback === false ? 1 : a.width * a.height) * 4;
  const out = a.integer ? new Uint32Array(n) : new Float32Array(n);
  const fmt = a.integer ? gl.RGBA_INTEGER : gl.RGBA;
  const type = a.integer ? gl.UNSIGNED_INT : gl.FLOAT;
  const t0 = performance.now();
  gl.drawArrays(gl.TRIANGLES, 0, 3);
  if (a.readback === false) gl.readPixels(0, 0, 1, 1, fmt, type, out);
  else gl.readPixels(0, 0, a.width, a.height, fmt, type, out);
  const first = performance.now() - t0;
  const times = [];
  const one = a.integer ? new Uint32Array(4) : new Float32Array(4);
  for (let r = 0; r < (a.repeats || 0); r++) {
    const t = performance.now();
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    gl.readPixels(0, 0, 1, 1, fmt, type, one);
    times.push(performance.now() - t);
  }
  const err = gl.getError();
  if (err) throw new Error('GL error ' + err);
  const info = gl.getExtension('WEBGL_debug_renderer_info');
  const renderer = gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER);
  return {data: mgEncode(out), first_ms: first, frame_ms: times, renderer: renderer};
}
"""


def harness_page() -> str:
    """An empty page with :data:`HARNESS_JS` (for ``page.set_content``)."""
    return f"<!doctype html><meta charset=utf-8><title>mi-gabor harness</title>" \
           f"<script>{HARNESS_JS}</script>"


def table_argument(texels: np.ndarray) -> dict:
    """A texture of RGBA32F texels (rows, columns, 4) as the harness's ``table``."""
    t = np.ascontiguousarray(texels, dtype="<f4")
    return {"b64": base64.b64encode(t.tobytes()).decode("ascii"),
            "width": int(t.shape[1]), "height": int(t.shape[0])}


def decode(result: dict, width: int, height: int, integer: bool = False) -> np.ndarray:
    """The texels :func:`mgRender` returned, shape (height, width, 4), row 0 first
    (gl_FragCoord.y = 0.5)."""
    raw = base64.b64decode(result["data"])
    a = np.frombuffer(raw, dtype="<u4" if integer else "<f4")
    return a.reshape(height, width, 4)
