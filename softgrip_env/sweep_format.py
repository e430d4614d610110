"""The sweep CSV columns that the FEM writes and the calibration reads.

The format is the interface between :mod:`softgrip_env.fem` (which writes sweeps) and
:mod:`softgrip_env.calibration` (which reads them, from the FEM or from a user's own data); it lives
here, below both, so that neither imports the other. Documented in ``calibration/README.md``.
"""

from __future__ import annotations

REQUIRED_COLUMNS = ("pressure_kpa", "tip_dx_mm", "tip_dz_mm")
"""The minimum a sweep must have."""

SWEEP_COLUMNS = (
    "case",
    "spacing_mm",
    "pressure_kpa",
    "tip_dx_mm",
    "tip_dy_mm",
    "tip_dz_mm",
    "avg_total_deformation_mm",
    "max_total_deformation_mm",
    "finger_vm_avg_kpa",
    "finger_vm_max_kpa",
    "contact_force_n",
    "ball_stress_avg_kpa",
    "ball_stress_max_kpa",
    "in_contact",
)
"""The agreed columns, in this order: every FEM sweep starts with them (extras may follow)."""

SELF_WEIGHT_FORMAT = "softgrip_env FEM self-weight v1"
"""The ``"format"`` of a self-weight record: the FEM finger hanging under its own weight at zero
pressure (written by ``softgrip_env.fem.self_weight.write_self_weight_file``, read by
``softgrip_env.calibration.data.read_self_weight``)."""

SELF_WEIGHT_FILE = "self_weight.json"
"""The shipped self-weight record, in ``calibration/fem_sweeps/`` (the droop the chain fit matches)."""

PULL_OUT_FORMAT = "softgrip_env FEM pull-out v1"
"""The ``"format"`` of a pull-out record's sidecar: the ball pulled up out of a grasp (written by
``softgrip_env.fem.pull_out.write_pull_out_file``, read by ``softgrip_env.experiments.pull_out``)."""

PULL_OUT_FILE = "paper_pull_out_rs30_40kpa.csv"
"""The shipped pull-out record, in ``calibration/fem_sweeps/validation/``."""
