"""The error classes: each an I24Error and the builtin base its callers catch; one line each."""

from __future__ import annotations

import pytest

from i24_msgs_py.classes import class_from_name
from i24_msgs_py.cli import one_line, run_cli
from i24_msgs_py.errors import (
    BagError,
    CalibrationError,
    ConfigError,
    FieldError,
    I24Error,
    UnknownNameError,
    UnknownTypeError,
    located,
)
from i24_msgs_py.settings import ConfigError as SettingsConfigError


@pytest.mark.parametrize(("error", "base"), [
    (FieldError("ImageBoxes.corners", "bad"), ValueError),
    (ConfigError("bad"), ValueError),
    (CalibrationError("bad"), ValueError),
    (BagError("x.mcap", "bad"), OSError),
    (UnknownNameError("bad"), KeyError),
    (UnknownTypeError("pkg/msg/X"), KeyError),
])
def test_each_error_is_an_i24_error_and_keeps_its_base(error: Exception, base: type) -> None:
    assert isinstance(error, I24Error)
    assert isinstance(error, base)


def test_the_settings_config_error_is_the_shared_one() -> None:
    assert SettingsConfigError is ConfigError


def test_messages_name_the_file_and_key() -> None:
    err = CalibrationError("expected 3x3, got 2x3", path="calibration.json",
                           key="sides.P01C01_EB.h")
    assert str(err) == "calibration.json: sides.P01C01_EB.h: expected 3x3, got 2x3"
    assert (err.path, err.key) == ("calibration.json", "sides.P01C01_EB.h")
    assert str(ConfigError("must be > 0", key="road.poles")) == "road.poles: must be > 0"
    assert str(ConfigError("plain message")) == "plain message"
    assert located("missing", "f.yaml") == "f.yaml: missing"


def test_unknown_names_are_not_quoted_like_key_errors() -> None:
    with pytest.raises(KeyError) as info:
        class_from_name("spaceship")
    assert isinstance(info.value, UnknownNameError)
    assert str(info.value).startswith("unknown vehicle class 'spaceship'; known: ")
    assert str(UnknownTypeError("pkg/msg/X", "/t")) == "unknown message type 'pkg/msg/X' " \
                                                     "(topic /t)"


def test_run_cli_prints_every_error_on_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    def fails(argv: object) -> int:
        raise ConfigError("not valid YAML (while parsing\n  in line 1\nexpected ']')",
                          path="x.yaml")

    assert run_cli("prog", fails, []) == 2
    err = capsys.readouterr().err
    assert err == "prog: error: x.yaml: not valid YAML (while parsing; in line 1; " \
                  "expected ']')\n"
    assert one_line(ValueError("a\n\n  b  ")) == "a; b"


def test_unknown_names_exit_2_through_run_cli(capsys: pytest.CaptureFixture[str]) -> None:
    def fails(argv: object) -> int:
        class_from_name("spaceship")
        return 0

    assert run_cli("prog", fails, []) == 2
    assert capsys.readouterr().err.startswith("prog: error: unknown vehicle class 'spaceship'")
