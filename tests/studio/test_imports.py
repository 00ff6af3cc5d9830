import subprocess
import sys

import pytest

HEAVY = ("bpy", "open3d", "torch", "pycolmap")


@pytest.mark.parametrize("package", ["calib", "studio"])
def test_import_is_light(package):
    code = (f"import sys, {package}; heavy = [m for m in {HEAVY!r} if m in sys.modules]; "
            "print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"import {package} imported {out.stdout.strip()}"


def test_cli_discovery_is_light():
    """Building the parser imports every command module; none may import a heavy package."""
    code = ("import sys; from studio.cli import build_parser, discover_commands; "
            f"build_parser(discover_commands()); print(','.join(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"studio command discovery imported {out.stdout.strip()}"
