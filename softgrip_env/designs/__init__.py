"""Design studies: any finger design through FEM sweeps, a fit and a grasp evaluation, on one or many machines.

A design (:mod:`~softgrip_env.designs.design`) is a TOML or JSON file naming the finger's
geometry, its material, the gripper layout and the FEM mesh; it has a content hash of its
canonical form. A study (:mod:`~softgrip_env.designs.study`) runs, for every design, the stages

1. ``sweep``: FEM pressure sweeps, free and (where asked) against the ball at each spacing
   (:mod:`~softgrip_env.designs.fem_adapter`, the one module that calls the FEM);
2. ``fit``: the chosen finger model's ``ActuationParams`` and the stress surrogates fitted to
   those sweeps (:func:`softgrip_env.calibration.fit.fit_actuation`);
3. ``evaluate``: per spacing and object, in MuJoCo, the contact onset and the grip capacity at
   each pressure (:mod:`~softgrip_env.designs.evaluate`),

each stage a set of tasks run by an engine (:mod:`~softgrip_env.designs.engines`: sequential in
process, or Ray) and cached on disk by content hash (:mod:`~softgrip_env.designs.cache`), so a
rerun skips finished work. The results are one table (:mod:`~softgrip_env.designs.table`) and two
plots (:mod:`~softgrip_env.designs.plots`). The optimiser (:mod:`~softgrip_env.designs.optimize`)
searches finger fields with Optuna, each trial a design through the same stages. Commands:
``softgrip design-study`` (:mod:`~softgrip_env.designs.command`) and ``softgrip design-optimize``
(:mod:`~softgrip_env.designs.optimize_command`).

This package sits at the top of the layers beside :mod:`softgrip_env.pipeline`: it drives the
FEM, the calibration and the MuJoCo scenes of the experiments.
"""
