"""The ``studio`` command line: discovers commands, parses, runs, and reports bad input on one line."""

from __future__ import annotations

import argparse
import gc
import importlib
import pkgutil
import sys

from studio import interrupts

interrupts.exit_at_once()  # until main() installs the handlers: Ctrl-C while the imports below run

import studio.commands  # noqa: E402
from calib.errors import InputError  # noqa: E402
from calib.fileio import os_error_reason  # noqa: E402
from studio.cliargs import Command, add_config_arguments, config_from_namespace  # noqa: E402
from studio.console import get_console  # noqa: E402


def discover_commands() -> list[Command]:
    """Every ``COMMANDS`` list in the modules of :mod:`studio.commands`, in name order."""
    found: list[Command] = []
    for mod in sorted(pkgutil.iter_modules(studio.commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"studio.commands.{mod.name}")
        found.extend(getattr(module, "COMMANDS", []))
    return found


GROUP_HELP = {
    ("bench",): "benchmarks that write JSON and a chart",
    ("calib",): "import, calibrate and inspect cameras (calib.json)",
    ("render",): "Cycles renders of hull and canonical shadows",
    ("sequence",): "check a sequence folder",
    ("synth",): "synthetic sequences and training data",
}


def build_parser(commands: list[Command]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="studio", description=(
        "Cast shadows of filmed performers from their silhouettes, rendered with Blender Cycles."))
    parser.add_argument("--traceback", action="store_true", help="show full tracebacks on errors")
    groups: dict[tuple[str, ...], argparse._SubParsersAction] = {
        (): parser.add_subparsers(dest="cmd0", metavar="COMMAND")}
    parsers: dict[tuple[str, ...], argparse.ArgumentParser] = {(): parser}
    for cmd in sorted(commands, key=lambda c: c.path):
        for depth in range(1, len(cmd.path) + 1):
            key = cmd.path[:depth]
            if key in parsers:
                continue
            parent = key[:-1]
            if parent not in groups:
                groups[parent] = parsers[parent].add_subparsers(dest=f"cmd{depth - 1}", metavar="COMMAND")
            is_leaf = depth == len(cmd.path)
            text = cmd.help if is_leaf else GROUP_HELP.get(key)
            parsers[key] = groups[parent].add_parser(key[-1], help=text, description=text)
            if is_leaf:
                add_config_arguments(parsers[key], cmd.config)
                parsers[key].set_defaults(_command=cmd)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one command. Bad input, an output that cannot be written and any other file-system
    error give one line and exit status 1; Ctrl-C and SIGTERM one line and 130 or 143
    (:mod:`studio.interrupts`)."""
    interrupts.install()
    try:
        console = get_console()
        parser = build_parser(discover_commands())
        ns = parser.parse_args(argv)
        cmd: Command | None = getattr(ns, "_command", None)
        if cmd is None:
            parser.print_help()
            return 2
        try:
            cmd.run(config_from_namespace(cmd.config, ns))
        except (InputError, OSError) as e:
            if ns.traceback:
                raise
            text = describe_os_error(e) if isinstance(e, OSError) else str(e)
            console.print(f"[red]error:[/red] {text}", soft_wrap=True)
            return 1
    except KeyboardInterrupt as e:
        interrupts.say(interrupts.message(e))
        gc.freeze()  # the exit's last collection over bpy's and torch's objects took 1 s of the 2 s allowed
        return interrupts.exit_code(e)
    return 0


def describe_os_error(e: OSError) -> str:
    """One line for a file-system error no stage turned into its own: the path and the reason."""
    where = e.filename if e.filename is not None else "file system"
    return f"{where}: {os_error_reason(e)}"


if __name__ == "__main__":
    sys.exit(main())
