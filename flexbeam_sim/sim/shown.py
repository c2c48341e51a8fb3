"""
How a limit is written for a user: rounded toward zero, so that it is accepted.

What the log and a refusal say a limit is, a user copies into a command or
a parameter.  Rounded to nearest it can stand above the limit:
"max_torque 0.01892" stood for 0.018916 N m and was refused (issue 28,
item 10).
"""
from __future__ import annotations

from decimal import Decimal
from decimal import ROUND_DOWN
import math


def shown_limit(limit: float, digits: int = 4) -> str:
    """Write a limit to `digits` significant digits, rounded toward zero."""
    if not math.isfinite(limit) or limit == 0.0:
        return f'{limit:g}'
    exact = Decimal(repr(limit))
    step = Decimal(1).scaleb(exact.adjusted() - digits + 1)
    return f'{float(exact.quantize(step, rounding=ROUND_DOWN)):g}'
