"""``DAggerSchedule``: each round's teacher probability and loss weights, set and logged.

A :class:`~sb3_synagent.algos.dagger.DAggerPPO` sets its round's beta and weights at the start
of every rollout (:meth:`~sb3_synagent.algos.dagger.DAggerPPO.begin_round`, so a bare
``learn`` schedules correctly); this callback records them with the rollout's figures:
``dagger/round``, ``dagger/beta``, ``dagger/w_policy``, ``dagger/w_value``, ``dagger/w_bc``,
``dagger/teacher_fraction`` (the share of samples the teachers actually executed),
``dagger/ev_ema`` and ``dagger/actor_gate`` (1 once the ``intermimic`` gate opened). Subclass
it and override ``weights`` to drive another schedule.
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from sb3_synagent.algos.schedules import LossWeights


class DAggerSchedule(BaseCallback):
    def weights(self) -> LossWeights:
        """The round's weights (default: the algorithm's own schedule)."""
        return self.model.begin_round()  # type: ignore[attr-defined]

    def _on_rollout_start(self) -> None:
        self.model.weights = self.weights()  # type: ignore[attr-defined]

    def _on_rollout_end(self) -> None:
        model = self.model
        w = model.weights  # type: ignore[attr-defined]
        self.logger.record("dagger/round", model.round)  # type: ignore[attr-defined]
        for name, value in w.as_dict().items():
            self.logger.record("dagger/" + ("beta" if name == "beta" else f"w_{name}"), value)
        acted = model.rollout_buffer.extras["teacher_acted"]  # type: ignore[attr-defined]
        self.logger.record("dagger/teacher_fraction", float(np.mean(acted)))
        self.logger.record("dagger/ev_ema", model.gate.ev_ema)  # type: ignore[attr-defined]
        self.logger.record("dagger/actor_gate", float(model.gate.opened_at is not None))  # type: ignore[attr-defined]

    def _on_step(self) -> bool:
        return True
