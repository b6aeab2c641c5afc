"""The kinds of error the harness distinguishes.

* :class:`UserInputError`: something a user gave (a scenario file, an FMU, an agent spec,
  a command-line option) is wrong. The command line turns it into exit code 2 and a
  message naming the file, the field, what was found and what was expected.
* :class:`PlantFailure`: a plant could not advance (FMI error status, NaN or Inf in an
  output, a MuJoCo instability). It ends the current episode, which is counted as a
  plant failure; it never ends the run.
* :data:`NONFINITE_ACTION`: the agent's numerical failure, an action with a NaN or an
  inf. The environment does not pass it to the plant: the episode ends before that step,
  by the agent's failure, never the plant's, and the cell counts it among its
  ``numerical_failures``.
"""

from __future__ import annotations

from typing import Any

EXIT_USER_ERROR = 2
NONFINITE_ACTION = "non-finite action"
"""``info["failure"]`` of an episode that the agent ended with a non-finite action (the
step it asked for was not taken)."""


FOUND_CHARACTERS = 400
"""The most characters of a bad input quoted in its message (a pasted 10,000-value list
is not repeated whole)."""


def _shortened(text: str) -> str:
    """``text``, cut to :data:`FOUND_CHARACTERS` with its full length said where longer."""
    if len(text) <= FOUND_CHARACTERS:
        return text
    return f"{text[:FOUND_CHARACTERS]}… ({len(text):,} characters)"


class UserInputError(Exception):
    """A bad user input, reported with where it is and what was expected; ``also`` holds
    further errors found in the same input, reported in the same message."""

    def __init__(
        self,
        source: str,
        field: str | None = None,
        found: Any = None,
        expected: str | None = None,
        detail: str | None = None,
        also: list[UserInputError] | None = None,
    ) -> None:
        self.source = str(source)
        self.field = field
        self.found = found
        self.expected = expected
        self.detail = detail
        self.also = list(also or [])
        super().__init__(self.message())

    def message(self) -> str:
        parts = [self.source]
        if self.field:
            parts.append(f"field '{self.field}'")
        text = ": ".join(parts)
        said = [f"found {_shortened(repr(self.found))}"] if self.found is not None else []
        said += [f"expected {self.expected}"] if self.expected else []
        if said:
            text += ": " + ", ".join(said)
        if self.detail:
            text += f" ({self.detail})"
        for other in self.also:
            text += "\n  and " + other.message()
        return text


class PlantFailure(Exception):
    """A plant step failed; the episode ends and is counted as a plant failure."""

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(reason)


class PlantFall(PlantFailure):
    """The plant found itself fallen in the middle of a step (the A1's trunk below its
    height or beyond its tilt between two physics ticks): the episode ends as a fall, as
    when the state leaves the task's failure box at the end of a step. ``reason`` is
    ``"fall"``, what the metrics count as one; ``detail`` says what fell and when."""

    def __init__(self, detail: str) -> None:
        super().__init__("fall")
        self.detail = detail
        self.args = (detail,)


class ActionShapeError(ValueError):
    """An agent's ``act`` or ``act_batch`` returned actions of the wrong shape: a bug of
    the agent, found before any plant sees them; it fails the agent's cell (found before
    a run, it is the scenario's :class:`UserInputError`).

    Attributes:
        who: the agent, as messages name it (``agent 'noisy' (drl)``).
        method: ``"act"`` or ``"act_batch"``.
        found, expected: the shapes.
    """

    def __init__(
        self, who: str, method: str, found: tuple[int, ...], expected: tuple[int, ...]
    ) -> None:
        self.who, self.method, self.found, self.expected = who, method, found, expected
        rows = "one row per observation, " if method == "act_batch" else ""
        super().__init__(
            f"{who}: {method} returned actions of shape {found}, expected {expected} "
            f"({rows}one value per plant action)"
        )


class ActionDtypeError(TypeError):
    """An agent's ``act`` or ``act_batch`` returned actions that are not real numbers
    (complex, strings, objects, bools), which a conversion to float64 would drop a part
    of or parse: a bug of the agent, found before any plant sees them; it fails the
    agent's cell (found before a run, it is the scenario's :class:`UserInputError`).

    Attributes:
        who: the agent, as messages name it (``agent 'noisy' (drl)``).
        method: ``"act"`` or ``"act_batch"``.
        dtype: the dtype found, as NumPy names it (``complex128``).
    """

    def __init__(self, who: str, method: str, dtype: str) -> None:
        self.who, self.method, self.dtype = who, method, dtype
        super().__init__(
            f"{who}: {method} returned an action of dtype {dtype}; an action is real "
            "numbers (an integer or floating dtype)"
        )


class DesignError(Exception):
    """The safety design (LMI) is infeasible or its solution fails its checks."""
