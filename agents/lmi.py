"""``lmi``: the model-based controller alone, ``u = clip(F s, bounds)`` (METHOD §2).

``F`` comes from the LMI safety design; nothing is trained.
"""

from __future__ import annotations

import numpy as np

from agents.api import Agent, AgentContext


class LMIAgent(Agent):
    """``u = clip(F s, action bounds)``."""

    name = "lmi"
    trains = False

    def __init__(self, context: AgentContext) -> None:
        super().__init__(context)
        self.gain = np.asarray(context.design.F, dtype=np.float64)
        self.low = np.asarray(context.action_space.low, dtype=np.float64)
        self.high = np.asarray(context.action_space.high, dtype=np.float64)

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        return np.clip(self.gain @ observation, self.low, self.high)
