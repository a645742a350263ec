"""A phone's photo of a sheet lying on a table (:func:`photograph`): perspective, uneven light, a
shadow, noise and a little blur, and the wooden table around the sheet (for a notebook page, also
its holes showing the table, a painted table rim and the sheet's shadow on the table).
"""

from __future__ import annotations

import cv2
import numpy as np

from cmn_taichi.maps.hand_drawn import PHONE_FOCAL

TABLE_RGB = (120, 80, 50)  # the wooden table a sheet is photographed on, before its grain


def photograph(
    sheet: np.ndarray,
    rng: np.random.Generator,
    tilt: float = 20.0,
    *,
    holes: np.ndarray | None = None,
    rim: bool = False,
    drop_shadow: bool = False,
    warm: tuple[float, float] | None = None,
    desk: bool = False,
    jpeg: tuple[int, int] | None = None,
) -> np.ndarray:
    """A phone photo of ``sheet`` lying on a wooden table: a pinhole camera (a phone's main
    camera, :data:`~cmn_taichi.maps.hand_drawn.PHONE_FOCAL` photo long sides of focal length,
    square pixels, centred) looking down at it from up to ``tilt`` degrees off vertical, turned
    a little; a light falling off across the sheet, a soft shadow, sensor noise and a little
    blur. (H, W, 3) uint8 RGB.

    For a notebook page: ``holes`` (H, W) (1 where the sheet is punched through,
    :func:`~cmn_taichi.maps.paper.punched_holes`) show the table; ``rim`` paints a band of the
    table's edge across one side of the photo in another colour; ``drop_shadow`` casts the
    sheet's shadow on the table around it (a page that does not lie quite flat). ``warm``: the
    range of a warm white balance (indoor light), red gained by it and blue lost by half of
    it. ``desk``: the sheet is framed closer and lies against the photo's left, right or
    bottom edge, running off it by up to 1 % of its side: the desk shows on three sides.
    ``jpeg``: the range of the JPEG quality the photo is saved at, and read back from. Without
    them, the photo is the one the thin style has always had, draw for draw."""
    h, w = sheet.shape[:2]
    out_w, out_h = int(w * 1.3), int(h * 1.3)
    warp = _camera_warp(w, h, out_w, out_h, rng, tilt)
    if desk:
        warp = _off_the_edge(warp, w, h, out_w, out_h, rng) @ warp
    grain = cv2.resize(rng.normal(0, 1, (out_h // 8 + 1, 4)), (out_w, out_h))
    table = np.array(TABLE_RGB) + 18 * grain[..., None] + rng.normal(0, 4, (out_h, out_w, 1))
    if rim:
        table = _painted_rim(table, rng)
    flat = cv2.warpPerspective(sheet.astype(np.float32), warp, (out_w, out_h))
    paper = np.ones((h, w), np.float32) if holes is None else 1 - holes.astype(np.float32)
    covered = cv2.warpPerspective(paper, warp, (out_w, out_h))[..., None]
    if drop_shadow:
        table = table * _shadow_around(covered[..., 0], rng)[..., None]
    photo = table * (1 - covered) + flat * covered
    yy, xx = np.mgrid[0:out_h, 0:out_w] / max(out_h, out_w)
    angle = rng.uniform(0, 2 * np.pi)
    light = 1.0 - 0.35 * (np.cos(angle) * xx + np.sin(angle) * yy)  # falls off across
    sx, sy = rng.uniform(0.2, 0.8, 2)
    shadow = 1.0 - 0.3 * np.exp(-(((xx - sx) ** 2 + (yy - sy) ** 2) / 0.02))
    photo = photo * (light * shadow)[..., None] + rng.normal(0, 4, photo.shape)
    if warm is not None:
        gain = rng.uniform(*warm)
        photo = photo * np.array([1 + gain, 1.0, 1 - gain / 2])
    photo = cv2.GaussianBlur(np.clip(photo, 0, 255).astype(np.uint8), (3, 3), 0.7)
    if jpeg is not None:
        quality = int(rng.integers(jpeg[0], jpeg[1] + 1))
        _, data = cv2.imencode(".jpg", photo[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, quality])
        decoded = cv2.imdecode(data, cv2.IMREAD_COLOR)
        assert decoded is not None  # the bytes just encoded
        photo = decoded[..., ::-1].copy()
    return photo


def _camera_warp(
    w: int, h: int, out_w: int, out_h: int, rng: np.random.Generator, tilt: float
) -> np.ndarray:
    """The perspective warp (3, 3) of a sheet ``w`` by ``h`` [px] into a photo ``out_w`` by
    ``out_h``: a pinhole camera of :data:`~cmn_taichi.maps.hand_drawn.PHONE_FOCAL` 1.4 sheet
    long sides above its centre, up to ``tilt`` degrees off vertical each way and turned up to
    8 degrees."""
    focal = PHONE_FOCAL * max(out_w, out_h)
    pitch, yaw = np.radians(rng.uniform(-tilt, tilt, 2))
    roll = np.radians(rng.uniform(-8, 8))
    rotation = _rotation(pitch, yaw, roll)
    # the sheet in its plane, centred, in units of its long side; the camera 1.4 long sides off
    corners = np.array([[0, 0], [w, 0], [w, h], [0, h]], float)
    plane = np.column_stack([(corners - [w / 2, h / 2]) / max(w, h), np.zeros(4)])
    camera = plane @ rotation.T + [0.0, 0.0, 1.4]
    projected = focal * camera[:, :2] / camera[:, 2:] + [out_w / 2, out_h / 2]
    return cv2.getPerspectiveTransform(corners.astype(np.float32), projected.astype(np.float32))


def _off_the_edge(
    warp: np.ndarray, w: int, h: int, out_w: int, out_h: int, rng: np.random.Generator
) -> np.ndarray:
    """A zoom and shift (3, 3) of the photo that frames the sheet seen through ``warp`` (a
    sheet ``w`` by ``h`` into a photo ``out_w`` by ``out_h``) closer, to 85-93 % of the photo,
    and moves it to the photo's left, right or bottom edge, running off it by up to 1 % of the
    sheet's side there."""
    corners = np.array([[[0, 0], [w, 0], [w, h], [0, h]]], np.float32)
    seen = cv2.perspectiveTransform(corners, warp)[0]
    low, high = seen.min(axis=0), seen.max(axis=0)
    zoom = rng.uniform(0.85, 0.93) * min(out_w / (high[0] - low[0]), out_h / (high[1] - low[1]))
    seen = (seen - low) * zoom
    size = seen.max(axis=0)
    side = int(rng.integers(3))  # left, right, bottom
    over = rng.uniform(0, 0.01) * (size[1] if side < 2 else size[0])
    dx = (-over, out_w - size[0] + over, (out_w - size[0]) / 2)[side]
    dy = out_h - size[1] + over if side == 2 else (out_h - size[1]) / 2
    return np.array([[zoom, 0, dx - zoom * low[0]], [0, zoom, dy - zoom * low[1]], [0, 0, 1]])


RIM_RGB = ((40, 40, 45), (55, 105, 70), (45, 65, 115), (170, 45, 40), (190, 150, 50))


def _painted_rim(table: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """``table`` (H, W, 3 float) with its painted edge across one side of the photo: a band of
    4-9 % of the photo, a little askew, in one of :data:`RIM_RGB` (black, green, blue, red,
    ochre: coloured or dark, unlike paper), its paint a little uneven."""
    h, w = table.shape[:2]
    side = int(rng.integers(4))
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    depth = (yy, h - 1 - yy, xx, w - 1 - xx)[side]  # distance from that side of the photo
    across = (xx - w / 2, xx - w / 2, yy - h / 2, yy - h / 2)[side]
    size = h if side < 2 else w
    edge = rng.uniform(0.04, 0.09) * size + np.tan(np.radians(rng.uniform(-3, 3))) * across
    band = np.clip(edge - depth + 0.5, 0, 1)[..., None]  # a one-pixel soft edge
    paint = np.array(RIM_RGB[int(rng.integers(len(RIM_RGB)))], float) + rng.normal(0, 8, 3)
    return table * (1 - band) + (paint + rng.normal(0, 3, (h, w, 1))) * band


def _shadow_around(covered: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The light left on the table by a sheet covering ``covered`` (H, W, 0-1) that casts a
    soft shadow: 1 far from it, 0.8-0.9 at its edge, 0.55-0.75 under it (where its holes show
    the table), the shadow offset a little towards one side (the light comes from the
    other)."""
    h, w = covered.shape
    size = max(h, w)
    dx, dy = rng.uniform(-0.006, 0.006, 2) * size
    shift = np.array([[1, 0, dx], [0, 1, dy]], np.float32)
    moved = cv2.warpAffine(covered, shift, (w, h))
    soft = cv2.GaussianBlur(moved, (0, 0), rng.uniform(0.004, 0.01) * size)
    return 1.0 - rng.uniform(0.25, 0.45) * soft


def _rotation(pitch: float, yaw: float, roll: float) -> np.ndarray:
    cx, sx = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    cz, sz = np.cos(roll), np.sin(roll)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx
