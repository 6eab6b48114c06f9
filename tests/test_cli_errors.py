"""``flutter-gym``'s failures: bad input is one line and exit 2; a library bug shows its
traceback and asks to be reported (exit 1)."""

from __future__ import annotations

import json

import pytest

from flutter_gym import validation
from flutter_gym.cli import main
from flutter_gym.cli import simulate as cli_simulate


def test_input_errors_are_value_and_type_errors():
    assert issubclass(validation.InputError, ValueError)
    assert issubclass(validation.InputTypeError, validation.InputError)
    assert issubclass(validation.InputTypeError, TypeError)
    with pytest.raises(validation.InputError, match="lam must be >= 0"):
        __import__("flutter_gym").PanelParams(lam=-1.0)
    with pytest.raises(validation.InputTypeError, match="must be a real number"):
        validation.real("x", "1")


def test_user_error_is_one_line_exit_2(capsys):
    assert main(["simulate", "--lam", "-3", "--t-end", "1"]) == 2
    err = capsys.readouterr().err
    assert err.strip().splitlines() == ["flutter-gym simulate: PanelParams.lam must be >= 0, got -3.0"]


@pytest.mark.parametrize("exc", [KeyError("n_modes"), ValueError("operands could not be broadcast")])
def test_library_bug_shows_traceback_exit_1(exc, capsys, monkeypatch):
    def broken(*args, **kwargs):
        raise exc

    monkeypatch.setattr(cli_simulate, "simulate", broken)
    assert main(["simulate", "--t-end", "1", "--json"]) == 1
    out = capsys.readouterr()
    assert "Traceback (most recent call last)" in out.err and "in broken" in out.err
    assert f"internal error ({type(exc).__name__}" in out.err and "this is a bug in flutter_gym" in out.err
    assert "report it" in json.loads(out.out)["error"]


def test_system_error_is_one_line_exit_1(capsys, monkeypatch):
    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(cli_simulate, "simulate", full)
    assert main(["simulate", "--t-end", "1"]) == 1
    err = capsys.readouterr().err
    assert err.strip().splitlines() == ["flutter-gym simulate: OSError: [Errno 28] No space left on device"]
