"""Which variables a run records: ``--record`` patterns matched against the components' variables.

A pattern is ``component.variable`` with shell wildcards (``plant.*``, ``controller.tau_*``). A name that some
variable has exactly is taken literally first, so that Modelica names (``x[1]``, ``der(x)``, ``a.b[2,3]``)
are not read as patterns (``[1]`` would be a character class); the wildcards apply only to a pattern that
names no variable exactly. A pattern
with a wildcard matches the outputs and the locals of a component (``*`` alone: every output); a name
without one may name any variable of any causality, a parameter included (``plant.tau_max``), so that a
constant a later analysis needs travels with the results. A pattern that matches nothing is an error, not
an empty column set, and its message suggests the closest names (:func:`unmatched_text`).
"""

from __future__ import annotations

import fnmatch
from collections.abc import Iterable, Mapping, Sequence

from . import types
from .errors import did_you_mean

WILDCARDS = frozenset("*?[")
RECORDED_TYPES = types.RECORDED


def has_wildcard(pattern: str) -> bool:
    return any(ch in WILDCARDS for ch in pattern)


def select_columns(
    variables: Mapping[str, Iterable], patterns: Sequence[str]
) -> tuple[list[tuple[str, object]], list[str]]:
    """``(component, variable)`` pairs to record, in component then declaration order, and the patterns
    that matched nothing. ``variables`` maps each component to its model variables (fmpy ScalarVariable-like:
    ``name``, ``causality``, ``type``)."""
    chosen: list[tuple[str, object]] = []
    hit: set[str] = set()
    variables = {component: list(vs) for component, vs in variables.items()}
    names = set()  # every exact name a pattern may be (a variable, an array whole)
    for component, component_variables in variables.items():
        for var in component_variables:
            names.add(f"{component}.{var.name}")
            array = getattr(var, "array", None)
            if array is not None:
                names.add(f"{component}.{array.name}")
    exact = {p for p in patterns if p in names or not has_wildcard(p)}
    wild = [p for p in patterns if p not in exact]
    for component, component_variables in variables.items():
        for var in component_variables:
            qualified = f"{component}.{var.name}"
            array = getattr(var, "array", None)  # an element of an array: the array's name records it whole
            whole = f"{component}.{array.name}" if array is not None else None
            matched = None
            if qualified in exact:
                matched = qualified  # any type: one the results cannot hold is refused by name (unrecordable)
            elif whole in exact:
                matched = whole
            elif var.type not in RECORDED_TYPES:
                continue
            elif var.causality in ("output", "local"):
                for p in wild:
                    if p == "*" and var.causality != "output":
                        continue  # "*" alone: the outputs (locals are internal unless asked for)
                    if fnmatch.fnmatchcase(qualified, p):
                        matched = p
                        break
            if matched is not None:
                hit.add(matched)
                chosen.append((component, var))
    unmatched = [p for p in patterns if p != "*" and p not in hit]
    # A wildcard pattern also counts as hit if any chosen column matches it (the first pattern won above).
    unmatched = [p for p in unmatched if not (p in wild and any(
        fnmatch.fnmatchcase(f"{c}.{v.name}", p) for c, v in chosen))]  # fmt: skip
    return chosen, unmatched


def unrecordable(chosen: Sequence[tuple[str, object]]) -> str | None:
    """The first chosen variable whose type results cannot hold, as text for an error; None if none."""
    for component, var in chosen:
        if var.type not in RECORDED_TYPES:
            return f"{component}.{var.name} is of type {var.type}, which results.csv does not record"
    return None


def _plain(name: str) -> str:
    return "".join(ch for ch in name if not ch.isspace() and ch not in "'\"")


def unmatched_text(variables: Mapping[str, Iterable], unmatched: Sequence[str]) -> str:
    """The patterns that matched nothing, each with the closest names: ``"plant.xx (did you mean
    'plant.x'?)"``; a pattern whose component is unknown gets the closest components."""
    variables = {component: list(vs) for component, vs in variables.items()}
    parts = []
    for pattern in unmatched:
        component, dot, rest = pattern.partition(".")
        if dot and not has_wildcard(component) and component not in variables:
            parts.append(pattern + did_you_mean(component, variables))
            continue
        names = [f"{c}.{v.name}" for c, vs in variables.items() for v in vs if v.type in RECORDED_TYPES]
        # the same name but for spaces or quotes (``x[1, 2]`` for ``x[1,2]``) first: difflib alone may miss it
        same = [n for n in names if _plain(n) == _plain(pattern)]
        parts.append(pattern + did_you_mean(pattern, same + names))
    return ", ".join(parts)
