"""Which variables a run records: ``--record`` patterns matched against the components' variables.

A pattern is ``component.variable`` with shell wildcards (``plant.*``, ``controller.tau_*``). A pattern
with a wildcard matches the outputs and the locals of a component (``*`` alone: every output); a name
without one may name any variable of any causality, a parameter included (``plant.tau_max``), so that a
constant a later analysis needs travels with the results. A pattern that matches nothing is an error, not
an empty column set.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Iterable, Mapping, Sequence

WILDCARDS = frozenset("*?[")
RECORDED_TYPES = ("Real", "Integer", "Enumeration", "Boolean", "String")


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
    exact = {p for p in patterns if not has_wildcard(p)}
    wild = [p for p in patterns if has_wildcard(p)]
    for component, component_variables in variables.items():
        for var in component_variables:
            if var.type not in RECORDED_TYPES:
                continue
            qualified = f"{component}.{var.name}"
            matched = None
            if qualified in exact:
                matched = qualified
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
    unmatched = [p for p in unmatched if not (has_wildcard(p) and any(
        fnmatch.fnmatchcase(f"{c}.{v.name}", p) for c, v in chosen))]  # fmt: skip
    return chosen, unmatched
