"""Size limits checked before a run allocates: a table that would not fit in
memory is refused with its size and the budget, never met as a MemoryError later.

The budget is ``MEMORY_BUDGET_BYTES`` (2 GiB), or the environment variable
``EVCOSIM_MEMORY_BUDGET_BYTES``; a table costs rows x columns x 8 bytes (float64).
"""

from __future__ import annotations

import os

from .errors import ConfigError

MEMORY_BUDGET_BYTES = 2 * 1024 ** 3


def memory_budget() -> int:
    """The budget [bytes] for one table of a run."""
    env = os.environ.get("EVCOSIM_MEMORY_BUDGET_BYTES", "")
    try:
        return int(float(env)) if env else MEMORY_BUDGET_BYTES
    except ValueError:
        raise ConfigError(f"got {env!r}", key="EVCOSIM_MEMORY_BUDGET_BYTES", source="environment",
                          allowed="a number of bytes") from None


def check_table(what: str, rows: float, columns: int, *, key: str, source=None, line=None,
                remedy: str = "") -> None:
    """Refuse a table of ``rows`` x ``columns`` float64 larger than the budget;
    the error names ``key`` (the setting that makes it large)."""
    budget = memory_budget()
    need = float(rows) * max(int(columns), 1) * 8
    if need > budget:
        raise ConfigError(f"{what} would need {rows:.3g} rows x {columns} columns x 8 B = {need:.3g} B, more "
                          f"than the memory budget of {budget:.3g} B"
                          f"{'; ' + remedy if remedy else ''}", key=key, source=source, line=line,
                          allowed=f"at most {budget / (8 * max(int(columns), 1)):.3g} rows "
                          f"(EVCOSIM_MEMORY_BUDGET_BYTES sets the budget)")
