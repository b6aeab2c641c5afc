"""A third-party agent: ``u = clip(gain · F s)``, the LMI gain scaled by an option.

Name it in a scenario as ``agent: tests.plugin_example.my_agent:ScaledGainAgent`` (any
importable ``package.module:Class`` works), with ``options: {gain: 0.8}``.
"""

import numpy as np

from agents.api import Agent, AgentContext, Option


class ScaledGainAgent(Agent):
    name = "scaled_gain"
    trains = False  # evaluated once; observe/update/save/load keep the defaults

    @classmethod
    def option_schema(cls, context: AgentContext) -> dict[str, Option]:
        return {"gain": Option(1.0, (float,), "factor on the LMI gain F", low=0.0)}

    def __init__(self, context: AgentContext) -> None:
        super().__init__(context)  # checks context.options into self.options
        self.gain = self.options["gain"] * context.design.F
        self.low, self.high = context.action_space.low, context.action_space.high

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        return np.clip(self.gain @ observation, self.low, self.high)
