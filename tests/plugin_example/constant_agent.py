"""A plug-in agent whose action is an option, ``u = clip(value)``: the inner agent of the
wrapper tests, whose proposals are then known exactly. It keeps the ``explore`` argument
of each call (``explored``), so a test sees what a wrapper asked of it.

Name it as ``agent: tests.plugin_example.constant_agent:ConstantAgent`` with
``options: {value: [1.5]}`` (one number per action).
"""

import numpy as np

from agents.api import Agent, AgentContext, Option


class ConstantAgent(Agent):
    name = "constant"
    trains = False

    @classmethod
    def option_schema(cls, context: AgentContext) -> dict[str, Option]:
        return {"value": Option([0.0], (list,), "the action, one number per action", item=float)}

    def __init__(self, context: AgentContext) -> None:
        super().__init__(context)
        space = context.action_space
        self.action = np.clip(
            np.asarray(self.options["value"], dtype=np.float64), space.low, space.high
        )
        self.explored: list[object] = []

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        self.explored.append(explore)
        return self.action.copy()
