"""ChArUco calibration: per-camera intrinsics, and the extrinsics of cameras that share board views.

Folder layout read by :func:`calibrate_charuco_folder`::

    IMAGES_DIR/<camera name>/<instant>.png|jpg ...

One sub-folder per camera (its name becomes the camera's name in calib.json); the same
file name in two camera folders means the same instant (the board did not move between
those two pictures). Every camera needs a few views of the board for its intrinsics, and
every camera must be linked to the others through instants that two cameras both saw.

World frame (see :mod:`calib.camera`): the board at the *reference instant* (by default
the instant seen by the most cameras, ties to the first name). Its origin is the board's
top-left chessboard corner as printed (the corner of OpenCV's board coordinates), x runs
along the board's rows to the right, y up the printed board, and **Z out of the printed
face**, so a board lying face up on the floor puts the floor at z = 0 with Z up.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from calib.board_poses import chain_poses, refine_poses
from calib.camera import Camera
from calib.errors import CalibError
from calib.io import Rig
from calib.plane import Plane

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp")
# OpenCV's board frame has y down the printed board and z into it; world = board rotated
# 180 degrees about x, so world z comes out of the printed face (a proper rotation, det +1).
WORLD_FROM_BOARD = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class BoardSpec:
    """A ChArUco board: ``squares`` (columns, rows), square and marker sides in metres."""

    squares: tuple[int, int] = (7, 5)
    square: float = 0.04
    marker: float = 0.03
    dictionary: str = "DICT_4X4_50"

    def board(self):
        """The matching ``cv2.aruco.CharucoBoard`` (one shared instance per spec)."""
        return _make_board(self)

    @property
    def size_m(self) -> tuple[float, float]:
        """(width, height) of the chessboard area in metres."""
        return self.squares[0] * self.square, self.squares[1] * self.square


@functools.lru_cache(maxsize=8)
def _make_board(spec: BoardSpec):
    import cv2

    if not hasattr(cv2.aruco, spec.dictionary):
        raise CalibError(f"ChArUco board: unknown ArUco dictionary {spec.dictionary!r}")
    if not 0 < spec.marker < spec.square:
        raise CalibError(f"ChArUco board: marker side {spec.marker} must be in (0, square {spec.square})")
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, spec.dictionary))
    return cv2.aruco.CharucoBoard(tuple(int(s) for s in spec.squares), spec.square, spec.marker, d)


@dataclass(frozen=True)
class Detection:
    """The board's corners found in one image.

    Attributes:
        instant: the image's file name without suffix (same name = same instant).
        board_points: (N, 3) float, board frame (OpenCV's: metres, z = 0).
        pixels: (N, 2) float, pixels of the image.
    """

    instant: str
    board_points: np.ndarray
    pixels: np.ndarray


@functools.lru_cache(maxsize=8)
def detector_offset(spec: BoardSpec) -> float:
    """The pixel offset OpenCV's ChArUco detector adds to its corners (0.0 or 0.5), measured.

    ``CharucoDetector.detectBoard`` in OpenCV 4.11 returns corners +0.5 px off the
    pixel-centre convention of :mod:`calib.camera` (opencv/opencv#25539, fixed by
    opencv/opencv#28380). Rather than trusting a version number, detect the board on its own
    printed image, where every corner's position is known exactly, and measure the offset.
    """
    import cv2

    ppm, margin = 80.0 / spec.square, 20  # 80 px per square
    w, h = spec.size_m
    img = spec.board().generateImage((int(round(w * ppm)) + 2 * margin, int(round(h * ppm)) + 2 * margin),
                                     marginSize=margin, borderBits=1)
    corners, ids, _, _ = cv2.aruco.CharucoDetector(spec.board()).detectBoard(img)
    if ids is None or len(ids) < 4:
        raise CalibError("ChArUco board: OpenCV cannot detect its own generated board image")
    obj, pix = spec.board().matchImagePoints(corners, ids)
    truth = obj.reshape(-1, 3)[:, :2] * ppm + margin - 0.5  # pixel-centre convention
    return float(np.round(2 * np.median(pix.reshape(-1, 2) - truth)) / 2)


def detect_board(image, spec: BoardSpec, instant: str = "", min_corners: int = 8) -> Detection | None:
    """Find the ChArUco corners in ``image`` (H, W[, 3]) uint8; None with fewer than ``min_corners``.

    Pixels follow :mod:`calib.camera` (the detector's offset is removed, see :func:`detector_offset`).
    """
    import cv2

    img = np.asarray(image)
    gray = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) if img.ndim == 3 else img
    board = spec.board()
    corners, ids, _, _ = cv2.aruco.CharucoDetector(board).detectBoard(gray)
    if ids is None or len(ids) < min_corners:
        return None
    obj, pix = board.matchImagePoints(corners, ids)
    pixels = pix.reshape(-1, 2).astype(float) - detector_offset(spec)
    return Detection(instant, obj.reshape(-1, 3).astype(float), pixels)


@dataclass
class CameraCalibration:
    """Intrinsics of one camera and the board's pose in each of its views.

    Attributes:
        K: (3, 3) float. dist: (5,) float, OpenCV.
        cam_from_board: instant -> (4, 4) float, board frame -> camera frame.
        rms: reprojection RMS of ``cv2.calibrateCamera`` in pixels.
    """

    name: str
    image_size: tuple[int, int]
    K: np.ndarray
    dist: np.ndarray
    cam_from_board: dict[str, np.ndarray]
    detections: dict[str, Detection]
    rms: float


def _rigid(rvec, tvec) -> np.ndarray:
    import cv2

    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(np.asarray(rvec, float).reshape(3, 1))[0]
    T[:3, 3] = np.ravel(tvec)
    return T


def calibrate_intrinsics(name: str, detections: list[Detection], image_size, fix_k3: bool = True,
                         tangential: bool = False, min_views: int = 4) -> CameraCalibration:
    """One camera's K and distortion from its board views (``cv2.calibrateCamera``).

    By default the lens model is radial only (k1, k2): with a handful of views the
    tangential terms trade off against the principal point (and so the camera's rotation);
    ``tangential`` frees p1, p2 and ``fix_k3=False`` frees k3 for well-covered captures.
    """
    import cv2

    if len(detections) < min_views:
        raise CalibError(f"camera {name!r}: the board was found in {len(detections)} images, "
                         f"need at least {min_views} for its intrinsics")
    flags = (cv2.CALIB_FIX_K3 if fix_k3 else 0) | (0 if tangential else cv2.CALIB_ZERO_TANGENT_DIST)
    obj = [d.board_points.astype(np.float32) for d in detections]
    img = [d.pixels.astype(np.float32) for d in detections]
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(obj, img, tuple(image_size), None, None, flags=flags)
    poses = {d.instant: _rigid(r, t) for d, r, t in zip(detections, rvecs, tvecs)}
    return CameraCalibration(name, tuple(image_size), K, dist.reshape(-1)[:5], poses,
                             {d.instant: d for d in detections}, float(rms))


@dataclass
class CharucoResult:
    """The calibrated rig and what the calibration saw.

    Attributes:
        rig: the cameras (world = the board at ``reference``).
        reference: the instant whose board defines the world.
        cameras: per-camera intrinsic calibrations (views used, RMS).
        rms: reprojection RMS over all corners after the joint pose refinement (pixels).
    """

    rig: Rig
    reference: str
    cameras: dict[str, CameraCalibration]
    rms: float
    skipped: dict[str, list[str]] = field(default_factory=dict)


def _pick_reference(calibs: dict[str, CameraCalibration], reference: str | None) -> str:
    seen: dict[str, int] = {}
    for c in calibs.values():
        for k in c.cam_from_board:
            seen[k] = seen.get(k, 0) + 1
    if reference is not None:
        if reference not in seen:
            raise CalibError(f"reference instant {reference!r}: no camera found the board in it")
        return reference
    return min(seen, key=lambda k: (-seen[k], k))


def calibrate_charuco(images: dict[str, dict[str, np.ndarray]], spec: BoardSpec = BoardSpec(),
                      reference: str | None = None, fix_k3: bool = True, tangential: bool = False,
                      board_on_floor: bool = False, min_corners: int = 8, progress=None) -> CharucoResult:
    """Calibrate a rig from board images.

    Args:
        images: camera -> instant -> (H, W[, 3]) uint8 image (BGR or gray), or its file path
            (read when needed, so a folder of large images is never all in memory).
        spec: the printed board.
        reference: the instant whose board defines the world (default: seen by the most cameras).
        fix_k3: keep k3 = 0 (recommended with few views).
        tangential: also estimate the tangential terms p1, p2 (default: zero).
        board_on_floor: the reference board lies on the floor: write the floor z = 0.
        progress: optional ``progress(iterable, total, description)`` wrapper for the detection loop.
    """
    calibs, skipped = {}, {}
    for cam, views in images.items():
        items = sorted(views.items())
        it = progress(items, len(items), f"detecting the board ({cam})") if progress else items
        dets, sizes = [], set()
        for instant, view in it:
            img = _load(view)
            sizes.add((img.shape[1], img.shape[0]))
            if (d := detect_board(img, spec, instant, min_corners)) is not None:
                dets.append(d)
        if len(sizes) != 1:
            raise CalibError(f"camera {cam!r}: its images have different sizes {sorted(sizes)}")
        skipped[cam] = sorted(set(views) - {d.instant for d in dets})
        calibs[cam] = calibrate_intrinsics(cam, dets, sizes.pop(), fix_k3, tangential)
    ref = _pick_reference(calibs, reference)
    world_from_board = np.eye(4)
    world_from_board[:3, :3] = WORLD_FROM_BOARD
    cams, boards = chain_poses({c: k.cam_from_board for c, k in calibs.items()}, ref, world_from_board)
    obs = [(c, k, d.board_points, d.pixels) for c, cal in calibs.items() for k, d in cal.detections.items()]
    cams, boards, rms = refine_poses(cams, boards, obs, {c: (k.K, k.dist) for c, k in calibs.items()}, ref)
    rig = Rig({c: Camera(K=cal.K, dist=cal.dist, R=cams[c][:3, :3], t=cams[c][:3, 3],
                         image_size=cal.image_size, name=c) for c, cal in calibs.items()},
              floor=Plane.floor() if board_on_floor else None)
    return CharucoResult(rig, ref, calibs, rms, skipped)


def _load(view) -> np.ndarray:
    """An image array as it is, or a path read as (H, W) uint8 gray."""
    if isinstance(view, np.ndarray):
        return view
    import cv2

    img = cv2.imread(str(view), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise CalibError(f"{view}: cannot read the image")
    return img


def find_images(images_dir) -> dict[str, dict[str, Path]]:
    """IMAGES_DIR/<camera>/<instant>.<png|jpg...> -> camera -> instant -> image path."""
    root = Path(images_dir)
    if not root.is_dir():
        raise CalibError(f"{root}: no such folder of ChArUco images")
    out: dict[str, dict[str, np.ndarray]] = {}
    for cam_dir in sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".")):
        files = sorted(p for p in cam_dir.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        views: dict[str, Path] = {}
        for f in files:
            if f.stem in views:
                raise CalibError(f"{f}: two images of instant {f.stem!r} in camera {cam_dir.name!r}")
            views[f.stem] = f
        if views:
            out[cam_dir.name] = views
    if not out:
        raise CalibError(f"{root}: no camera folders with images (expected {root}/<camera>/<instant>.png)")
    return out


def calibrate_charuco_folder(images_dir, spec: BoardSpec = BoardSpec(), **kwargs) -> CharucoResult:
    """:func:`calibrate_charuco` on the folder layout in the module docstring."""
    return calibrate_charuco(find_images(images_dir), spec, **kwargs)
