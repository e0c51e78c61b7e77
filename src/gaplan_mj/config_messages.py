"""How a scenario error is put in one line: the key as the user wrote it (no pydantic
branch names), the value at fault, and a did-you-mean for unknown keys."""

from __future__ import annotations

import difflib
from typing import Any

#: Union branch tags (`gaplan_mj.config.Where`), left out of an error's key.
TAGS = {"xy", "name"}


def did_you_mean(key: str, options: list[str]) -> str:
    m = difflib.get_close_matches(key, options, n=1, cutoff=0.6)
    return f" (did you mean '{m[0]}'?)" if m else f"; valid keys: {', '.join(sorted(options))}"


def format_loc(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part in ("function-after", "tuple", "list") or part in TAGS or str(part).startswith("function-"):
            continue
        else:
            out += ("." if out else "") + str(part)
    return out


def resolve_value(raw: dict, loc: tuple) -> Any:
    node: Any = raw
    for part in loc:
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            return None
    return node
