"""ROS map_server maps: a YAML file and its PGM image (docs/spec.md section 11.5).

The YAML is read with PyYAML and the PGM (binary P5 or ASCII P2, maxval 255) with Pillow (:func:`parse_pgm`). A
pixel of value x is free when 255 - x < 255 * free_thresh (x < 255 * free_thresh with ``negate: 1``),
occupied when 255 - x > 255 * occupied_thresh, unknown otherwise; ``--cell-size`` joins k x k pixels into
a cell that is free only when all its pixels are free (occupied and unknown space are walls).
"""

import io
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from PIL import Image, UnidentifiedImageError

from ..errors import UserError
from ..tiles import Tile
from .grid import MAX_SIDE

FIELDS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")


@dataclass(frozen=True)
class RosMap:
    """A ROS map joined into cells: ``tiles`` (``T``/``W``), the metres of a pixel ``resolution``,
    ``origin`` (x, y) of the image's bottom-left pixel, ``k`` pixels a cell, the image's height
    ``height_px`` and width ``width_px`` in pixels, and the file's ``name``."""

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
            raise UserError(f"{flag} {x:g},{y:g}: the point is outside {self.name}'s image (pixel column {px}, "
                            f"row {py}; the image is {self.width_px}x{self.height_px} pixels)")
        return py // self.k, px // self.k


def is_ros(path):
    """True when ``path`` names a ROS map's YAML file (by its suffix)."""
    return Path(path).suffix.lower() in (".yaml", ".yml")


def _finite(value):
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


def _number(meta, key, name):
    value = meta[key]
    if not _finite(value):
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
    if not isinstance(origin, list) or len(origin) < 2 or not all(_finite(v) for v in origin):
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
    if not isinstance(meta["image"], str) or not meta["image"]:
        raise UserError(f"{name}: field 'image' is {meta['image']!r}; expected the PGM file's path")
    return meta, res, free, occ, (float(origin[0]), float(origin[1]))


#: A PGM header: magic, width, height, maxval (whitespace and ``#`` comments between), then one space.
_HEADER = re.compile(rb"(P[25])(?:\s+|#[^\n]*\n)+(\d+)(?:\s+|#[^\n]*\n)+(\d+)(?:\s+|#[^\n]*\n)+(\d+)\s")


def parse_pgm(data, where):
    """The pixels, an int64 array (height, width), of the bytes ``data`` of a binary (P5) or ASCII (P2)
    PGM of maxval 255, decoded by Pillow; :class:`UserError` naming ``where`` for anything else (the
    header is read here only to insist on maxval 255, which Pillow would otherwise rescale)."""
    if data[:2] not in (b"P2", b"P5"):
        raise UserError(f"{where}: not a PGM that parses (it starts {data[:2]!r}; expected P2 or P5)")
    head = _HEADER.match(data)
    if not head:
        raise UserError(f"{where}: not a PGM that parses (its header lacks the width, height or maxval)")
    w, h, maxval = (int(g) for g in head.groups()[1:])
    if w < 1 or h < 1 or maxval != 255:
        raise UserError(f"{where}: a {w}x{h} PGM of maxval {maxval}; expected at least 1x1 pixels of maxval 255")
    try:
        with Image.open(io.BytesIO(data), formats=["PPM"]) as img:
            img.load()
            pixels = np.asarray(img, dtype=np.int64)
    except (OSError, ValueError, SyntaxError, UnidentifiedImageError) as err:
        raise UserError(f"{where}: not a PGM that parses ({err}; expected {w}x{h} = {w * h} pixel values "
                        f"0..255)") from None
    if pixels.shape != (h, w):
        raise UserError(f"{where}: not a PGM that parses ({pixels.shape} pixels; expected {h}x{w})")
    return pixels


def _pixels(image, name):
    try:
        data = Path(image).read_bytes()
    except FileNotFoundError:
        raise UserError(f"{name}: image {image}: no such file (the path is relative to the YAML file)") from None
    except OSError as err:
        raise UserError(f"{name}: image {image}: cannot read it ({err.strerror or err})") from None
    return parse_pgm(data, f"{name}: image {image}")


def cell_factor(cell_size, resolution, name):
    """k, the pixels a cell side: round(cell_size / resolution) >= 1 with cell_size = k * resolution
    to within 1e-9 * cell_size; 1 without a cell size."""
    if cell_size is None:
        return 1
    k = round(cell_size / resolution) if math.isfinite(cell_size) and cell_size > 0 else 0
    if k < 1 or abs(cell_size - k * resolution) > 1e-9 * cell_size:
        raise UserError(f"--cell-size {cell_size:g}: expected a whole multiple of {name}'s resolution "
                        f"{resolution:g} m (for example {resolution * max(k, 1):g})")
    return k


def free_pixels(pixels, negate, free_thresh):
    """The free pixels (a bool array) of a map_server image: 255 - x < 255 * free_thresh, or with
    ``negate`` x < 255 * free_thresh (docs/spec.md section 11.5)."""
    occupancy = pixels if negate else 255 - pixels
    return occupancy < 255 * free_thresh


def join_cells(free, k):
    """The tiles of ``free`` (bool pixels) joined k x k from the top-left corner: ``T`` where every pixel
    of the block is free, else ``W``; a partial block at the right or bottom edge is a cell of the pixels
    it has."""
    h, w = free.shape
    rows, cols = -(-h // k), -(-w // k)
    padded = np.ones((rows * k, cols * k), dtype=bool)  # pixels beyond the image do not make a cell a wall
    padded[:h, :w] = free
    blocks = padded.reshape(rows, k, cols, k).all(axis=(1, 3))
    return np.where(blocks, Tile.T, Tile.W).astype(np.uint8)


def read(path, cell_size=None):
    """The :class:`RosMap` of the ROS map ``path`` at ``cell_size`` metres a cell (None: one pixel)."""
    name = str(path)
    meta, res, free_t, _, origin = _meta(path)
    pixels = _pixels(Path(path).parent / meta["image"], name)
    h, w = pixels.shape
    k = cell_factor(cell_size, res, name)
    rows, cols = -(-h // k), -(-w // k)
    if rows > MAX_SIDE or cols > MAX_SIDE:
        least = -(-max(h, w) // MAX_SIDE)
        raise UserError(f"{name}: at {k * res:g} m a cell ({k} pixel(s)) the map is {rows}x{cols}; at most "
                        f"{MAX_SIDE}x{MAX_SIDE} is supported: give --cell-size {least * res:g} or more")
    tiles = join_cells(free_pixels(pixels, bool(meta["negate"]), free_t), k)
    return RosMap(tiles, res, origin, k, h, w, name)
