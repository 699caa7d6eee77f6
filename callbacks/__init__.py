"""``sb3_synagent.callbacks``: SB3 callbacks (DAgger schedule, reward switch, train-to-filter,
evaluation, Optuna pruning) as the training issues bring them.

Installed as ``sb3_synagent.callbacks`` through ``package_dir`` in ``setup.cfg``.
"""
