"""Plug-in agents whose actions have the wrong shape (the shape tests): the LMI gain
``u = clip(F s)``, returned

* ``WideAgent``: with two extra entries from ``act`` (``(m + 2,)``);
* ``FlatBatchAgent``: right from ``act``, flattened from ``act_batch`` (``(k·m,)``);
* ``LateWideAgent``: right for its first ``ACTIONS_RIGHT`` calls of ``act`` (the check
  before a run passes), then with two extra entries.
"""

import numpy as np

from agents.api import Agent, AgentContext

ACTIONS_RIGHT = 5


class _Gain(Agent):
    trains = False

    def __init__(self, context: AgentContext) -> None:
        super().__init__(context)
        self.gain = context.design.F
        self.low, self.high = context.action_space.low, context.action_space.high

    def gain_action(self, observation: np.ndarray) -> np.ndarray:
        return np.clip(self.gain @ observation, self.low, self.high)


class WideAgent(_Gain):
    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        return np.concatenate([self.gain_action(observation), [0.0, 0.0]])


class FlatBatchAgent(_Gain):
    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        return self.gain_action(observation)

    def act_batch(self, observations, explore, slots=None) -> np.ndarray:
        return np.concatenate([self.gain_action(o) for o in observations])


class LateWideAgent(_Gain):
    def __init__(self, context: AgentContext) -> None:
        super().__init__(context)
        self.calls = 0

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        self.calls += 1
        action = self.gain_action(observation)
        return action if self.calls <= ACTIONS_RIGHT else np.concatenate([action, [0.0, 0.0]])
