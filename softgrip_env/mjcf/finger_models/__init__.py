"""Finger models behind one interface (:class:`~softgrip_env.mjcf.finger_models.base.FingerModel`),
one module each, listed in :mod:`~softgrip_env.mjcf.finger_models.registry`."""
