"""Occupancy maps of the arenas: PGM images, ROS ``map_server`` YAML, and their georeferencing.

An :class:`OccupancyMap` holds the image as stored (row 0 = top, ROS convention) and the world
position of its lower-left corner, so ``ax.imshow(m.image, extent=m.extent, cmap="gray")`` draws
it under cell centres given in metres.

* :func:`load_ros_map` reads a ROS ``map_server`` YAML (``image``, ``resolution``, ``origin``,
  ``negate``, ``occupied_thresh``, ``free_thresh``) and its PGM. ROS puts the image's first row
  at the top (largest y). The real arena ``combining_MB_MF_replay/mapDataPath/mymap.yaml`` was
  used by the robot's software with its first row at the *bottom* (``first_row="bottom"``):
  read that way, the pose log and ``voronoiCenters_exp.dat`` fall on the map's free pixels
  (checked in the tests); read the ROS way, they cross walls.
* :func:`circular_arena_map` reads ``Massi2022/map1.pgm``, which has no YAML. Its registration
  to ``state_coords_derived.csv`` is the one of the reference figure script: the wall pixels
  are centred on their mean, scaled by 0.08 m/pixel (not the 0.05 of the PGM comment), shifted
  by (-0.2, +0.2) m, with x along the image rows and y along its columns.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from neurorl.data import data_folder
from neurorl.robot.formats import RobotDataError

UInt8Array = NDArray[np.uint8]
FloatArray = NDArray[np.float64]

CIRCULAR_ARENA_SCALE = 0.08
"""Metres per pixel of ``map1.pgm`` in the reference figure of the circular maze."""

CIRCULAR_ARENA_OFFSET = (-0.2, 0.2)
"""Shift (m) applied to the centred wall pixels of ``map1.pgm`` in the reference figure."""


@dataclass(frozen=True)
class OccupancyMap:
    """A grey-level occupancy image with its position in the world (metres).

    Attributes:
        image: ``(H, W)`` uint8, row 0 at the top (as stored in the PGM); dark = occupied.
        resolution: metres per pixel.
        origin: world ``(x, y)`` of the lower-left corner of the lower-left pixel.
        occupied_thresh: occupancy probability above which a pixel is occupied (ROS).
        free_thresh: occupancy probability below which a pixel is free (ROS).
        negate: ROS ``negate`` flag (white = occupied when true).
        path: the image file.
    """

    image: UInt8Array
    resolution: float
    origin: tuple[float, float]
    occupied_thresh: float = 0.65
    free_thresh: float = 0.196
    negate: bool = False
    path: Path | None = None

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(left, right, bottom, top)`` in metres, for ``matplotlib``'s ``imshow``."""
        height, width = self.image.shape
        x0, y0 = self.origin
        return (x0, x0 + width * self.resolution, y0, y0 + height * self.resolution)

    @property
    def occupancy(self) -> FloatArray:
        """Occupancy probability per pixel, ROS ``map_server`` rule: ``(255 - v) / 255``."""
        value = self.image.astype(np.float64)
        probability: FloatArray = value / 255.0 if self.negate else (255.0 - value) / 255.0
        return probability

    @property
    def occupied(self) -> NDArray[np.bool_]:
        """Pixels whose occupancy probability exceeds ``occupied_thresh``."""
        mask: NDArray[np.bool_] = self.occupancy > self.occupied_thresh
        return mask

    def world_to_pixel(self, xy: FloatArray) -> NDArray[np.int64]:
        """``(N, 2)`` world points -> ``(N, 2)`` (row, column) pixel indices (may be outside)."""
        points = np.atleast_2d(np.asarray(xy, dtype=np.float64))
        height = self.image.shape[0]
        col = np.floor((points[:, 0] - self.origin[0]) / self.resolution)
        row = height - 1 - np.floor((points[:, 1] - self.origin[1]) / self.resolution)
        pixels: NDArray[np.int64] = np.stack([row, col], axis=1).astype(np.int64)
        return pixels


def read_pgm(path: Path | str) -> UInt8Array:
    """Read a PGM image (binary ``P5`` or ASCII ``P2``, max value <= 255, ``#`` comments).

    Raises:
        RobotDataError: wrong magic number, bad header, or too few pixels.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"PGM image {p} not found")
    data = p.read_bytes()
    tokens: list[bytes] = []
    position = 0
    while len(tokens) < 4:
        while position < len(data) and data[position : position + 1].isspace():
            position += 1
        if data[position : position + 1] == b"#":
            while position < len(data) and data[position : position + 1] not in (b"\n", b"\r"):
                position += 1
            continue
        start = position
        while position < len(data) and not data[position : position + 1].isspace():
            position += 1
        if start == position:
            raise RobotDataError(p, None, "truncated PGM header")
        tokens.append(data[start:position])
    magic = tokens[0]
    if magic not in (b"P5", b"P2"):
        raise RobotDataError(p, None, f"not a PGM image (magic {magic!r}, expected P5 or P2)")
    try:
        width, height, max_value = (int(t) for t in tokens[1:])
    except ValueError:
        raise RobotDataError(p, None, f"bad PGM header {b' '.join(tokens)!r}") from None
    if width <= 0 or height <= 0 or not 0 < max_value <= 255:
        raise RobotDataError(p, None, f"unsupported PGM size {width}x{height}, max {max_value}")
    body = data[position + 1 :]
    if magic == b"P5":
        pixels = np.frombuffer(body, dtype=np.uint8)
    else:
        pixels = np.array(body.split(), dtype=np.int64)
        if pixels.size and (pixels.min() < 0 or pixels.max() > max_value):
            raise RobotDataError(p, None, f"PGM pixel values outside [0, {max_value}]")
        pixels = pixels.astype(np.uint8)
    if pixels.size < width * height:
        raise RobotDataError(p, None, f"PGM has {pixels.size} pixels, header says {width * height}")
    image: UInt8Array = pixels[: width * height].reshape(height, width).copy()
    return image


def _parse_yaml_scalar(path: Path, line: int, key: str, text: str) -> str | list[float]:
    value = text.split("#", 1)[0].strip()
    if value.startswith("["):
        if not value.endswith("]"):
            raise RobotDataError(path, line, f"{key}: unterminated list {value!r}")
        try:
            return [float(v) for v in value[1:-1].split(",") if v.strip()]
        except ValueError:
            raise RobotDataError(path, line, f"{key}: list {value!r} is not numeric") from None
    return value.strip("'\"")


def load_ros_map(
    yaml_path: Path | str, *, first_row: Literal["top", "bottom"] = "top"
) -> OccupancyMap:
    """Read a ROS ``map_server`` YAML and the PGM it names (path relative to the YAML).

    Only the flat ``key: value`` form written by ``map_saver`` is accepted.

    Args:
        yaml_path: the YAML file.
        first_row: where the PGM's first row lies in the world: ``"top"`` (ROS) or
            ``"bottom"`` (the image is flipped on loading so that :attr:`OccupancyMap.image`
            always has its first row at the top).

    Raises:
        RobotDataError: a bad line or a missing or invalid field, naming file and line.
    """
    p = Path(yaml_path)
    if not p.is_file():
        raise FileNotFoundError(f"map YAML {p} not found")
    fields: dict[str, tuple[int, str | list[float]]] = {}
    for number, raw in enumerate(p.read_text(encoding="utf-8").splitlines(), start=1):
        content = raw.split("#", 1)[0].strip()
        if not content:
            continue
        key, sep, value = content.partition(":")
        if not sep:
            raise RobotDataError(p, number, f"expected 'key: value', got {content!r}")
        fields[key.strip()] = (number, _parse_yaml_scalar(p, number, key.strip(), value))

    def number_field(key: str, default: float | None = None) -> float:
        if key not in fields:
            if default is None:
                raise RobotDataError(p, None, f"missing field {key!r}")
            return default
        line, value = fields[key]
        try:
            return float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise RobotDataError(p, line, f"{key}: {value!r} is not a number") from None

    if "image" not in fields or not isinstance(fields["image"][1], str):
        raise RobotDataError(p, None, "missing field 'image'")
    if "origin" not in fields or not isinstance(fields["origin"][1], list):
        raise RobotDataError(p, None, "missing field 'origin: [x, y, yaw]'")
    origin_line, origin = fields["origin"]
    assert isinstance(origin, list)
    if len(origin) not in (2, 3):
        raise RobotDataError(p, origin_line, f"origin must be [x, y, yaw], got {origin}")
    if len(origin) == 3 and origin[2] != 0:
        raise RobotDataError(p, origin_line, "rotated maps (yaw != 0) are not supported")
    resolution = number_field("resolution")
    if resolution <= 0:
        raise RobotDataError(p, fields["resolution"][0], "resolution must be positive")
    if first_row not in ("top", "bottom"):
        raise ValueError(f"first_row must be 'top' or 'bottom', got {first_row!r}")
    image_path = p.parent / str(fields["image"][1])
    image = read_pgm(image_path)
    return OccupancyMap(
        image=image if first_row == "top" else np.ascontiguousarray(image[::-1]),
        resolution=resolution,
        origin=(float(origin[0]), float(origin[1])),
        occupied_thresh=number_field("occupied_thresh", 0.65),
        free_thresh=number_field("free_thresh", 0.196),
        negate=bool(number_field("negate", 0.0)),
        path=image_path,
    )


def circular_arena_map(
    pgm_path: Path | str,
    *,
    scale: float = CIRCULAR_ARENA_SCALE,
    offset: tuple[float, float] = CIRCULAR_ARENA_OFFSET,
) -> OccupancyMap:
    """The circular arena image ``map1.pgm`` registered to ``state_coords_derived.csv``.

    The registration is that of the reference figure (see the module docstring): pixel
    ``(i, j)`` (row, column) of a wall sits at ``x = (i - mean_i)·scale + offset_x``,
    ``y = (j - mean_j)·scale + offset_y``, the means taken over the wall (value 0) pixels.
    The image is transposed and flipped so that it is stored in the ROS convention.
    """
    raw = read_pgm(pgm_path)
    walls = np.argwhere(raw == 0)
    if walls.size == 0:
        raise RobotDataError(Path(pgm_path), None, "no wall (value 0) pixel to register the map")
    mean_row, mean_col = walls.mean(axis=0)
    # stored[r, c]: column c <-> x <-> raw row i = c; row r from the top <-> y <-> raw column
    # j = W_raw - 1 - r
    stored: UInt8Array = np.ascontiguousarray(raw.T[::-1, :])
    origin = (
        -mean_row * scale + offset[0] - scale / 2,
        -mean_col * scale + offset[1] - scale / 2,
    )
    return OccupancyMap(image=stored, resolution=scale, origin=origin, path=Path(pgm_path))


def circular_maze_map(data_dir: Path | str | None = None) -> OccupancyMap:
    """``map1.pgm`` registered to the circular maze's cell centres (figure background)."""
    return circular_arena_map(data_folder("Massi2022", data_dir) / "map1.pgm")


def realistic_world_map(data_dir: Path | str | None = None) -> OccupancyMap:
    """The real arena's SLAM map (``mapDataPath/mymap.yaml``), in the cell centres' frame.

    The PGM is read with its first row at the bottom (see the module docstring).
    """
    folder = data_folder("combining_MB_MF_replay", data_dir) / "mapDataPath"
    return load_ros_map(folder / "mymap.yaml", first_row="bottom")
