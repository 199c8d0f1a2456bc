#!/usr/bin/env bash
# Set up mi-gabor on Debian 12 (or similar) and run the demo on a bundled example.
#   ./setup.sh            install, then write pictures to out/demo/
#   ./setup.sh --no-demo  install only
#   ./setup.sh --no-demo --with-browser   also Debian's chromium, for the tests that open
#                         pages in a headless browser (report.html, the exported WebGL2)
#   ./setup.sh --no-demo --with-blender   also Blender as a Python module (bpy, from PyPI)
#                         in its own .venv-blender (bpy pins its own numpy), for the test
#                         that renders the exported OSL in Cycles (.ci/run uses both)
# Installs, with apt when missing: libllvm19 (Dr.Jit's LLVM backend needs LLVM >= 16;
# Debian 12's default 14/15 do not work) and python3-venv. Python packages go into .venv/.
set -euo pipefail
cd "$(dirname "$0")"

DEMO=1
BROWSER=0
BLENDER=0
#: Blender as a module: 5.0.x is built for Python 3.11 (the machine's), with numpy < 2.
BPY_VERSION="${BPY_VERSION:-5.0.1}"
for arg in "$@"; do
    case "$arg" in
        --no-demo) DEMO=0 ;;
        --with-browser) BROWSER=1 ;;
        --with-blender) BLENDER=1 ;;
        *) echo "setup: unknown option $arg (use --no-demo, --with-browser, --with-blender)" >&2
           exit 2 ;;
    esac
done

apt_install() {
    local sudo=""
    [ "$(id -u)" = 0 ] || sudo="sudo"
    export DEBIAN_FRONTEND=noninteractive
    $sudo apt-get update -qq
    $sudo apt-get install -y -qq "$@"
}

if [ -z "${DRJIT_LIBLLVM_PATH:-}" ] && \
   ! ldconfig -p | grep -Eq 'libLLVM(-|\.so\.)(1[6-9]|[2-9][0-9])'; then
    echo "setup: installing libllvm19 (Dr.Jit's CPU backend)"
    apt_install libllvm19
fi

if [ "$BROWSER" = 1 ] && ! command -v chromium >/dev/null 2>&1; then
    echo "setup: installing chromium (headless browser for the report test)"
    apt_install chromium
fi

PYTHON="${PYTHON:-python3}"
if ! "$PYTHON" -c 'import ensurepip, venv' 2>/dev/null; then
    echo "setup: installing python3-venv"
    apt_install python3-venv
fi

[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e '.[test]'
echo "setup: installed into .venv ($(.venv/bin/python -c 'import mitsuba, drjit; print("mitsuba", mitsuba.__version__, "drjit", drjit.__version__)'))"

if [ "$BLENDER" = 1 ]; then
    # bpy's own libraries are in its wheel; these X11/GL client libraries are the system's.
    for lib in libX11.so.6 libXext.so.6 libXfixes.so.3 libXi.so.6 libXrender.so.1 libGL.so.1 \
               libSM.so.6 libICE.so.6 libxkbcommon.so.0; do
        if ! ldconfig -p | grep -q "$lib"; then
            echo "setup: installing the X11/GL client libraries that bpy links against"
            apt_install libx11-6 libxext6 libxfixes3 libxi6 libxrender1 libgl1 libsm6 libice6 \
                libxkbcommon0
            break
        fi
    done
    [ -x .venv-blender/bin/python ] || "$PYTHON" -m venv .venv-blender
    if ! .venv-blender/bin/python -c "import bpy, sys; sys.exit(bpy.app.version_string != '$BPY_VERSION')" 2>/dev/null; then
        echo "setup: installing bpy $BPY_VERSION into .venv-blender (Blender as a module, ~370 MB)"
        .venv-blender/bin/python -m pip install -q --upgrade pip
        .venv-blender/bin/python -m pip install -q "bpy==$BPY_VERSION"
    fi
    echo "setup: .venv-blender has bpy $(.venv-blender/bin/python -c 'import bpy; print(bpy.app.version_string)' 2>/dev/null)"
fi

if [ "$DEMO" = 1 ]; then
    .venv/bin/mi-gabor demo --out out/demo
fi
