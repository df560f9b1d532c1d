"""Self-checks for the lab exercises: compare a student's answer with ground truth.

Each ``labNN`` module holds the checks of one lab. A check calls the student's
function on cases whose right answer comes from the simulator or the library,
prints a short confirmation when every case passes, and otherwise raises
:class:`LabCheckError` saying what was expected, what came back and a hint.

Example
-------
>>> from mvp.labs.checks import lab01
>>> lab01.check_circle_radius(lambda ul, ur, L: 0.0)       # doctest: +SKIP
LabCheckError: Exercise 2 (circle_radius): ...
"""

from __future__ import annotations

import math
from typing import Callable

__all__ = ["LabCheckError", "call_student", "fail", "passed", "require_callable", "require_number", "require_pair"]


class LabCheckError(AssertionError):
    """A self-check found a wrong answer; the message says what and gives a hint.

    Attributes
    ----------
    exercise : str
        Which exercise (e.g. ``"Exercise 2 (circle_radius)"``).
    hint : str
        The hint shown to the student (may be empty).
    """

    def __init__(self, exercise: str, problem: str, hint: str = "") -> None:
        self.exercise, self.problem, self.hint = exercise, problem, hint
        text = f"{exercise}: {problem}"
        if hint:
            text += f"\n  Hint: {hint}"
        super().__init__(text)


def fail(exercise: str, problem: str, hint: str = "") -> None:
    """Raise :class:`LabCheckError` for ``exercise``."""
    raise LabCheckError(exercise, problem, hint)


def passed(exercise: str, detail: str = "") -> None:
    """Print the confirmation a student sees when a check passes."""
    print(f"Well done: {exercise} is correct." + (f" {detail}" if detail else ""))


def require_callable(exercise: str, f: object, name: str) -> Callable:
    """Fail with a clear message when the student's answer is not a function."""
    if not callable(f):
        fail(exercise, f"expected a function {name}(...), got {type(f).__name__} {f!r}",
             f"pass the function itself, e.g. check({name}), not the result of calling it")
    return f


def call_student(exercise: str, f: Callable, name: str, *args, **kwargs):
    """Call the student's ``f``; turn "not done yet" and crashes into a :class:`LabCheckError`."""
    require_callable(exercise, f, name)
    shown = ", ".join([*(_short(a) for a in args), *(f"{k}={_short(v)}" for k, v in kwargs.items())])
    try:
        return f(*args, **kwargs)
    except NotImplementedError as exc:
        stub = _raised_in(exc)  # a function of the student's own that ``f`` calls may be the unwritten one
        what = name if stub in (None, getattr(f, "__name__", None)) else f"{stub} (which {name} calls)"
        fail(exercise, f"{what} is not written yet (it still raises NotImplementedError)",
             "replace the `raise NotImplementedError(...)` line in the exercise cell with your code and run that cell again")
    except LabCheckError:
        raise
    except Exception as exc:  # the student's bug: report it as a check failure, with its type and text
        fail(exercise, f"{name}({shown}) raised {type(exc).__name__}: {exc}",
             "run your function on this input in a new cell to see where it fails")


def require_number(exercise: str, value: object, what: str) -> float:
    """The student's value as a float, or a :class:`LabCheckError` saying what came back."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) and not hasattr(value, "__float__"):
        fail(exercise, f"{what} should be a number, got {type(value).__name__} {_short(value)}",
             "return a single float (did you forget the `return`?)" if value is None else "return a single float")
    number = float(value)
    if math.isnan(number):
        fail(exercise, f"{what} is NaN", "look for a division 0/0 or an operation on a missing value")
    return number


def require_pair(exercise: str, value: object, what: str) -> tuple[float, float]:
    """The student's value as a pair of floats, or a :class:`LabCheckError` saying what came back."""
    sequence = isinstance(value, (tuple, list)) or getattr(value, "ndim", None) == 1  # tuple, list or 1-d array
    if not sequence or len(value) != 2:
        fail(exercise, f"{what} should be a pair of two numbers, got {type(value).__name__} {_short(value)}",
             "end the function with `return a, b`")
    return (require_number(exercise, value[0], f"the first value of {what}"),
            require_number(exercise, value[1], f"the second value of {what}"))


def _raised_in(exc: BaseException) -> str | None:
    """Name of the function whose code raised ``exc`` (the innermost frame of its traceback)."""
    tb = exc.__traceback__
    if tb is None:
        return None
    while tb.tb_next is not None:
        tb = tb.tb_next
    return tb.tb_frame.f_code.co_name


def _short(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
