"""The issues' targets beside what a benchmark measured: printed, never asserted (the machines
here are shared and noisy; see the README's benchmark section)."""


def report_targets(rows) -> None:
    """One line per (what, measured, "≥" or "≤", target, format) row: met or missed."""
    print("targets (issue text; this run):")
    for what, measured, sense, target, fmt in rows:
        if measured is None:
            continue
        met = measured >= target if sense == "≥" else measured <= target
        verdict = "met" if met else "MISSED"
        print(f"    {what:<36} {fmt(measured):>14}  target {sense} {fmt(target):<12} {verdict}")
