"""``simplex``: runtime assurance around any agent (Sha, "Using Simplicity to Control
Complexity", IEEE Software 2001).

The inner agent (``inner``, any agent with its options) acts until the design's linear
model predicts that its action takes the next state out of the sub-level set
``Ω_c = {s : sᵀPs ≤ c}``; from then on a verified fallback acts (``fallback``, by default
``lmi``: ``clip(residual_gain · F s)``), until the state has been ``return_steps``
steps in a row inside the smaller set ``Ω_r = {s : sᵀPs ≤ r}``, ``r = return_level``.
One step at state ``s``, on the inner agent at its start::

    on the fallback:  inside ← inside + 1 if sᵀPs ≤ r else 0
                      inside ≥ return_steps → back on the inner agent
    on the inner:     u = inner.act(s);  s⁺ = A s + B u
                      s⁺ᵀ P s⁺ > c → on the fallback (inside ← 0)
    apply u on the inner agent, fallback.act(s) on the fallback

The inner agent is asked for an action only on the steps it may act, so a step on the
fallback costs the fallback's action, and a step on the inner agent costs the inner
agent's plus one prediction. It learns from the transitions taken, the fallback's
actions included (:class:`~agents.wrapped.WrapperAgent`): an off-policy learner is fed
actions it did not choose near the boundary of ``Ω_c``, and sees fewer transitions
leaving it, so it learns less about what lies outside.

Episodes: the switching state belongs to an episode. Training episodes (acts with
``explore=True``, one episode at a time) are found from the transitions observed: the
next one starts after a terminated transition, or when the observation acted on is not
the one the last transition ended in (a truncated episode's restart). Evaluation
episodes (``explore=False``) keep their own states, one per *slot*, so that an
evaluation between two training steps leaves the training episode's state as it was:
:meth:`SimplexAgent.act` is slot 0, :meth:`SimplexAgent.act_batch` takes the slot of each
row (``slots``, the episodes stepped in lockstep), and :meth:`SimplexAgent.start_episode`
starts a slot's next episode. A batch of several rows without their slots is refused:
the rows alone do not say which episode each continues.

Figures (:mod:`agents.assurance_metrics`): :meth:`SimplexAgent.step_record` says whether
the last actions were the fallback's; :meth:`SimplexAgent.diagnostics` counts steps,
fallback steps and switches since construction and since :meth:`SimplexAgent.reset_diagnostics`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np

from agents.api import AgentContext, Option
from agents.assurance_metrics import simplex_metrics
from agents.envelope import PredictedLevel
from agents.registry import resolve_agent_class
from agents.wrapped import WrapperAgent, agent_spec_option
from benchmark.errors import UserInputError

ON_FALLBACK = {False: np.zeros(1, dtype=bool), True: np.ones(1, dtype=bool)}
"""The record of one step (read-only copies are handed out)."""


@dataclass
class SwitchState:
    """The switching state of one episode.

    Attributes:
        on_fallback: whether the fallback acts.
        inside: steps in a row on the fallback inside ``Ω_r``.
    """

    on_fallback: bool = False
    inside: int = 0


@dataclass(frozen=True)
class SwitchingRule:
    """The rule of the module docstring: ``c = level``, ``r = return_level``,
    ``k = return_steps``."""

    level: float
    return_level: float
    return_steps: int

    def begin_step(self, state: SwitchState, level_now: float) -> None:
        """On the fallback: count the steps inside ``Ω_r`` (``level_now = sᵀPs``), and
        go back to the inner agent after ``k`` in a row."""
        state.inside = state.inside + 1 if level_now <= self.return_level else 0
        if state.inside >= self.return_steps:
            state.on_fallback, state.inside = False, 0

    def check(self, state: SwitchState, level_predicted: float) -> None:
        """On the inner agent: switch to the fallback when the predicted next state's
        level ``s⁺ᵀPs⁺`` exceeds ``c``."""
        if level_predicted > self.level:
            state.on_fallback = True


@dataclass
class SwitchCounts:
    """Steps, steps on the fallback, and switches to it."""

    steps: int = 0
    fallback_steps: int = 0
    switches: int = 0


class SimplexAgent(WrapperAgent):
    """The simplex architecture around ``inner`` (see the module docstring)."""

    name = "simplex"
    agent_specs: ClassVar[tuple[str, ...]] = ("inner", "fallback")

    @classmethod
    def option_schema(cls, context: AgentContext) -> dict[str, Option]:
        return {
            "inner": agent_spec_option(None, "the agent that acts while its action is safe"),
            "fallback": agent_spec_option(
                "lmi",
                "the verified controller that acts after a switch (an agent that does not train)",
            ),
            "level": Option(
                0.9, (float,), "c: switch when the predicted s'ᵀPs' exceeds it", low=0, high=1
            ),
            "return_level": Option(
                0.5,
                (float,),
                "r ≤ c: the level set that brings the inner agent back",
                low=0,
                high=1,
            ),
            "return_steps": Option(
                10, (int,), "steps in a row inside the return level before switching back", low=1
            ),
        }

    @classmethod
    def checked_options(cls, context: AgentContext) -> dict[str, Any]:
        """The options, with ``return_level ≤ level`` and a fallback that does not train."""
        options = super().checked_options(context)
        if options["return_level"] > options["level"]:
            raise UserInputError(
                cls.source(),
                field="options.return_level",
                found=options["return_level"],
                expected=f"a level ≤ options.level ({options['level']})",
            )
        if resolve_agent_class(options["fallback"]["agent"]).trains:
            raise UserInputError(
                cls.source(),
                field="options.fallback.agent",
                found=options["fallback"]["agent"],
                expected="an agent that does not train (a verified controller, e.g. lmi)",
            )
        return options

    def __init__(self, context: AgentContext) -> None:
        super().__init__(context)
        self.fallback = self.build(self.options["fallback"])
        design = context.design
        self.P = np.asarray(design.P, dtype=np.float64)
        o = self.options
        self.rule = SwitchingRule(o["level"], o["return_level"], o["return_steps"])
        self.predicted_level = PredictedLevel(design)
        self._training = SwitchState()
        self._slots: list[SwitchState] = [SwitchState()]  # evaluation episodes
        self._expected: np.ndarray | None = None  # where the last observed transition ended
        self._ended = False
        self._last_fallback = np.zeros(0, dtype=bool)
        self._total = SwitchCounts()
        self._window_start = SwitchCounts()  # the totals at the last reset_diagnostics
        self._in_training = SwitchCounts()  # of the acts with explore=True

    def start_episode(self, slot: int = 0) -> None:
        """Start the next evaluation episode (``explore=False``) of ``slot`` on the inner
        agent (and start it in the inner agent and the fallback)."""
        while len(self._slots) <= slot:
            self._slots.append(SwitchState())
        self._slots[slot] = SwitchState()
        super().start_episode(slot)
        self.fallback.start_episode(slot)

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        s = observation
        if explore:
            if self._expected is not None:
                if self._ended or not np.array_equal(s, self._expected):
                    self._training = SwitchState()
                self._expected = None
            state = self._training
        else:
            state = self._slots[0]
        was_on_fallback = state.on_fallback
        if state.on_fallback:
            self.rule.begin_step(state, s @ self.P @ s)
        if not state.on_fallback:
            action = self.inner.act(s, explore)
            self.rule.check(state, self.predicted_level(s, action))
        if state.on_fallback:
            action = self.fallback.act(s, explore=False)
        switched = state.on_fallback and not was_on_fallback
        self._count_one(state.on_fallback, switched)
        if explore:
            counts = self._in_training
            counts.fallback_steps += state.on_fallback
            counts.switches += switched
        return action

    def act_batch(
        self, observations: np.ndarray, explore: bool, slots: np.ndarray | None = None
    ) -> np.ndarray:
        """Actions ``(N, m)`` of evaluation episodes in lockstep: row ``i`` continues the
        episode of slot ``slots[i]`` (module docstring). The inner agent's and the
        fallback's ``act_batch`` each run once, on the rows they act for.

        Raises:
            ValueError: several rows without ``slots``, or with ``explore=True`` (training
                is one episode).
        """
        obs = np.asarray(observations, dtype=np.float64)
        if slots is None and len(obs) <= 1:
            slots = np.zeros(len(obs), dtype=np.int64)
        if slots is None or (explore and len(obs) > 1):
            raise ValueError(
                "simplex keeps a switching state per episode: act_batch needs each row's "
                "slot (act_batch(observations, explore=False, slots=...)) and "
                "start_episode(slot) when a slot starts an episode"
            )
        if explore:
            return self.act(obs[0], explore)[None]
        slots = np.asarray(slots, dtype=np.int64)
        for slot in slots:
            if slot >= len(self._slots):
                self.start_episode(int(slot))
        states = [self._slots[slot] for slot in slots]
        was = np.array([state.on_fallback for state in states], dtype=bool)
        levels = np.einsum("ij,jk,ik->i", obs, self.P, obs)
        for j in np.flatnonzero(was):
            self.rule.begin_step(states[j], levels[j])
        asks = np.array([not state.on_fallback for state in states], dtype=bool)
        actions = np.empty((len(obs), self.context.spec.n_action))
        if asks.any():
            proposed = self.inner.act_batch(obs[asks], explore, slots[asks])
            predicted = self.predicted_level.batch(obs[asks], proposed)
            for j, level in zip(np.flatnonzero(asks), predicted, strict=True):
                self.rule.check(states[j], level)
            actions[asks] = proposed
        on = np.array([state.on_fallback for state in states], dtype=bool)
        if on.any():
            actions[on] = self.fallback.act_batch(obs[on], False, slots[on])
        self._count(on, was)
        return actions

    def _count_one(self, fallback: bool, switched: bool) -> None:
        self._last_fallback = ON_FALLBACK[fallback]
        counts = self._total
        counts.steps += 1
        counts.fallback_steps += fallback
        counts.switches += switched

    def _count(self, fallback: np.ndarray, was_on_fallback: np.ndarray) -> None:
        self._last_fallback = fallback
        counts = self._total
        counts.steps += len(fallback)
        counts.fallback_steps += int(np.count_nonzero(fallback))
        counts.switches += int(np.count_nonzero(fallback & ~was_on_fallback))

    def observe(
        self,
        observation: np.ndarray,
        action: np.ndarray,
        next_observation: np.ndarray,
        terminated: bool,
    ) -> None:
        super().observe(observation, action, next_observation, terminated)
        self._expected = np.array(next_observation, dtype=np.float64)
        self._ended = bool(terminated)

    def step_record(self) -> dict[str, np.ndarray]:
        """The last call's record: ``fallback`` (bool, one per row; one entry after
        :meth:`act`), whether the action was the fallback's."""
        return {"fallback": self._last_fallback.copy()}

    def episode_figures(
        self, records: Mapping[str, np.ndarray], control_period: float
    ) -> dict[str, float]:
        """Switches, switch rate, fallback share and time to the first switch of one
        evaluation episode (:func:`agents.assurance_metrics.simplex_metrics`)."""
        return simplex_metrics(records["fallback"], control_period)

    def training_counts(self) -> dict[str, float]:
        """Over the training acts (``explore=True``) so far: ``fallback_steps``, the steps
        the fallback acted on, and ``switches``, the switches to it."""
        counts = self._in_training
        return {"fallback_steps": float(counts.fallback_steps), "switches": float(counts.switches)}

    def diagnostics(self) -> dict[str, float]:
        """Counts over all acts: ``steps``, ``fallback_steps`` and ``switches`` since the
        last :meth:`reset_diagnostics` (or construction), and ``total_steps``,
        ``total_fallback_steps``, ``total_switches`` since construction."""
        total, start = self._total, self._window_start
        return {
            "steps": float(total.steps - start.steps),
            "fallback_steps": float(total.fallback_steps - start.fallback_steps),
            "switches": float(total.switches - start.switches),
            "total_steps": float(total.steps),
            "total_fallback_steps": float(total.fallback_steps),
            "total_switches": float(total.switches),
        }

    def reset_diagnostics(self) -> None:
        """Start the counts of :meth:`diagnostics` since the last reset anew."""
        self._window_start = replace(self._total)
