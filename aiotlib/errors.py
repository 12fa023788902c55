"""Exceptions that carry a one-line message naming the offending parameter, and the type checks
that raise them before a bad value reaches numpy."""

from __future__ import annotations

import numbers
import os

import numpy as np


class ConfigError(ValueError):
    """A configuration value, deployment field or command-line argument is invalid."""


class SolverError(RuntimeError):
    """A numerical solver returned a solution that failed verification."""


def require_real(value: object, name: str) -> None:
    """Raise :class:`ConfigError` naming ``name`` unless ``value`` is a real number (not a bool,
    string, array or None). The value itself is left as it is."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{name}={value!r} must be a real number, not {type(value).__name__}")


def require_int(value: object, name: str, minimum: int | None = None) -> None:
    """Raise :class:`ConfigError` naming ``name`` unless ``value`` is an integer (not a bool), at least ``minimum``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise ConfigError(f"{name}={value!r} must be an integer, not {type(value).__name__}")
    if minimum is not None and value < minimum:
        raise ConfigError(f"{name}={value!r} must be >= {minimum}")


def require_vector(value: object, name: str, length: int | None = None) -> np.ndarray:
    """``np.asarray(value)`` if it is a 1-D array of finite real numbers (of ``length`` if given),
    else :class:`ConfigError` naming ``name``. The array is not copied or converted."""
    a = np.asarray(value)
    if a.ndim != 1 or a.dtype.kind not in "iuf":
        raise ConfigError(f"{name} must be a 1-D array of numbers, got shape {a.shape} and dtype {a.dtype}")
    if length is not None and a.shape[0] != length:
        raise ConfigError(f"{name} has {a.shape[0]} entries, expected {length}")
    if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
        raise ConfigError(f"{name} has non-finite entries (NaN or inf)")
    return a


def require_instance(value: object, cls: type, name: str, what: str | None = None) -> None:
    """Raise :class:`ConfigError` ("<name> must be a <what>, not <type>") unless ``value`` is an
    instance of ``cls``; ``what`` defaults to the class name."""
    if not isinstance(value, cls):
        label = cls.__name__ if what is None else what
        article = "an" if label[:1].lower() in "aeiou" else "a"
        raise ConfigError(f"{name} must be {article} {label}, not {type(value).__name__}")


def physical_memory_bytes() -> int:
    """Physical memory of this machine, bytes (falls back to 8 GiB where unknown)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 8 * 2**30


def check_memory(need_bytes: float, what: str, advice: str, budget_bytes: int | None = None) -> None:
    """Raise :class:`ConfigError` ("<what> and needs X GiB, more than the Y GiB allowed on this
    machine; <advice>") where ``need_bytes`` exceed ``budget_bytes`` (default: half the physical memory)."""
    if budget_bytes is None:
        budget_bytes = physical_memory_bytes() // 2
    if need_bytes > budget_bytes:
        raise ConfigError(f"{what} and needs {gib_text(need_bytes)}, more than the {budget_bytes / 2**30:.1f} GiB "
                          f"allowed on this machine; {advice}")


def count_text(n: int) -> str:
    """A count for a message: ``"1,600"``; from 10^15 on ``"4e+302"`` (a tiny grid spacing's points)."""
    return f"{n:,}" if n < 10**15 else f"{n:.3g}" if n < 1e300 else "more than 1e300"


def gib_text(n_bytes: float) -> str:
    """``n_bytes`` in GiB for a message: ``"3.2 GiB"``, ``"4.1e+12 GiB"``, or beyond a float's range
    (a Python int from a tiny grid spacing, or inf) ``"more than 1e300 GiB"``."""
    try:
        gib = float(n_bytes) / 2**30
    except OverflowError:
        gib = float("inf")
    if gib < 1e6:
        return f"{gib:.1f} GiB"
    return f"{gib:.2g} GiB" if gib < 1e300 else "more than 1e300 GiB"
