"""CLI commands, discovered automatically: each module here defines ``COMMANDS``.

A command is a dataclass config plus a ``run(config)`` function::

    @dataclass
    class SequenceConfig:
        out: Path = arg("output folder", positional=True)
        frames: int = arg("number of frames", default=30)

    COMMANDS = [Command(("synth", "sequence"), SequenceConfig, run_sequence,
                        help="render a synthetic calibrated sequence")]

Modules import their heavy dependencies (bpy, torch, open3d) inside ``run``, so
``studio --help`` stays fast.
"""
