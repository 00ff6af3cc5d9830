"""``studio sequence check``: validate a sequence folder and print a summary table; an adapter over
:mod:`studio.sequence.check`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from studio.cliargs import Command, arg

@dataclass
class CheckConfig:
    seq_dir: Path = arg("sequence folder (see docs/sequence_format.md)", positional=True)
    cameras: Path | None = arg("calib.json (default: SEQ_DIR/calib.json)", default=None)
    select: list[str] | None = arg("use only these cameras", default=None)
    quick: bool = arg("check the layout and headers only; don't decode masks for empty frames",
                      default=False)


def run_check(config: CheckConfig) -> None:
    from studio.sequence.check import check_sequence

    check_sequence(config.seq_dir, config.cameras, config.select, config.quick)


COMMANDS = [Command(("sequence", "check"), CheckConfig, run_check,
                    help="validate a sequence folder and print a summary table")]
