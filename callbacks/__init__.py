"""``sb3_synagent.callbacks``: SB3 callbacks. Now: ``ResumableCheckpoint`` and ``resume``
(``checkpoint.py``); the DAgger schedule, reward switch, train-to-filter, evaluation and Optuna
pruning arrive with the training issues.

Installed as ``sb3_synagent.callbacks`` through ``package_dir`` in ``setup.cfg``.
"""
