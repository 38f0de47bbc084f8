"""Input checks that name the field, the offending value and the valid range."""

import numpy as np


def _first_bad(values: np.ndarray, bad: np.ndarray):
    return values[bad].flat[0] if bad.any() else None


def format_number(value: float) -> str:
    """Readable value: 2,000,000 rather than 2e+06, 0.999 as is, and enough digits that a value
    just outside a bound never reads as the bound (161,000.5, not 161000)."""
    if np.isfinite(value) and abs(value) >= 1e3 and float(value).is_integer():
        return f"{value:,.0f}"
    if np.isfinite(value) and abs(value) >= 1e3:
        return f"{value:,.10g}"
    return f"{value:.10g}"


def check_range(
    name: str,
    value,
    low: float,
    high: float,
    unit: str = "",
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> np.ndarray:
    """Return `value` as a float array, or raise ValueError naming the field and valid range."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r} is not a number") from None
    below = arr <= low if low_open else arr < low
    above = arr >= high if high_open else arr > high
    bad = ~np.isfinite(arr) | below | above
    if bad.any():
        left = "(" if low_open else "["
        right = ")" if high_open else "]"
        suffix = f" {unit}" if unit else ""
        raise ValueError(
            f"{name} = {format_number(_first_bad(arr, bad))}{suffix} is outside the valid "
            f"range {left}{format_number(low)}, {format_number(high)}{right}{suffix}"
        )
    return arr


def check_positive(name: str, value, unit: str = "") -> np.ndarray:
    """Return `value` as a float array, or raise ValueError if any element is not > 0."""
    return check_range(name, value, 0.0, np.inf, unit, low_open=True, high_open=True)


def check_choice(name: str, value: str, choices) -> str:
    """Return `value` if it is one of `choices`, else raise ValueError listing them."""
    if value not in choices:
        options = ", ".join(str(c) for c in choices)
        raise ValueError(f"{name} = {value!r} is not one of: {options}")
    return value
