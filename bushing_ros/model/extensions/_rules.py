"""Reading one member's block of a flat parameter mapping, with the base model's error messages."""

from .. import params as _params


def block(flat: dict, source: str, member: str, known: tuple):
    """The member's {key: value} (without prefix), or None when absent or `enabled: false`."""
    prefix = f"model.{member}."
    sub = {k[len(prefix):]: v for k, v in flat.items() if k.startswith(prefix)}
    if not sub:
        return None
    for key in sub:
        if key not in known and key != "enabled":
            _params._fail(source, prefix + key, f"is not a parameter of {member} "
                          f"(known: {', '.join(known)}, enabled)")
    enabled = sub.pop("enabled", True)
    if not isinstance(enabled, bool):
        _params._fail(source, prefix + "enabled", f"must be true or false, got {enabled!r}")
    if not enabled:
        return None
    for key in known:
        if key not in sub:
            _params._fail(source, prefix + key, f"is required when {member} is on")
    return sub


def number(source, member, key, value, lo=None, hi=None, lo_open=False, hi_open=False,
           unit=""):
    name = f"model.{member}.{key}"
    v = _params._number(source, name, value)
    unit = f" {unit}" if unit else ""
    if lo is not None and (v < lo or (lo_open and v == lo)):
        _params._fail(source, name, f"must be {'>' if lo_open else '>='} {lo:g}{unit}, got {v!r}")
    if hi is not None and (v > hi or (hi_open and v == hi)):
        _params._fail(source, name, f"must be {'<' if hi_open else '<='} {hi:g}{unit}, got {v!r}")
    return v


def scales(units: dict):
    """(units per metre, newtons per force unit, seconds per time unit)."""
    return (_params.DISPLACEMENT_UNITS[units["displacement"]],
            1.0 / _params.FORCE_UNITS[units["force"]],
            1.0 / _params.TIME_UNITS[units["time"]])


def per_m(units_name: str) -> float:
    return _params.DISPLACEMENT_UNITS[units_name]
