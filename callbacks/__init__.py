"""``sb3_synagent.callbacks``: SB3 callbacks. ``ResumableCheckpoint`` and ``resume``
(``checkpoint.py``); ``ImitationEval`` and Optuna's ``TrialEval`` (``evaluation.py``);
``TrainToFilter`` (``filtering.py``); ``CriticWarmup`` (``warmup.py``); ``EpisodeTerms``
(``logging.py``: every reward factor and deviation per episode); ``DAggerSchedule``
(``dagger.py``: DAgger's teacher probability and loss weights per round); ``RewardSwitch``
(``reward_switch.py``: Stage III's imitation reward before round L, the trajectory one after).

Installed as ``sb3_synagent.callbacks`` through ``package_dir`` in ``setup.cfg``.
"""
