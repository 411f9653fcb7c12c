"""Map images: PGM (``P5`` binary, ``P2`` text; 8 or 16 bits) read here, other formats by Pillow.

Every reader returns grey values scaled to 0..255 as uint8 ``[H, W]``, row 0 the top of the
image. A 16-bit image is scaled by its own range (``v * 255 / 65535``), never clipped: a
16-bit PNG once read through Pillow's ``convert("L")``, which clips every value above 255
to white, so unknown and dark pixels became free floor.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from components.env.maps.errors import MapFormatError

#: Pillow modes of 16-bit grey images (``"I"``: 32-bit integers, what older Pillows give a 16-bit PNG).
_WIDE_MODES: tuple[str, ...] = ("I;16", "I;16B", "I;16L", "I;16N", "I")


def _line_col(data: bytes, offset: int) -> tuple[int, int]:
    """1-based line and column of byte ``offset`` in ``data``."""
    line = data.count(b"\n", 0, offset) + 1
    return line, offset - (data.rfind(b"\n", 0, offset) + 1) + 1


def _next_token(data: bytes, pos: int) -> tuple[bytes, int, int]:
    """The next whitespace-separated PGM token at or after ``pos``, skipping ``#`` comments.

    Returns:
        ``(token, start offset, end offset)``; the token is empty at end of data.
    """
    n = len(data)
    while pos < n:
        if data[pos] == ord("#"):
            end = data.find(b"\n", pos)
            pos = n if end < 0 else end + 1
        elif data[pos : pos + 1].isspace():
            pos += 1
        else:
            break
    start = pos
    while pos < n and not data[pos : pos + 1].isspace() and data[pos] != ord("#"):
        pos += 1
    return data[start:pos], start, pos


def _header_int(data: bytes, pos: int, what: str, low: int, high: int, source: str) -> tuple[int, int]:
    token, start, end = _next_token(data, pos)
    if not token.isdigit() or not low <= int(token) <= high:
        got = repr(token.decode("latin-1")) if token else "end of file"
        raise MapFormatError(f"bad PGM header: expected {what} as an integer in {low}..{high}, got {got}",
                             source, *_line_col(data, start))
    return int(token), end


def parse_pgm(data: bytes, source: str = "<bytes>") -> np.ndarray:
    """Decode a PGM image (``P5`` binary or ``P2`` text).

    Args:
        data: The file's bytes.
        source: What to call the data in error messages.

    Returns:
        uint8 ``[H, W]`` grey values scaled to 0..255, row 0 the top of the image.

    Raises:
        MapFormatError: a bad magic number, header value or raster, with its line and column.
    """
    magic = data[:2]
    if magic not in (b"P5", b"P2"):
        raise MapFormatError(f"expected a PGM image starting with 'P5' or 'P2', got {magic!r}", source, 1, 1)
    width, pos = _header_int(data, 2, "the width", 1, 1 << 24, source)
    height, pos = _header_int(data, pos, "the height", 1, 1 << 24, source)
    maxval, pos = _header_int(data, pos, "the maximum grey value", 1, 65535, source)
    count = width * height
    if magic == b"P5":
        size = 1 if maxval < 256 else 2
        raster = data[pos + 1:]
        if raster[count * size:] in (b"\n", b"\r\n"):  # a line end some writers add after the raster
            raster = raster[:count * size]
        if len(raster) < count * size:
            raise MapFormatError(f"truncated PGM raster: expected {count * size} bytes for {width}x{height} "
                                 f"pixels, got {len(raster)}", source)
        if len(raster) > count * size:
            raise MapFormatError(_size_mismatch(width, height, size, len(raster)), source)
        values = np.frombuffer(raster, dtype=np.uint8 if size == 1 else ">u2").astype(np.int64)
    else:
        values = _parse_p2_raster(data, pos, count, maxval, source)
    if int(values.max(initial=0)) > maxval:
        raise MapFormatError(f"expected pixel values <= {maxval} (the header's maximum), got "
                             f"{int(values.max())}", source)
    scaled = values if maxval == 255 else np.rint(values * (255.0 / maxval))
    return scaled.astype(np.uint8).reshape(height, width)


def _size_mismatch(width: int, height: int, size: int, got: int) -> str:
    """The error for a binary raster longer than its header says, naming both sizes."""
    found = f"{got} bytes"
    if got % (width * size) == 0:
        found += f", {width}x{got // (width * size)} pixels at the header's width"
    return (f"PGM raster size differs from its header: the header says {width}x{height} pixels "
            f"({width * height * size} bytes), the file holds {found}")


def _parse_p2_raster(data: bytes, pos: int, count: int, maxval: int, source: str) -> np.ndarray:
    """The ``count`` text pixel values of a ``P2`` image after header offset ``pos``."""
    tokens = re.sub(rb"#[^\n]*", b"", data[pos:]).split()
    if len(tokens) == count and all(t.isdigit() for t in tokens):
        values = np.array([int(t) for t in tokens], dtype=np.int64)
        if int(values.max(initial=0)) <= maxval:
            return values
    for index in range(count + 1):  # slow path: find the bad token and where it is
        token, start, pos = _next_token(data, pos)
        if index == count:
            if token:
                raise MapFormatError(f"PGM raster size differs from its header: expected {count} pixel values "
                                     f"(the header's size), got more: {len(tokens)}",
                                     source, *_line_col(data, start))
            break
        if not token:
            raise MapFormatError(f"truncated PGM raster: expected {count} pixel values, got {index}",
                                 source, *_line_col(data, start))
        if not token.isdigit() or int(token) > maxval:
            raise MapFormatError(f"expected a pixel value in 0..{maxval}, got {token.decode('latin-1')!r}",
                                 source, *_line_col(data, start))
    raise MapFormatError("unreadable PGM raster", source)  # pragma: no cover - the checks above cover it


def read_image(path: Path) -> np.ndarray:
    """Grey values uint8 ``[H, W]`` of a PGM (read here) or any image Pillow reads (16-bit grey scaled).

    Raises:
        MapFormatError: a missing or unreadable file, an image Pillow cannot read, or grey values
            past 16 bits.
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise MapFormatError(f"expected an existing, readable image file, got {exc.strerror or exc}",
                             str(path)) from exc
    if data[:2] in (b"P5", b"P2") or path.suffix.lower() == ".pgm":
        return parse_pgm(data, str(path))
    try:
        from PIL import Image  # only needed for non-PGM images

        with Image.open(path) as image:
            if image.mode in _WIDE_MODES:
                return _scale_wide(np.asarray(image, dtype=np.int64), image.mode, str(path))
            return np.asarray(image.convert("L"), dtype=np.uint8)
    except OSError as exc:
        raise MapFormatError(f"expected an image Pillow can read, got: {exc}", str(path)) from exc


def _scale_wide(values: np.ndarray, mode: str, source: str) -> np.ndarray:
    """16-bit grey values scaled to 0..255 as :func:`parse_pgm` scales a 16-bit PGM."""
    if values.size and (int(values.min()) < 0 or int(values.max()) > 65535):
        raise MapFormatError(f"expected 8- or 16-bit grey values (0..65535), got {int(values.min())}.."
                             f"{int(values.max())} in a Pillow {mode!r} image", source)
    return np.rint(values * (255.0 / 65535)).astype(np.uint8)
