"""``softgrip rebuild``: one pipeline for every file derived from the FEM.

Stages, in order (each reads what the one before writes):

1. ``sweeps``: the shipped FEM sweeps (:mod:`softgrip_env.fem.shipped`), current when the
   sidecar's configuration fingerprint is the one the code would solve now;
2. ``fits``: the default fitted actuation file of each finger model, current when the
   sweeps it names still have the SHA-256 it recorded and the fit settings are today's;
3. ``assets``: the generated MJCF scenes and meshes (``softgrip build-assets``), current when
   regenerating them gives the same bytes;
4. ``task-constants``: the task constants that come from FEM results, derived by stated rules
   into ``calibration/derived/task_constants.json`` and compared with the tasks' code;
5. ``fem-summary`` and ``results``: ``calibration/fem_sweeps/summary.md`` and
   ``docs/results.md``, the pages of numbers read from the data.

Whether a file is current is decided from the shipped files themselves (hashes and
fingerprints they record), not from timestamps or a local database, so a fresh clone knows
what is up to date. That is why this is not written on a build tool such as make or doit:
both decide from modification times or a state file that a clone does not carry.

This package sits at the top of the layers (beside :mod:`softgrip_env.cli`): it drives the
FEM, the calibration, the asset writer and reads the tasks' constants.
"""
