"""Headless Chromium with WebGL2 on the CPU (SwiftShader), driven by Playwright: runs the
exported GLSL for the tests and ``mi-gabor bench --export``, and opens the viewer page.

Chromium is Debian's ``chromium`` (``./setup.sh --with-browser``), started with the flags
known to work here: headless, no sandbox (root), ``--use-angle=swiftshader`` for WebGL2
without a GPU, no background networking (the machine has no network), a fresh profile.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import MiGaborError
from ..export import webgl

_COMMON = ["--no-sandbox", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync"]
FLAGS = ["--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", *_COMMON]
#: WebGL2 on the machine's GPU (headless, no display: ANGLE on EGL), for frame rates;
#: what it ran on is the renderer that :meth:`Browser.render` reports.
GPU_FLAGS = ["--enable-gpu", "--ignore-gpu-blocklist", "--use-angle=gl-egl", *_COMMON]


def chromium() -> str | None:
    """The Chromium executable ($MI_GABOR_CHROMIUM, or chromium on the PATH), or None."""
    for name in (os.environ.get("MI_GABOR_CHROMIUM", ""), "chromium", "chromium-browser",
                 "google-chrome"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


class Browser:
    """One Chromium for several renders: ``with Browser() as b: b.render(...)``.
    ``flags``: the command line (default :data:`FLAGS`, SwiftShader)."""

    def __init__(self, executable: str | None = None, flags: list[str] | None = None):
        self.flags = list(FLAGS if flags is None else flags)
        self.executable = executable or chromium()
        if self.executable is None:
            raise MiGaborError("no Chromium executable (Debian: apt-get install chromium, or "
                               "./setup.sh --with-browser; or set MI_GABOR_CHROMIUM).")

    def __enter__(self) -> Browser:
        try:
            from playwright.sync_api import sync_playwright
        except ImportError as e:
            raise MiGaborError("Playwright is not installed (pip install playwright).") from e
        self._profile = tempfile.mkdtemp(prefix="mi-gabor-chromium-")
        self._pw = sync_playwright().start()
        try:
            self._ctx = self._pw.chromium.launch_persistent_context(
                self._profile, executable_path=self.executable, headless=True, args=self.flags)
        except Exception:
            self._pw.stop()
            shutil.rmtree(self._profile, ignore_errors=True)
            raise
        self._harness = None
        return self

    def __exit__(self, *exc: Any) -> None:
        try:
            self._ctx.close()
        finally:
            self._pw.stop()
            shutil.rmtree(self._profile, ignore_errors=True)

    def _harness_page(self):
        if self._harness is None:
            self._harness = self._ctx.new_page()
            self._harness.set_content(webgl.harness_page())
        return self._harness

    def render(self, fragment: str, width: int, height: int, *, integer: bool = False,
               table: np.ndarray | None = None, table_name: str = "",
               uniforms: dict | None = None, repeats: int = 0,
               readback: bool = True) -> tuple[np.ndarray | None, dict]:
        """Render a fragment shader (``#version 300 es`` source with an ``out vec4`` or
        ``out uvec4``) into a ``width x height`` RGBA32F (``integer``: RGBA32UI) target.

        Returns
        -------
        texels : ndarray, shape (height, width, 4), or None without ``readback``
            Row ``r`` is ``gl_FragCoord.y = r + 0.5``.
        timing : dict
            ``first_ms`` (compile and first frame), ``frame_ms`` (``repeats`` frames) and
            ``renderer`` (what WebGL ran on).
        """
        args = {"fragment": fragment, "width": int(width), "height": int(height),
                "integer": bool(integer), "uniforms": uniforms or {},
                "repeats": int(repeats), "readback": bool(readback)}
        if table is not None:
            args["table"] = webgl.table_argument(table)
            args["tableName"] = table_name
        result = self._harness_page().evaluate("(a) => mgRender(a)", args)
        texels = webgl.decode(result, width, height, integer) if readback else None
        return texels, {"first_ms": result["first_ms"], "frame_ms": result["frame_ms"],
                        "renderer": result["renderer"]}

    def open(self, path: str | Path, fragment: str = "", wait_ms: int = 500) -> dict:
        """Open a page file (``#fragment`` appended) and watch it: console messages, page
        errors, failed requests, every request, and what it sets in ``window.mgStatus``
        once loaded and ``wait_ms`` later. The page itself is ``out["page"]``."""
        page = self._ctx.new_page()
        messages: list[tuple[str, str]] = []
        failed: list[str] = []
        page.on("console", lambda m: messages.append((m.type, m.text)))
        page.on("pageerror", lambda e: messages.append(("pageerror", str(e))))
        page.on("requestfailed", lambda r: failed.append(r.url))
        requests: list[str] = []
        page.on("request", lambda r: requests.append(r.url))
        page.goto(Path(path).resolve().as_uri() + (f"#{fragment}" if fragment else ""),
                  wait_until="load")
        page.wait_for_timeout(wait_ms)
        status = page.evaluate("() => window.mgStatus || null")
        out = {"messages": messages, "failed": failed, "requests": requests,
               "status": status, "page": page}
        return out
