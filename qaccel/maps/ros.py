"""ROS map_server maps: a YAML file and its PGM image (docs/spec.md section 11.5).

The YAML is read with PyYAML and the PGM (binary P5 or ASCII P2, maxval 255) with Pillow. A pixel of
value x is free when 255 - x < 255 * free_thresh (x < 255 * free_thresh with ``negate: 1``), occupied
when 255 - x > 255 * occupied_thresh, unknown otherwise; ``--cell-size`` joins k x k pixels into a
cell that is free only when all its pixels are free (unknown space is a wall).
"""

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from PIL import Image, UnidentifiedImageError

from ..errors import UserError
from ..tiles import Tile
from .grid import check_size

FIELDS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")


@dataclass(frozen=True)
class RosMap:
    """A ROS map joined into cells: ``tiles`` (``T``/``W``), the metres of a pixel ``resolution``,
    ``origin`` (x, y) of the image's bottom-left pixel, ``k`` pixels a cell, the image's height
    ``height_px`` in pixels, and the file's ``name``."""

    tiles: np.ndarray
    resolution: float
    origin: tuple
    k: int
    height_px: int
    width_px: int
    name: str

    def cell_of_xy(self, x, y, flag):
        """The cell (row, column) of the point (x, y) in metres in the map frame; :class:`UserError`
        naming ``flag`` when it lies outside the image."""
        px = math.floor((x - self.origin[0]) / self.resolution)
        py = self.height_px - 1 - math.floor((y - self.origin[1]) / self.resolution)
        if not (0 <= px < self.width_px and 0 <= py < self.height_px):
            raise UserError(f"{flag} {x},{y}: the point is outside {self.name}'s image (pixel column {px}, "
                            f"row {py}; the image is {self.width_px}x{self.height_px} pixels)")
        return py // self.k, px // self.k


def is_ros(path):
    """True when ``path`` names a ROS map's YAML file (by its suffix)."""
    return Path(path).suffix.lower() in (".yaml", ".yml")


def _number(meta, key, name):
    value = meta[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise UserError(f"{name}: field {key!r} is {value!r}; expected a number")
    return float(value)


def _meta(path):
    name = str(path)
    try:
        meta = yaml.safe_load(Path(path).read_text())
    except (OSError, UnicodeDecodeError) as err:
        raise UserError(f"{name}: cannot read the map file: {err}") from None
    except yaml.YAMLError as err:
        raise UserError(f"{name}: not a YAML file: {str(err).splitlines()[0]}") from None
    if not isinstance(meta, dict):
        raise UserError(f"{name}: expected a ROS map_server YAML mapping with the fields {', '.join(FIELDS)}")
    missing = [key for key in FIELDS if key not in meta]
    if missing:
        raise UserError(f"{name}: field {missing[0]!r} is missing; a ROS map has {', '.join(FIELDS)}")
    origin = meta["origin"]
    if not isinstance(origin, list) or len(origin) < 2 or any(
            isinstance(v, bool) or not isinstance(v, (int, float)) for v in origin):
        raise UserError(f"{name}: field 'origin' is {origin!r}; expected [x, y, yaw] in metres")
    res = _number(meta, "resolution", name)
    free, occ = _number(meta, "free_thresh", name), _number(meta, "occupied_thresh", name)
    if res <= 0:
        raise UserError(f"{name}: field 'resolution' is {res}; expected metres per pixel > 0")
    if not 0 <= free <= occ <= 1:
        raise UserError(f"{name}: free_thresh {free} and occupied_thresh {occ}: expected "
                        f"0 <= free_thresh <= occupied_thresh <= 1")
    if meta["negate"] not in (0, 1, True, False):
        raise UserError(f"{name}: field 'negate' is {meta['negate']!r}; expected 0 or 1")
    return meta, res, free, occ, (float(origin[0]), float(origin[1]))


def _pixels(image, name):
    try:
        with Image.open(image) as img:
            if img.format != "PPM" or img.mode not in ("L", "1"):
                raise UserError(f"{name}: image {image}: a {img.format} {img.mode} image; expected a "
                                f"grey PGM (P2 or P5)")
            return np.asarray(img.convert("L"), dtype=np.int64)
    except FileNotFoundError:
        raise UserError(f"{name}: image {image}: no such file (the path is relative to the YAML file)") from None
    except (OSError, UnidentifiedImageError, SyntaxError, ValueError) as err:
        raise UserError(f"{name}: image {image}: not a PGM that parses ({err})") from None


def cell_factor(cell_size, resolution, name):
    """k, the pixels a cell side: round(cell_size / resolution) >= 1 with cell_size = k * resolution
    to within 1e-9 * cell_size; 1 without a cell size."""
    if cell_size is None:
        return 1
    k = round(cell_size / resolution)
    if cell_size <= 0 or k < 1 or abs(cell_size - k * resolution) > 1e-9 * cell_size:
        raise UserError(f"--cell-size {cell_size}: expected a whole multiple of {name}'s resolution "
                        f"{resolution} m (for example {resolution * max(k, 1):g})")
    return k


def read(path, cell_size=None):
    """The :class:`RosMap` of the ROS map ``path`` at ``cell_size`` metres a cell (None: one pixel)."""
    name = str(path)
    meta, res, free_t, occ_t, origin = _meta(path)
    pixels = _pixels(Path(path).parent / str(meta["image"]), name)
    h, w = pixels.shape
    k = cell_factor(cell_size, res, name)
    occ = (255 - pixels) / 255.0 if not meta["negate"] else pixels / 255.0
    free = occ < free_t  # occupied (> occupied_thresh) and unknown are both walls in a cell
    rows, cols = -(-h // k), -(-w // k)
    check_size(rows, cols, f"{name} at {k} pixel(s) a cell")
    padded = np.zeros((rows * k, cols * k), dtype=bool)
    padded[:h, :w] = free
    pad_ok = np.zeros_like(padded)
    pad_ok[:h, :w] = True  # pixels beyond the image do not make a partial cell a wall
    blocks = (padded | ~pad_ok).reshape(rows, k, cols, k).all(axis=(1, 3))
    tiles = np.where(blocks, Tile.T, Tile.W).astype(np.uint8)
    return RosMap(tiles, res, origin, k, h, w, name)
