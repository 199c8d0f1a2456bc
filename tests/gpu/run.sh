#!/usr/bin/env bash
# The GPU check of issue 19, a few minutes, figures printed:
#   1. the plugin's tests in Mitsuba's $VARIANT (tests/conftest.py reads
#      MI_GABOR_TEST_VARIANT; CI runs llvm_ad_rgb),
#   2. `mi-gabor bench` in $VARIANT (MI_GABOR_VARIANT),
#   3. the viewer shader's frames per second at 1920x1080 for the bundled descriptors
#      (python -m mi_gabor.app.bench_export --viewer-fps), headless Chromium on the GPU.
#
#   tests/gpu/run.sh [--quick]                     # cuda_ad_rgb, on a machine with a GPU
#   VARIANT=llvm_ad_rgb tests/gpu/run.sh --quick   # the same steps on the CPU (LLVM)
#
# --quick: the two plugin test files, bench without the render and analysis parts, the
# viewer for wood and burlap only (on the CPU: at 384x216 on SwiftShader).
# Environment: VARIANT (default cuda_ad_rgb); PYTHON (default .venv/bin/python, else
# python3); WHEELS, a folder of wheels (mitsuba, drjit, ...) installed first into
# /tmp/mi-gabor-site for a machine without network; VIEWER_SIZE (WxH); STEP_TIMEOUT
# (seconds per step, default 600); MI_GABOR_CHROMIUM (the browser).
# Each step says whether it ran, passed, failed or was skipped, and why; the exit status
# is the number of steps that failed (a skipped step is not a failure).
set -u
cd "$(dirname "$0")/../.."

QUICK=0
[ "${1:-}" = "--quick" ] && QUICK=1
VARIANT=${VARIANT:-cuda_ad_rgb}
STEP_TIMEOUT=${STEP_TIMEOUT:-600}
if [ -z "${PYTHON:-}" ]; then
    if [ -x .venv/bin/python ]; then PYTHON=.venv/bin/python; else PYTHON=python3; fi
fi
export PYTHONUNBUFFERED=1

if [ -n "${WHEELS:-}" ]; then
    "$PYTHON" -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade \
        --target /tmp/mi-gabor-site "$WHEELS"/*.whl || { echo "run.sh: cannot install $WHEELS"; exit 1; }
    export PYTHONPATH=/tmp/mi-gabor-site:$PWD${PYTHONPATH:+:$PYTHONPATH}
fi

FAILED=0
declare -a SUMMARY
step() {  # step NAME COMMAND...: run it under the timeout, record the outcome
    local name=$1; shift
    echo
    echo "== $name: $*"
    local t0=$SECONDS
    timeout "$STEP_TIMEOUT" "$@"
    local rc=$?
    local took=$((SECONDS - t0))
    if [ $rc -eq 0 ]; then
        SUMMARY+=("$name: passed (${took} s)")
    else
        [ $rc -eq 124 ] && echo "(stopped after ${STEP_TIMEOUT} s)"
        SUMMARY+=("$name: FAILED, exit $rc (${took} s)")
        FAILED=$((FAILED + 1))
    fi
}
skip() {
    echo
    echo "== $1: skipped: $2"
    SUMMARY+=("$1: skipped ($2)")
}

echo "== machine: $(hostname), $(nproc) CPUs, $(date -u '+%Y-%m-%d %H:%M UTC'), load $(cut -d' ' -f1-3 /proc/loadavg)"
if command -v nvidia-smi >/dev/null; then
    nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader
else
    echo "no nvidia-smi: no NVIDIA GPU here"
fi
if ! "$PYTHON" - "$VARIANT" <<'EOF'
import sys
try:
    import drjit as dr
    import mitsuba as mi
except ImportError as e:
    sys.exit(f"{sys.executable}: {e} (./setup.sh installs it; WHEELS=folder without network)")
from mi_gabor.errors import MiGaborError
from mi_gabor.variant import ensure_variant
try:
    ensure_variant(sys.argv[1])
except MiGaborError as e:
    sys.exit(str(e))
print(f"mitsuba {mi.__version__}, drjit {dr.__version__}, variant {mi.variant()}, "
      f"Python {sys.version.split()[0]}")
EOF
then
    echo "run.sh: variant $VARIANT cannot run here (above); nothing else was run."
    exit 1
fi

TESTS=(tests/test_plugin.py tests/test_plugin_corners.py)
[ $QUICK -eq 0 ] && TESTS+=(tests/test_path_footprint.py tests/test_scenes.py)
step "plugin tests ($VARIANT)" env MI_GABOR_TEST_VARIANT="$VARIANT" \
    "$PYTHON" -m pytest -q -p no:cacheprovider "${TESTS[@]}"

BENCH=(--no-analysis)
[ $QUICK -eq 1 ] && BENCH+=(--no-render)
step "mi-gabor bench ($VARIANT)" env MI_GABOR_VARIANT="$VARIANT" \
    "$PYTHON" -m mi_gabor.app.cli bench -q "${BENCH[@]}"
echo "(bench's first-call and cold-render figures run in child processes of llvm_ad_rgb," \
     "whatever VARIANT: mi_gabor/app/bench.py pins them)"

FPS=(--viewer-fps)
case "$VARIANT" in
    cuda*) SIZE=${VIEWER_SIZE:-1920x1080} ;;
    *) SIZE=${VIEWER_SIZE:-$([ $QUICK -eq 1 ] && echo 384x216 || echo 1920x1080)}
       FPS+=(--swiftshader) ;;  # no GPU: Chromium's CPU rasterizer
esac
FPS+=(--size "$SIZE")
[ $QUICK -eq 1 ] && FPS+=(--names wood,burlap --repeats 2)
if "$PYTHON" -c "import playwright" 2>/dev/null && "$PYTHON" -c \
        "import sys; from mi_gabor.app.browser import chromium; sys.exit(chromium() is None)"; then
    step "viewer frames per second ($SIZE)" "$PYTHON" -m mi_gabor.app.bench_export "${FPS[@]}"
else
    skip "viewer frames per second" "no Chromium or no Playwright for $PYTHON"
fi

echo
echo "== summary ($VARIANT$([ $QUICK -eq 1 ] && echo ', --quick'))"
for line in "${SUMMARY[@]}"; do echo "  $line"; done
exit $FAILED
