"""The ``argparse`` ``type=`` validators of every command: values checked before any work.

Each factory returns a function of the argument's text that returns the parsed value or raises
:class:`argparse.ArgumentTypeError`, whose message says what was given and what is accepted;
the parser of :func:`skills.cli.make_parser` prints it as one line
``error: argument --NAME: <message>`` and exits with status 2.

- numbers: :func:`finite_float` (no NaN or infinity, optionally in a range), :func:`integer`
  (optionally in a range), :func:`seed_integer`, :func:`float_list` (comma-separated,
  optionally exactly N);
- names: :func:`name_list` (comma-separated, each one of the accepted names);
- network addresses: :func:`host_port` (``HOST:PORT``);
- files and outputs: :mod:`skills.file_arguments`;
- :func:`check_value`: any validator for a value known only after parsing (a default derived
  from other arguments), refused as :class:`~skills.cli.CommandError` (exit status 2).

Generic: nothing here knows a robot, a simulator or a file format.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Sequence
from typing import TypeVar

from skills.cli import CommandError

T = TypeVar("T")
Parse = Callable[[str], T]
"""A ``type=`` function: the argument's text to its value, else ``ArgumentTypeError``."""
SEED_MAX = 2**32 - 2
"""The largest seed :func:`seed_integer` accepts: an episode seeds OMPL's generator, a 32-bit
unsigned integer, with its seed + 1."""


def _bounds(low: float | None, high: float | None, low_open: bool, high_open: bool) -> str:
    """The accepted range in words, e.g. ``" >= 0"``, ``" in (0, 1]"`` (empty: any)."""
    if low is not None and high is not None:
        return f" in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
    if low is not None:
        return f" {'>' if low_open else '>='} {low:g}"
    if high is not None:
        return f" {'<' if high_open else '<='} {high:g}"
    return ""


def _unit(unit: str) -> str:
    return f" ({unit})" if unit else ""


def _inside(
    value: float, low: float | None, high: float | None, low_open: bool, high_open: bool
) -> bool:
    """Whether ``value`` lies in the range (None: unbounded on that side)."""
    above = low is None or (value > low if low_open else value >= low)
    below = high is None or (value < high if high_open else value <= high)
    return above and below


def finite_float(
    low: float | None = None,
    high: float | None = None,
    *,
    unit: str = "",
    low_open: bool = False,
    high_open: bool = False,
) -> Parse[float]:
    """A finite number (no NaN or infinity), optionally in a range.

    Args:
        low, high: the bounds (None: unbounded on that side).
        unit: the unit shown in the message, e.g. ``"m"``.
        low_open, high_open: exclude the bound itself.

    Returns:
        The ``type=`` function; its message reads e.g. ``expected a finite number >= 0 (m),
        got 'nan'``.
    """
    accepted = f"a finite number{_bounds(low, high, low_open, high_open)}{_unit(unit)}"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not math.isfinite(value) or not _inside(value, low, high, low_open, high_open):
            raise argparse.ArgumentTypeError(f"expected {accepted}, got {text!r}")
        return value

    return parse


def integer(low: int | None = None, high: int | None = None, *, unit: str = "") -> Parse[int]:
    """A whole number written as one (``"3"``, not ``"3.0"``), optionally in a range.

    Returns:
        The ``type=`` function; its message reads e.g. ``expected an integer >= 1, got '0'``.
    """
    if low is not None and high is not None:
        accepted = f"an integer from {low} to {high}{_unit(unit)}"
    else:
        accepted = f"an integer{_bounds(low, high, False, False)}{_unit(unit)}"

    def parse(text: str) -> int:
        try:
            value = int(text, 10)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"expected {accepted}, got {text!r}") from exc
        if not _inside(value, low, high, False, False):
            raise argparse.ArgumentTypeError(f"expected {accepted}, got {text!r}")
        return value

    return parse


def seed_integer() -> Parse[int]:
    """A seed: an integer from 0 to :data:`SEED_MAX`.

    Returns:
        The ``type=`` function.
    """
    return integer(0, SEED_MAX)


def float_list(
    count: int | None = None,
    *,
    names: str = "",
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    unit: str = "",
) -> Parse[tuple[float, ...]]:
    """Comma-separated finite numbers: exactly ``count`` of them, or at least one.

    Args:
        count: how many (None: one or more).
        names: what they are, e.g. ``"X,Y,Z"``, for the message.
        low, high, low_open: the range of every number (see :func:`finite_float`).
        unit: their unit, for the message.

    Returns:
        The ``type=`` function, returning a tuple; its message reads e.g. ``expected 3
        comma-separated finite numbers X,Y,Z (m), got '1,2'``.
    """
    how_many = "one or more" if count is None else str(count)
    label = f" {names}" if names else ""
    bounds = _bounds(low, high, low_open, False)
    accepted = f"{how_many} comma-separated finite numbers{label}{bounds and ', each' + bounds}"
    accepted += _unit(unit)

    def parse(text: str) -> tuple[float, ...]:
        try:
            values = tuple(float(part) for part in text.split(","))
        except ValueError:
            values = ()
        if (
            not values
            or (count is not None and len(values) != count)
            or not all(math.isfinite(v) and _inside(v, low, high, low_open, False) for v in values)
        ):
            raise argparse.ArgumentTypeError(f"expected {accepted}, got {text!r}")
        return values

    return parse


def name_list(accepted: Sequence[str], what: str) -> Parse[list[str]]:
    """Comma-separated names, each one of ``accepted`` (blanks around them are dropped).

    Args:
        accepted: the accepted names.
        what: what a name is, e.g. ``"robot"``, for the message.

    Returns:
        The ``type=`` function, returning a list; its message reads e.g. ``unknown robot
        'ur5'; accepted: iiwa14, iiwa7 (comma-separated)``.
    """
    choices = ", ".join(accepted)

    def parse(text: str) -> list[str]:
        names = [name.strip() for name in text.split(",") if name.strip()]
        if not names:
            raise argparse.ArgumentTypeError(
                f"expected one or more comma-separated {what} names ({choices}), got {text!r}"
            )
        unknown = [name for name in names if name not in accepted]
        if unknown:
            raise argparse.ArgumentTypeError(
                f"unknown {what} {', '.join(map(repr, unknown))}; accepted: {choices} "
                "(comma-separated)"
            )
        return names

    return parse


PORT_MAX = 65535
"""The largest TCP port number."""


def host_port() -> Parse[tuple[str, int]]:
    """A network address ``HOST:PORT``: a host name or IPv4 address and a port in [1, 65535].

    Returns:
        The ``type=`` function, returning ``(host, port)``; its message reads e.g. ``expected
        HOST:PORT (a host name or IP address, a port in [1, 65535]), got 'head'``.
    """
    accepted = f"HOST:PORT (a host name or IP address, a port in [1, {PORT_MAX}])"

    def parse(text: str) -> tuple[str, int]:
        host, _, port = text.strip().rpartition(":")
        if not host or any(c.isspace() or c in "/:" for c in host) or not port.isdigit():
            raise argparse.ArgumentTypeError(f"expected {accepted}, got {text!r}")
        if not 1 <= int(port) <= PORT_MAX:
            raise argparse.ArgumentTypeError(f"expected {accepted}, got {text!r}")
        return host, int(port)

    return parse


def check_value(option: str, parse: Parse[T], text: str) -> T:
    """``parse(text)`` for a value known only after parsing (a default derived from other
    arguments, or a check that depends on them), refused like an argument.

    Args:
        option: the argument's name, e.g. ``"--file"``.
        parse: the validator, e.g. ``existing_file(".yaml")``.
        text: the value.

    Raises:
        CommandError: ``parse`` refused it; the message reads ``argument --file: ...`` (exit
            status 2).
    """
    try:
        return parse(text)
    except argparse.ArgumentTypeError as exc:
        raise CommandError(f"argument {option}: {exc}") from exc
