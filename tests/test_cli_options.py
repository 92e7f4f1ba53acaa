"""The run options of the command line (`retarget_cli.options`) as `RunOptions`."""

from __future__ import annotations

import argparse

import pytest
from retarget_cli.options import add_reader_options, add_run_options, run_options_from_args

from retarget.options import RunOptions


def _parse(*argv: str) -> RunOptions:
    parser = argparse.ArgumentParser()
    add_reader_options(parser)
    add_run_options(parser)
    return run_options_from_args(parser.parse_args(list(argv)))


def test_the_optional_passes_are_off_unless_asked_for():
    options = _parse()
    assert (options.balance, options.dynamic_balance, options.smooth_pelvis) == (False, False, False)
    assert not options.roll_planted_feet  # planted feet roll only with --roll-plants
    assert options == RunOptions(target=options.target)


def test_roll_plants_turns_the_roll_on_and_nothing_else():
    options = _parse("--roll-plants")
    assert options.roll_planted_feet
    assert options == RunOptions(target=options.target, roll_planted_feet=True)


@pytest.mark.parametrize(
    "flag, field",
    [("--balance", "balance"), ("--dynamic-balance", "dynamic_balance"), ("--smooth-pelvis", "smooth_pelvis")],
)
def test_each_pass_flag_turns_on_its_option_only(flag, field):
    options = _parse(flag)
    on = {name for name in ("balance", "dynamic_balance", "smooth_pelvis") if getattr(options, name)}
    assert on == {field}
