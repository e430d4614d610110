"""The ball pulled upward out of a 40 kPa grasp in the FEM: the shipped validation record.

    python scripts/fem_pull_out.py [--mesh default|coarse] [--out PATH]

Solves :func:`softgrip_env.fem.pull_out.shipped_pull_out_config` (the paper's load case, RS 30 mm,
the grasp closed along 5..40 kPa, then the ball lifted by 0.1 mm steps to 2 mm) and writes the CSV
and its sidecar, by default ``calibration/fem_sweeps/validation/paper_pull_out_rs30_40kpa.csv``
(the default mesh; about three minutes on 2 cores). ``softgrip validate`` compares the fitted
fingers with it.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MKL_NUM_THREADS", "2")
os.environ.setdefault("OMP_NUM_THREADS", "2")


def main(argv: list[str] | None = None) -> int:
    from softgrip_env import paths
    from softgrip_env.fem.pull_out import shipped_pull_out_config, write_pull_out_file
    from softgrip_env.sweep_format import PULL_OUT_FILE

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mesh", default="default", choices=("coarse", "default", "fine"))
    parser.add_argument("--out", type=Path, default=paths.sweeps_dir() / "validation" / PULL_OUT_FILE)
    args = parser.parse_args(argv)
    path = write_pull_out_file(shipped_pull_out_config(args.mesh), args.out, progress=True)
    print(path.read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
