"""The one switch between reader budget (the default) and smoke budget (tests):
DDPG_SAC_LITE_BUDGET=smoke.

Notebooks write their step counts as budget(reader=..., smoke=...): a reader gets a
few minutes of training that shows learning; `pytest --nbval-lax notebooks/` sets the
smoke budget (notebooks/conftest.py) and checks that every cell runs.
"""
from __future__ import annotations

import os

ENV_VAR = "DDPG_SAC_LITE_BUDGET"
BUDGETS = ("reader", "smoke")


def current() -> str:
    value = os.environ.get(ENV_VAR, "reader").strip().lower()
    if value not in BUDGETS:
        raise ValueError(f"{ENV_VAR}={value!r}: choose 'reader' (default) or 'smoke'")
    return value


def budget(reader, smoke):
    """`reader` at reader budget, `smoke` at smoke budget."""
    return smoke if current() == "smoke" else reader
