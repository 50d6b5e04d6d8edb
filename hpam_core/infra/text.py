"""Plain-text output shared by the library (figure notes) and the CLI."""

from __future__ import annotations


def format_table(headers: list[str], rows: list[list], fmt: str = "{:>12}") -> str:
    """A plain fixed-width text table."""
    w = max(12, *(len(h) + 2 for h in headers))
    f = "{:>" + str(w) + "}"
    lines = ["".join(f.format(h) for h in headers), "".join(f.format("-" * (w - 2)) for _ in headers)]
    for r in rows:
        lines.append("".join(f.format(x if isinstance(x, str) else f"{x:.6g}") for x in r))
    return "\n".join(lines)
