"""``sb3_synagent.wrappers``: the bridge from the PettingZoo environments to SB3 (the
self-play ``VecEnv`` with parameter sharing arrives with the multi-agent training issue).

This folder sits at the top level of the repository, as the design card asks, and installs as
``sb3_synagent.wrappers`` through ``package_dir`` in ``setup.cfg``; never import it as a
top-level ``wrappers`` package.
"""
