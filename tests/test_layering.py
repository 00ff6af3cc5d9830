"""The layering of the project's own modules (docs/design.md, "Layering").

Parses every module of calib, recon, reports, temporal and studio with ``ast`` (imports
inside functions included) and fails on an upward import, an import between two command
modules, or an import cycle. The rules and the graph code live in tests/layering.py; the
tests at the bottom run that code on small fake trees, so a broken checker cannot pass.
"""

from pathlib import Path
from textwrap import dedent

from tests.layering import cycle_violations, import_edges, layer_violations, violations

ROOT = Path(__file__).resolve().parents[1]


def test_no_upward_imports():
    found = layer_violations(import_edges(ROOT))
    assert not found, f"{len(found)} layering violation(s):\n" + "\n".join(found)


def test_no_import_cycles():
    found = cycle_violations(import_edges(ROOT))
    assert not found, f"{len(found)} import cycle(s):\n" + "\n".join(found)


# --- the test of the test: fake trees in tmp_path --------------------------------------


def _tree(root: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(dedent(text))
    return root


CLEAN = {
    "calib/__init__.py": "",
    "calib/camera.py": "import numpy as np\n",
    "recon/__init__.py": "",
    "recon/carve.py": "from calib.camera import Camera\n",
    "reports/__init__.py": "",
    "reports/metrics.py": "",
    "temporal/__init__.py": "",
    "temporal/flicker.py": "from reports.metrics import iou\n",
    "studio/__init__.py": "",
    "studio/console.py": "",
    "studio/canonical/__init__.py": "",
    "studio/canonical/frame.py": "from ..console import say\nimport recon.carve\n",
    "studio/canonical/predict.py": "from . import frame\nfrom .frame import x\n",
    "studio/pipeline/__init__.py": "",
    "studio/pipeline/process.py": "def run():\n    from studio.canonical import predict\n",
    "studio/commands/__init__.py": "",
    "studio/commands/process.py": "from studio.pipeline.process import run\n",
    "studio/commands/recon.py": "from studio.pipeline import process\n",
    "studio/cli.py": "import studio.commands.process\n",
}


def test_clean_fake_tree_passes(tmp_path):
    root = _tree(tmp_path, CLEAN)
    edges = import_edges(root)
    got = {(e.importer, e.imported) for e in edges}
    assert ("studio.canonical.predict", "studio.canonical.frame") in got  # from . import frame
    assert ("studio.canonical.frame", "studio.console") in got  # from ..console import say
    assert ("studio.pipeline.process", "studio.canonical.predict") in got  # inside a function
    assert ("studio.cli", "studio.commands.process") in got  # import a.b.c
    assert ("studio.commands.recon", "studio.pipeline.process") in got
    assert not any(e.imported == "numpy" for e in edges)
    assert violations(root) == []


def test_upward_import_is_reported(tmp_path):
    files = dict(CLEAN)
    files["recon/carve.py"] = "from calib.camera import Camera\n\n\ndef f():\n    import studio.canonical.frame\n"
    files["reports/metrics.py"] = "from temporal import flicker\n"
    files["studio/pipeline/process.py"] = "from studio.commands.recon import run_recon\n"
    found = violations(_tree(tmp_path, files))
    ups = [m for m in found if "upward" in m]
    assert any(m.startswith("recon/carve.py:5: recon.carve imports studio.canonical.frame") for m in ups), found
    assert any(m.startswith("reports/metrics.py:1: reports.metrics imports temporal.flicker") for m in ups), found
    assert any(m.startswith("studio/pipeline/process.py:1: studio.pipeline.process imports "
                            "studio.commands.recon") for m in ups), found
    assert len(ups) == 3, found


def test_command_importing_command_is_reported(tmp_path):
    files = dict(CLEAN)
    files["studio/commands/recon.py"] = "from .process import run\n"
    found = violations(_tree(tmp_path, files))
    assert found == ["studio/commands/recon.py:1: studio.commands.recon imports "
                     "studio.commands.process: a command imports another command module"]


def test_cycle_is_reported(tmp_path):
    files = dict(CLEAN)
    files["studio/canonical/frame.py"] = "import os\n\n\ndef f():\n    from .predict import g\n"
    found = violations(_tree(tmp_path, files))
    assert len(found) == 1, found
    msg = found[0]
    assert msg.startswith("cycle of 2 modules [studio.canonical.frame, studio.canonical.predict]"), msg
    assert "studio/canonical/frame.py:5: studio.canonical.frame imports studio.canonical.predict" in msg
    assert "studio/canonical/predict.py:1: studio.canonical.predict imports studio.canonical.frame" in msg


def test_three_module_cycle_across_groups(tmp_path):
    files = dict(CLEAN)
    files["calib/__init__.py"] = "from calib.camera import Camera\n"
    files["calib/camera.py"] = "from calib import io\n"
    files["calib/io.py"] = "import calib\n"
    found = violations(_tree(tmp_path, files))
    assert len(found) == 1 and found[0].startswith(
        "cycle of 3 modules [calib, calib.camera, calib.io]"), found


def test_unknown_studio_group_is_reported(tmp_path):
    files = dict(CLEAN)
    files["studio/extras/__init__.py"] = ""
    files["studio/extras/x.py"] = "from studio.console import say\n"
    found = violations(_tree(tmp_path, files))
    assert found and all("studio.extras has no layer" in m for m in found), found


def test_product_importing_tests_is_upward(tmp_path):
    files = dict(CLEAN)
    files["recon/carve.py"] = "from tests.recon.shapes import sphere\n"
    found = violations(_tree(tmp_path, files))
    assert len(found) == 1 and "recon.carve imports tests.recon.shapes: upward" in found[0], found
