"""``studio calib ...``: import calibrations into calib.json, calibrate from ChArUco images, show one;
adapters over the importers and :mod:`calib.workflow`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from studio.cliargs import Command, arg


def _save(rig, out: Path, force: bool, source) -> None:
    from calib.workflow import save_rig
    from studio.console import info

    save_rig(rig, out, force, source, info)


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
    from calib.workflow import calibrate_charuco_to
    from studio.console import info, progress, warn

    calibrate_charuco_to(cfg.images_dir, cfg.out, cfg.squares, cfg.square, cfg.marker, cfg.dictionary,
                         cfg.reference, cfg.board_on_floor, cfg.k3, cfg.tangential, cfg.force, progress, info, warn)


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
    from calib.workflow import write_board
    from studio.console import info

    write_board(cfg.out, cfg.squares, cfg.square, cfg.marker, cfg.dictionary, cfg.dpi, cfg.force, info)


@dataclass
class ShowConfig:
    calib: Path = arg("calib.json to summarise", positional=True)


def run_show(cfg: ShowConfig) -> None:
    from calib.io import load_calib
    from calib.workflow import RIG_COLUMNS, floor_text, rig_rows
    from studio.console import get_console, table

    rig = load_calib(cfg.calib)
    get_console().print(table(f"{cfg.calib}: {len(rig)} cameras", RIG_COLUMNS, rig_rows(rig)))
    get_console().print(floor_text(rig))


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
