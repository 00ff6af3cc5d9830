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
class CharucoConfig:
    images_dir: Path = arg("folder of board images: IMAGES_DIR/<camera>/<instant>.png (same name = same "
                           "instant)", positional=True)
    out: Path = arg("output calib.json", default=Path("calib.json"))
    squares: list[int] = arg("board squares: columns rows", default_factory=lambda: [7, 5])
    square: float = arg("square side in metres", default=0.04)
    marker: float = arg("marker side in metres", default=0.03)
    dictionary: str = arg("ArUco dictionary (cv2.aruco name)", default="DICT_4X4_50")
    reference: str = arg("instant whose board defines the world (default: seen by the most cameras)",
                         default="")
    board_on_floor: bool = arg("the reference board lies face up on the floor: write the floor z = 0",
                               default=False)
    k3: bool = arg("also estimate the radial term k3 (many well-spread views)", default=False)
    tangential: bool = arg("also estimate the tangential terms p1, p2", default=False)
    force: bool = arg("overwrite an existing output", default=False)


def run_charuco(cfg: CharucoConfig) -> None:
    from calib.charuco import BoardSpec, calibrate_charuco_folder
    from calib.errors import InputError
    from calib.fileio import check_writable
    from studio.console import info, progress, warn

    check_writable(cfg.out, cfg.force)
    if len(cfg.squares) != 2:
        raise InputError(f"--squares takes two numbers (columns rows), got {cfg.squares}")
    spec = BoardSpec(tuple(cfg.squares), cfg.square, cfg.marker, cfg.dictionary)
    result = calibrate_charuco_folder(cfg.images_dir, spec, reference=cfg.reference or None,
                                      fix_k3=not cfg.k3, tangential=cfg.tangential,
                                      board_on_floor=cfg.board_on_floor, progress=progress)
    for name, cal in result.cameras.items():
        skipped = result.skipped.get(name, [])
        info(f"{name}: {len(cal.detections)} board views, intrinsic RMS {cal.rms:.3f} px"
             + (f", board not found in {len(skipped)} ({', '.join(skipped[:5])})" if skipped else ""))
    info(f"world = the board at instant {result.reference!r}; joint RMS {result.rms:.3f} px")
    if result.rms > 1.0:
        warn(f"reprojection RMS {result.rms:.2f} px is high: check the board size and the image pairing")
    _save(result.rig, cfg.out, True, cfg.images_dir)


@dataclass
class BoardConfig:
    out: Path = arg("output image of the printable board (PNG)", positional=True)
    squares: list[int] = arg("board squares: columns rows", default_factory=lambda: [7, 5])
    square: float = arg("square side in metres", default=0.04)
    marker: float = arg("marker side in metres", default=0.03)
    dictionary: str = arg("ArUco dictionary (cv2.aruco name)", default="DICT_4X4_50")
    dpi: int = arg("print resolution in dots per inch (print at 100%% scale)", default=300)
    force: bool = arg("overwrite an existing output", default=False)


def run_board(cfg: BoardConfig) -> None:
    import numpy as np

    from calib.charuco import BoardSpec
    from calib.charuco_synth import board_texture
    from calib.errors import InputError
    from calib.fileio import check_writable, write_image_atomic
    from studio.console import info

    check_writable(cfg.out, cfg.force)
    if len(cfg.squares) != 2 or cfg.dpi <= 0:
        raise InputError("--squares takes two numbers (columns rows) and --dpi must be positive")
    spec = BoardSpec(tuple(cfg.squares), cfg.square, cfg.marker, cfg.dictionary)
    img = board_texture(spec, px_per_m=cfg.dpi / 0.0254, margin_m=0.01)
    write_image_atomic(cfg.out, np.repeat(img[:, :, None], 3, axis=2), force=True)
    w, h = spec.size_m
    info(f"wrote {cfg.out}: {img.shape[1]}x{img.shape[0]} px; print at {cfg.dpi} dpi so the squares "
         f"measure {cfg.square * 1000:g} mm (board {w * 1000:g} x {h * 1000:g} mm)")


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
    Command(("calib", "charuco"), CharucoConfig, run_charuco,
            help="calibrate cameras (intrinsics and extrinsics) from ChArUco board images"),
    Command(("calib", "board"), BoardConfig, run_board, help="write a printable ChArUco board image"),
    Command(("calib", "show"), ShowConfig, run_show, help="print a table of the cameras in calib.json"),
]
