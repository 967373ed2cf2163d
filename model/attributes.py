"""Move-request attributes (paper §3.1) and which combinations make sense.

Any combination is allowed except an ownership request together with an
ownership release. Unknown names are refused, not ignored: a controller
that silently drops "immediate" would move a module its client meant only
to move if it could do so at once.
"""

from __future__ import annotations

from collections.abc import Iterable
from enum import Enum


class Attribute(str, Enum):
    SIMPLE = "simple"
    IMMEDIATE = "immediate"
    NOTIFY = "notify"
    NON_DISTURBING = "non_disturbing"
    ACQUIRE = "acquire"
    RELEASE = "release"
    STRAIGHT_LINE = "straight_line"


_NAMES = {a.value: a for a in Attribute}


def parse_attributes(names: Iterable[str]) -> frozenset[Attribute] | str:
    """The attribute set, or the reason the names make no legal request."""
    found: set[Attribute] = set()
    for name in names:
        attr = _NAMES.get(name)
        if attr is None:
            known = ", ".join(_NAMES)
            return f"unknown attribute {name!r} (known: {known})"
        found.add(attr)
    if Attribute.ACQUIRE in found and Attribute.RELEASE in found:
        return "contradictory attributes: acquire and release"
    return frozenset(found)
