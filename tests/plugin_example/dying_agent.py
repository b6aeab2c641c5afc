"""A plug-in agent whose process dies on seed 1, as a crashing simulator or an
out-of-memory kill would end it: the LMI gain ``u = clip(F s)``, except that at its 20th
action of seed 1 it ends its own process (``os._exit(1)``).

It reads its seed from its generator, which the runner seeds with
``SeedSequence([seed, 7])`` (:func:`benchmark.run.training.agent_context`).
"""

import os

import numpy as np

from agents.api import Agent, AgentContext

DIE_ON_SEED = 1
DIE_AT_ACTION = 20


class DyingAgent(Agent):
    trains = False

    def __init__(self, context: AgentContext) -> None:
        super().__init__(context)
        self.seed = context.rng.bit_generator.seed_seq.entropy[0]
        self.gain = context.design.F
        self.low, self.high = context.action_space.low, context.action_space.high
        self.actions = 0

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        self.actions += 1
        if self.seed == DIE_ON_SEED and self.actions == DIE_AT_ACTION:
            os._exit(1)
        return np.clip(self.gain @ observation, self.low, self.high)
