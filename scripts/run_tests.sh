#!/usr/bin/env bash
# The test suite from a fresh clone: set up with every extra the tests use, type-check the package (mypy,
# [tool.mypy] in pyproject.toml), then run pytest (which also checks the import-layer contracts).
# The slow test (the default-vs-fine FEM mesh convergence, about 5 min) is excluded; pass -m slow to run it
# (pytest arguments skip the type check).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup_env.sh fem,plot,dev,rl,cluster
export HYPOTHESIS_PROFILE="${HYPOTHESIS_PROFILE:-repeatable}" REQUIRE_RENDERING="${REQUIRE_RENDERING:-1}" MUJOCO_GL="${MUJOCO_GL:-osmesa}" MKL_NUM_THREADS="${MKL_NUM_THREADS:-2}" OMP_NUM_THREADS="${OMP_NUM_THREADS:-2}"
if [ "$#" -eq 0 ]; then
  .venv/bin/mypy
  set -- -m "not slow"
fi
.venv/bin/python -m pytest -q "$@"
