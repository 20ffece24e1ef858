"""Maps from images (``arena.map``, ``arena.resolution``): dark pixels are walls.

A map is read with Pillow and cut into axis-aligned rectangles that together
cover exactly its dark pixels: each row's runs of dark pixels, and a run that
has the same columns as the run right below it in the image joins that run's
rectangle. A maze or an office plan of straight walls becomes about one
rectangle per wall piece, whatever its length in pixels, so the lidar and
pymunk see tens to thousands of boxes instead of a box per pixel
(docs/reference/scenario-format.md, "Maps"). The cut is vectorised with numpy:
a 1000 × 1000 px map loads in well under a second (``swarmphys bench``).

Pixel (column c, row r) of a W × H image covers [c·res, (c + 1)·res] ×
[(H − 1 − r)·res, (H − r)·res] in the world: row 0 is the top of the image, the
image's lower-left corner is the arena's origin.
"""

from __future__ import annotations

import functools
import hashlib
import io
import os
import stat
import warnings
from dataclasses import dataclass

import numpy as np

DARK_BELOW = 0.5
"""A pixel is a wall when its luminance (ITU-R 601, Pillow's ``L``) is below this
fraction of full white, and it is not transparent (alpha below half is free space)."""
MAX_MAP_PIXELS = 4_000_000
"""Most pixels (cells) a map may have: 2000 × 2000; checked before decoding."""
MAX_MAP_BYTES = 64 * 2**20
"""Largest map file, bytes, checked from its size before it is read: a 2000 × 2000 px
image of 16-bit RGBA, uncompressed, is 32 MB; 64 MiB leaves room for any format's
overhead and stops a huge (or sparse) file from being read into memory whole."""
MAX_MAP_SHAPES = 10_000
"""Most rectangles a map may become (a checkerboard of 4 M px would be 2 M)."""


class MapError(ValueError):
    """The map file cannot be used: the message says why (the scenario names the key)."""


@dataclass(frozen=True)
class MapWalls:
    """The walls of a map image, m.

    rects (K, 4): x0, y0, x1, y1 of each rectangle (x0 < x1, y0 < y1), in the
    order of their top-left pixel (rows from the top, columns from the left).
    pixels: (width, height) of the image; sha256: of the file's bytes.
    """

    rects: np.ndarray
    pixels: tuple[int, int]
    sha256: str
    resolution: float

    @property
    def extent(self) -> tuple[float, float]:
        """Width and height the image covers, m."""
        return self.pixels[0] * self.resolution, self.pixels[1] * self.resolution


def dark_pixels(path: str) -> tuple[np.ndarray, str]:
    """(H, W) bool wall mask of the image at ``path`` (row 0 the top) and the SHA-256
    of its bytes; :class:`MapError` for a file that is missing, not a regular file,
    not an image, larger than :data:`MAX_MAP_BYTES` or than :data:`MAX_MAP_PIXELS`."""
    from PIL import Image, UnidentifiedImageError

    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise MapError(f"map file not found: {path}") from None
    except OSError as e:
        raise MapError(f"cannot read the map {path}: {e.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise MapError(f"the map {path} is not a regular file (expected a PNG image)")
    if st.st_size > MAX_MAP_BYTES:
        raise MapError(_too_large(path, st.st_size))
    try:
        with open(path, "rb") as fh:
            blob = fh.read(MAX_MAP_BYTES + 1)
    except OSError as e:
        raise MapError(f"cannot read the map {path}: {e.strerror}") from None
    if len(blob) > MAX_MAP_BYTES:  # it grew since the stat
        raise MapError(_too_large(path, len(blob)))
    try:
        with warnings.catch_warnings():  # our own limit below, far under Pillow's
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            img = Image.open(io.BytesIO(blob))
        w, h = img.size
        if w * h > MAX_MAP_PIXELS:
            raise MapError(f"the map {path} has {w} × {h} = {w * h:,} pixels; at most "
                           f"{MAX_MAP_PIXELS:,} (each pixel is one cell of the map)")
        img.load()
    except Image.DecompressionBombError:
        raise MapError(f"the map {path} has more than {MAX_MAP_PIXELS:,} pixels (Pillow "
                       f"refuses its size as a decompression bomb); at most "
                       f"{MAX_MAP_PIXELS:,}") from None
    except UnidentifiedImageError:
        raise MapError(f"the map {path} is not an image Pillow can read "
                       f"(expected a PNG)") from None
    except (OSError, SyntaxError, ValueError) as e:
        if isinstance(e, MapError):
            raise
        raise MapError(f"the map {path} is a damaged image ({e})") from None
    if w == 0 or h == 0:
        raise MapError(f"the map {path} has no pixels")
    return wall_mask(img, path), hashlib.sha256(blob).hexdigest()


def _too_large(path: str, size: int) -> str:
    return (f"the map {path} is {size:,} bytes; at most {MAX_MAP_BYTES:,} "
            f"({MAX_MAP_BYTES // 2**20} MiB, far more than a {MAX_MAP_PIXELS:,}-pixel image needs)")


INTEGER_MODES = ("I", "I;16", "I;16B", "I;16L")
"""Greyscale of more than 8 bits: full white is 65535 for 16-bit modes, and for ``I``
when some value is above 255 (a 16-bit PNG), else 255."""
MODES = ("1", "L", "LA", "La", "P", "PA", "RGB", "RGBA", "RGBa", "F", *INTEGER_MODES)
"""The Pillow image modes a map may have; others (CMYK, YCbCr, LAB, HSV, ...) are
refused, naming the mode, rather than guessed at."""


def wall_mask(img, path: str) -> np.ndarray:
    """Dark, opaque pixels of a Pillow image as an (H, W) bool array. Transparency in
    every form Pillow reports (``Image.has_transparency_data``) is free space: an
    alpha channel (LA, La, PA, RGBA, RGBa) below half, a palette's transparent
    entries (a ``transparency`` index or bytes, or an RGBA palette) and a colour key
    (PNG ``tRNS`` of a 1, L, I or RGB image: the pixels of exactly that value).
    A float image (``F``) holds luminance in [0, 1], 1 white."""
    mode = img.mode
    if mode not in MODES:
        raise MapError(f"the map {path} is an image of mode {mode}, which is not read as "
                       f"walls; save it as greyscale, RGB, RGBA or palette (modes "
                       f"{', '.join(MODES)})")
    key = img.info.get("transparency")
    if mode in INTEGER_MODES:
        a = np.asarray(img, dtype=np.float64)
        full = 65535.0 if mode.startswith("I;16") or a.max(initial=0) > 255 else 255.0
        dark = a < DARK_BELOW * full
        return dark & (a != key) if isinstance(key, int) else dark
    if mode == "F":
        a = np.asarray(img, dtype=np.float64)
        if a.size and not (np.isfinite(a).all() and a.min() >= 0 and a.max() <= 1):
            found = "non-finite values" if not np.isfinite(a).all() else \
                f"values in [{a.min():.6g}, {a.max():.6g}]"
            raise MapError(f"the map {path} is a float image (mode F), read as luminance in "
                           f"[0, 1] (1 white); it holds {found}")
        return a < DARK_BELOW
    if not img.has_transparency_data:
        return np.asarray(img.convert("L")) < DARK_BELOW * 255
    # Pillow turns a colour key into alpha only on the way to RGBA from RGB
    la = np.asarray((img.convert("RGBA") if mode == "RGB" else img).convert("LA"))
    return (la[..., 0] < DARK_BELOW * 255) & (la[..., 1] >= 128)


def rectangles(mask: np.ndarray) -> np.ndarray:
    """(K, 4) int rectangles c0, r0, c1, r1 (pixel columns [c0, c1), rows [r0, r1))
    that cover exactly the True cells of ``mask`` without overlapping: each row's
    runs, merged down the image while the run below has the same columns."""
    h, w = mask.shape
    padded = np.zeros((h, w + 2), dtype=np.int8)
    padded[:, 1:-1] = mask
    edges = np.diff(padded, axis=1)
    rs, c0 = np.nonzero(edges == 1)   # row-major: runs of a row left to right
    _, c1 = np.nonzero(edges == -1)
    if len(rs) == 0:
        return np.zeros((0, 4), dtype=np.int64)
    order = np.lexsort((rs, c1, c0))  # runs of equal columns, top to bottom
    r, a, b = rs[order], c0[order], c1[order]
    new = np.ones(len(r), dtype=bool)
    new[1:] = (a[1:] != a[:-1]) | (b[1:] != b[:-1]) | (r[1:] != r[:-1] + 1)
    starts = np.flatnonzero(new)
    ends = np.append(starts[1:], len(r)) - 1
    out = np.stack([a[starts], r[starts], b[starts], r[ends] + 1], axis=1).astype(np.int64)
    return out[np.lexsort((out[:, 0], out[:, 1]))]


@functools.lru_cache(maxsize=16)
def _load(path: str, mtime_ns: int, size: int, resolution: float) -> MapWalls:
    mask, digest = dark_pixels(path)
    h, w = mask.shape
    px = rectangles(mask)
    if len(px) > MAX_MAP_SHAPES:
        raise MapError(f"the map {path} becomes {len(px):,} rectangles; at most "
                       f"{MAX_MAP_SHAPES:,} (use fewer, straighter walls)")
    rects = np.empty((len(px), 4))
    rects[:, 0] = px[:, 0] * resolution
    rects[:, 2] = px[:, 2] * resolution
    rects[:, 1] = (h - px[:, 3]) * resolution
    rects[:, 3] = (h - px[:, 1]) * resolution
    rects.setflags(write=False)
    return MapWalls(rects=rects, pixels=(w, h), sha256=digest, resolution=resolution)


def load_map(path: str, resolution: float) -> MapWalls:
    """The walls of the map at ``path`` with ``resolution`` m per pixel; read once per
    (file version, resolution) and cached, since a sweep validates its scenario often."""
    try:
        st = os.stat(path)
        key = (st.st_mtime_ns, st.st_size)
    except OSError:
        key = (0, 0)  # dark_pixels says why
    return _load(path, *key, float(resolution))
