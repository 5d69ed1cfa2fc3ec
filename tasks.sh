#!/usr/bin/env bash
# Project entry point: sets up .venv (torch CPU first, then the project) and runs a task.
#   bash tasks.sh demo   -> headless main job, outputs in outputs/
#   bash tasks.sh test   -> the whole test suite
set -euo pipefail
cd "$(dirname "$0")"

PY=${PYTHON:-python3.11}
command -v "$PY" >/dev/null 2>&1 || PY=python3
VENV=.venv
STAMP=$VENV/.installed-$(sha256sum pyproject.toml | cut -c1-16)

setup() {
    if [ ! -x "$VENV/bin/python" ]; then
        "$PY" -m venv "$VENV"
    fi
    if [ ! -f "$STAMP" ]; then
        "$VENV/bin/python" -m pip install --quiet --upgrade pip
        # torch first: this exact pin is the CPU build; anything looser pulls a CUDA build.
        "$VENV/bin/python" -m pip install --quiet torch==2.13.0
        "$VENV/bin/python" -m pip install --quiet -e ".[dev,bench]"
        rm -f "$VENV"/.installed-*
        touch "$STAMP"
    fi
}

task=${1:-}
shift || true
export MUJOCO_GL=${MUJOCO_GL:-egl}
case "$task" in
    demo)
        setup
        exec "$VENV/bin/python" -m scripts.run_assembly --out outputs "$@"
        ;;
    test)
        setup
        exec "$VENV/bin/python" -m pytest -q -n 2 --dist worksteal --durations=40 "$@"
        ;;
    setup)
        setup
        ;;
    *)
        echo "usage: bash tasks.sh {demo|test|setup} [args...]" >&2
        exit 2
        ;;
esac
