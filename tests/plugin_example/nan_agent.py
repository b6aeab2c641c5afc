"""A plug-in agent whose policy has diverged: it returns NaN on every action of seed 1
and the LMI gain ``u = clip(F s)`` otherwise. Its seed is read as in
:mod:`tests.plugin_example.dying_agent`."""

import numpy as np

from agents.api import Agent, AgentContext

NAN_ON_SEED = 1


class NaNAgent(Agent):
    trains = False

    def __init__(self, context: AgentContext) -> None:
        super().__init__(context)
        self.nan = context.rng.bit_generator.seed_seq.entropy[0] == NAN_ON_SEED
        self.gain = context.design.F
        self.low, self.high = context.action_space.low, context.action_space.high

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        if self.nan:
            return np.full(len(self.low), np.nan)
        return np.clip(self.gain @ observation, self.low, self.high)
