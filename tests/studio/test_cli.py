"""The CLI framework: dataclass configs become parsers; bad input is one line, not a traceback."""

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import pytest

from calib.errors import InputError
from studio import cli
from studio.cliargs import Command, arg


@dataclass
class _Config:
    out: Path = arg("output folder", positional=True)
    frames: int = arg("frames", default=3)
    mode: Literal["a", "b"] = arg("mode", default="a")
    names: list[str] = arg("names", default_factory=lambda: ["x"])
    force: bool = arg("overwrite", default=False)


def _run(cfg: _Config):
    if cfg.frames < 0:
        raise InputError(f"{cfg.out}: frames must be >= 0")
    _run.seen = cfg


_COMMANDS = [Command(("test", "thing"), _Config, _run, help="a test command")]


def test_config_parsed_from_arguments(monkeypatch, tmp_path):
    monkeypatch.setattr(cli, "discover_commands", lambda: _COMMANDS)
    rc = cli.main(["test", "thing", str(tmp_path), "--frames", "5", "--mode", "b", "--names", "p", "q", "--force"])
    assert rc == 0
    cfg = _run.seen
    assert cfg.out == tmp_path and cfg.frames == 5 and cfg.mode == "b"
    assert cfg.names == ["p", "q"] and cfg.force is True


def test_defaults_apply(monkeypatch, tmp_path):
    monkeypatch.setattr(cli, "discover_commands", lambda: _COMMANDS)
    assert cli.main(["test", "thing", str(tmp_path)]) == 0
    assert _run.seen.frames == 3 and _run.seen.names == ["x"] and _run.seen.force is False


def test_input_error_is_one_line(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(cli, "discover_commands", lambda: _COMMANDS)
    assert cli.main(["test", "thing", str(tmp_path), "--frames", "-1"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "frames must be >= 0" in err and "Traceback" not in err
    assert len(err.splitlines()) == 1


def test_invalid_choice_is_rejected(monkeypatch, tmp_path):
    monkeypatch.setattr(cli, "discover_commands", lambda: _COMMANDS)
    with pytest.raises(SystemExit):
        cli.main(["test", "thing", str(tmp_path), "--mode", "z"])


def test_real_commands_build_a_parser():
    parser = cli.build_parser(cli.discover_commands())
    assert parser.prog == "studio"


@dataclass
class _OptionalConfig:
    cameras: Path | None = arg("calib.json", default=None)


def test_optional_path_field(monkeypatch, tmp_path):
    seen = {}
    cmds = [Command(("opt",), _OptionalConfig, lambda c: seen.update(c=c))]
    monkeypatch.setattr(cli, "discover_commands", lambda: cmds)
    assert cli.main(["opt", "--cameras", str(tmp_path / "c.json")]) == 0
    assert seen["c"].cameras == tmp_path / "c.json"
    assert cli.main(["opt"]) == 0 and seen["c"].cameras is None
