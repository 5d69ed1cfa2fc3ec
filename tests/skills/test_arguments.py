"""skills.arguments: the argparse validators of numbers and names, and check_value."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from skills.arguments import (
    SEED_MAX,
    check_value,
    finite_float,
    float_list,
    integer,
    name_list,
    seed_integer,
)
from skills.cli import CommandError
from skills.file_arguments import output_file

Refused = argparse.ArgumentTypeError


def test_finite_float_refuses_nan_infinity_words_and_values_out_of_range() -> None:
    offset = finite_float(0.0, unit="m")
    assert offset("0.16") == 0.16 and offset("0") == 0.0
    for text in ("nan", "inf", "-inf", "-0.1", "x", ""):
        with pytest.raises(Refused, match=rf"expected a finite number >= 0 \(m\), got '{text}'"):
            offset(text)
    step = finite_float(0.0, 1.0, low_open=True)
    assert step("1") == 1.0
    with pytest.raises(Refused, match=r"in \(0, 1\], got '0'"):
        step("0")
    assert finite_float()("-3.5") == -3.5


def test_integers_are_whole_numbers_in_their_range() -> None:
    blocks = integer(1, 4)
    assert blocks("4") == 4
    for text in ("0", "5", "2.0", "1e1", "two"):
        with pytest.raises(Refused, match=rf"expected an integer from 1 to 4, got '{text}'"):
            blocks(text)
    with pytest.raises(Refused, match=r"expected an integer >= 1, got '0'"):
        integer(1)("0")
    assert seed_integer()(str(SEED_MAX)) == SEED_MAX
    with pytest.raises(Refused, match=rf"from 0 to {SEED_MAX}"):
        seed_integer()(str(SEED_MAX + 1))


def test_float_lists_have_their_count_and_finite_members() -> None:
    bias = float_list(3, names="X,Y,Z", unit="m")
    assert bias("0.04,-0.032,0") == (0.04, -0.032, 0.0)
    for text in ("1,2", "1,2,3,4", "0,0,nan", "a,b,c", ""):
        with pytest.raises(Refused, match=r"expected 3 comma-separated finite numbers X,Y,Z \(m\)"):
            bias(text)
    sigmas = float_list(low=0.0, low_open=True)
    assert sigmas("1,5,20") == (1.0, 5.0, 20.0)
    with pytest.raises(Refused, match=r"one or more comma-separated finite numbers, each > 0"):
        sigmas("1,0")


def test_name_lists_name_the_unknown_and_the_accepted() -> None:
    robots = name_list(("iiwa14", "iiwa7"), "robot")
    assert robots(" iiwa7, iiwa14 ,") == ["iiwa7", "iiwa14"]
    with pytest.raises(Refused, match=r"unknown robot 'ur5', 'ur10'; accepted: iiwa14, iiwa7"):
        robots("ur5,iiwa7,ur10")
    with pytest.raises(Refused, match=r"expected one or more comma-separated robot names"):
        robots(" , ")


def test_check_value_refuses_like_an_argument(tmp_path: Path) -> None:
    assert check_value("--episodes", integer(1), "3") == 3
    with pytest.raises(CommandError, match=r"^argument --out: output file .* is a folder"):
        check_value("--out", output_file(), str(tmp_path))
