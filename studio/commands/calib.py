"""``studio calib ...``: import calibrations into calib.json, calibrate from ChArUco images, show one."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from studio.cliargs import Command, arg


def _save(rig, out: Path, force: bool, source) -> None:
    from calib.fileio import check_writable
    from calib.io import save_calib
    from studio.console import info

    check_writable(out, force)
    save_calib(rig, out, force=True)
    info(f"wrote {out}: {len(rig)} cameras from {source}")


@dataclass
class ColmapConfig:
    model_dir: Path = arg("COLMAP sparse model folder (cameras.bin|txt, images.bin|txt)", positional=True)
    out: Path = arg("output calib.json", default=Path("calib.json"))
    force: bool = arg("overwrite an existing output", default=False)


def run_colmap(cfg: ColmapConfig) -> None:
    from calib.importers.colmap import load_colmap

    _save(load_colmap(cfg.model_dir), cfg.out, cfg.force, cfg.model_dir)


@dataclass
class OpencvYmlConfig:
    intri: Path = arg("intri.yml (names, K_<cam>, dist_<cam>[, H_<cam>, W_<cam>])", positional=True)
    extri: Path = arg("extri.yml (Rot_<cam> or R_<cam>, T_<cam>)", positional=True)
    image_size: list[int] = arg("image size W H for every camera (default: W_/H_ in intri)",
                                default_factory=list)
    out: Path = arg("output calib.json", default=Path("calib.json"))
    force: bool = arg("overwrite an existing output", default=False)


def run_opencv_yml(cfg: OpencvYmlConfig) -> None:
    from calib.importers.opencv_yml import load_opencv_yml

    _save(load_opencv_yml(cfg.intri, cfg.extri, cfg.image_size or None), cfg.out, cfg.force, cfg.intri)


@dataclass
class MiddleburyConfig:
    par: Path = arg("Middlebury *_par.txt (P = K [R | t] per image)", positional=True)
    image_size: list[int] = arg("image size W H (default: read from the images beside it)",
                                default_factory=list)
    out: Path = arg("output calib.json", default=Path("calib.json"))
    force: bool = arg("overwrite an existing output", default=False)


def run_middlebury(cfg: MiddleburyConfig) -> None:
    from calib.importers.middlebury import load_middlebury_par

    _save(load_middlebury_par(cfg.par, cfg.image_size or None), cfg.out, cfg.force, cfg.par)


@dataclass
class ShowConfig:
    calib: Path = arg("calib.json to summarise", positional=True)


def run_show(cfg: ShowConfig) -> None:
    from rich.table import Table

    from calib.io import load_calib
    from studio.console import get_console

    rig = load_calib(cfg.calib)
    table = Table(title=f"{cfg.calib}: {len(rig)} cameras")
    for col in ("camera", "size", "fx", "fy", "cx", "cy", "distortion", "centre (m)", "hfov"):
        table.add_column(col)
    for cam in rig.cameras.values():
        import math

        K, c = cam.K, cam.center
        hfov = math.degrees(2 * math.atan(cam.width / (2 * K[0, 0])))
        table.add_row(cam.name, f"{cam.width}x{cam.height}", f"{K[0, 0]:.1f}", f"{K[1, 1]:.1f}",
                      f"{K[0, 2]:.1f}", f"{K[1, 2]:.1f}", "yes" if cam.has_distortion else "no",
                      f"({c[0]:.3f}, {c[1]:.3f}, {c[2]:.3f})", f"{hfov:.1f}")
    get_console().print(table)
    floor = "unknown" if rig.floor is None else f"normal {rig.floor.normal.round(4).tolist()}, offset {rig.floor.offset:.4f}"
    get_console().print(f"floor: {floor}")


COMMANDS = [
    Command(("calib", "import", "colmap"), ColmapConfig, run_colmap,
            help="import a COLMAP sparse model (pycolmap) into calib.json"),
    Command(("calib", "import", "opencv-yml"), OpencvYmlConfig, run_opencv_yml,
            help="import OpenCV/EasyMocap intri.yml + extri.yml into calib.json"),
    Command(("calib", "import", "middlebury"), MiddleburyConfig, run_middlebury,
            help="import a Middlebury multi-view *_par.txt into calib.json"),
    Command(("calib", "show"), ShowConfig, run_show, help="print a table of the cameras in calib.json"),
]
