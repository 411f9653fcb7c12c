"""ROS map_server occupancy grids: PGM reading, thresholds and resampling to 0.5 m tiles."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from components.env.maps.errors import MapFormatError
from components.env.maps.images import parse_pgm
from components.env.maps.rosmap import read_rosmap, resample_free

FREE, OCCUPIED, UNKNOWN = 254, 0, 205
YAML = "image: {image}\nresolution: {res}\norigin: [-1.0, -2.0, 0.0]\nnegate: {negate}\n" \
       "occupied_thresh: 0.65\nfree_thresh: 0.196\n"


def write_p5(path: Path, pixels: np.ndarray, comment: bool = True) -> None:
    h, w = pixels.shape
    header = b"P5\n" + (b"# CREATOR: test\n" if comment else b"") + f"{w} {h}\n255\n".encode()
    path.write_bytes(header + pixels.astype(np.uint8).tobytes())


def write_p2(path: Path, pixels: np.ndarray, maxval: int = 255) -> None:
    h, w = pixels.shape
    rows = "\n".join(" ".join(str(int(v)) for v in row) for row in pixels)
    path.write_text(f"P2\n# ascii\n{w} {h}\n{maxval}\n{rows}\n", encoding="ascii")


def write_map(tmp_path: Path, pixels: np.ndarray, res: float = 0.25, negate: int = 0,
              name: str = "floor", ascii_pgm: bool = False) -> Path:
    (write_p2 if ascii_pgm else write_p5)(tmp_path / f"{name}.pgm", pixels)
    yaml_path = tmp_path / f"{name}.yaml"
    yaml_path.write_text(YAML.format(image=f"{name}.pgm", res=res, negate=negate), encoding="utf-8")
    return yaml_path


def sample_pixels() -> np.ndarray:
    """9 x 13 pixels at 0.25 m: 2 x 2 pixels a tile, so 5 x 7 tiles, the last row and column partial."""
    pixels = np.full((9, 13), FREE, dtype=np.uint8)
    pixels[0, 1] = OCCUPIED  # tile (0, 0): the top of the image is row 0
    pixels[3, 9] = UNKNOWN  # tile (1, 4): unknown makes an obstacle
    pixels[5, 4] = 120  # occupancy 0.53, between the thresholds: unknown -> tile (2, 2)
    pixels[7, 2] = 215  # occupancy 0.153 < free_thresh: still free (tile (3, 1))
    return pixels


def expected_obstacles() -> np.ndarray:
    obstacles = np.zeros((5, 7), dtype=bool)
    obstacles[0, 0] = obstacles[1, 4] = obstacles[2, 2] = True
    obstacles[4, :] = True  # half outside the image
    obstacles[:, 6] = True
    return obstacles


@pytest.mark.parametrize("ascii_pgm", [False, True])
def test_partial_occupied_and_unknown_tiles_become_obstacles(tmp_path: Path, ascii_pgm: bool) -> None:
    gmap = read_rosmap(write_map(tmp_path, sample_pixels(), ascii_pgm=ascii_pgm))
    assert gmap.shape == (5, 7)
    np.testing.assert_array_equal(gmap.obstacles, expected_obstacles())
    assert gmap.name == "floor"
    assert gmap.start == (0, 1)
    assert gmap.unreachable == []


def test_negate_flips_the_grey_scale(tmp_path: Path) -> None:
    pixels = 255 - sample_pixels()
    gmap = read_rosmap(write_map(tmp_path, pixels, negate=1))
    np.testing.assert_array_equal(gmap.obstacles, expected_obstacles())


def test_fine_resolution_needs_every_pixel_free(tmp_path: Path) -> None:
    pixels = np.full((20, 30), FREE, dtype=np.uint8)  # 0.05 m: 10 x 10 pixels a tile -> 2 x 3 tiles
    pixels[19, 29] = OCCUPIED
    pixels[10, 10] = UNKNOWN
    gmap = read_rosmap(write_map(tmp_path, pixels, res=0.05))
    np.testing.assert_array_equal(gmap.obstacles, [[0, 0, 0], [0, 1, 1]])


def test_coarse_pixels_cover_several_tiles(tmp_path: Path) -> None:
    pixels = np.array([[FREE, OCCUPIED, FREE]], dtype=np.uint8)  # 1 m pixels: 2 x 6 tiles
    gmap = read_rosmap(write_map(tmp_path, pixels, res=1.0))
    np.testing.assert_array_equal(gmap.obstacles, [[0, 0, 1, 1, 0, 0]] * 2)
    assert gmap.unreachable == [(0, 4), (0, 5), (1, 4), (1, 5)]


def test_straddling_pixel_blocks_both_tiles() -> None:
    free = np.ones((5, 5), dtype=bool)  # 0.3 m pixels, 1.5 m: pixel 1 spans 0.3-0.6 m, tiles 0 and 1
    free[1, 0] = False
    np.testing.assert_array_equal(resample_free(free, 0.3, 0.5), [[1, 0, 0], [1, 0, 0], [0, 0, 0]])
    free = np.ones((5, 5), dtype=bool)  # 0.25 m pixels, 1.25 m: the third tile is half outside
    free[0, 0] = False
    np.testing.assert_array_equal(resample_free(free, 0.25, 0.5), [[1, 0, 1], [0, 0, 1], [1, 1, 1]])


def test_unreachable_free_tiles_are_reported(tmp_path: Path) -> None:
    pixels = np.full((8, 12), FREE, dtype=np.uint8)  # 0.25 m -> 4 x 6 tiles
    pixels[:, 6:8] = OCCUPIED  # a wall down tile column 3
    gmap = read_rosmap(write_map(tmp_path, pixels))
    assert gmap.reachable_tiles == 12
    assert gmap.unreachable == [(r, c) for r in range(4) for c in (4, 5)]


def test_pgm_values_are_scaled_by_maxval() -> None:
    grey = parse_pgm(b"P2\n3 1\n15\n15 0 7\n")
    np.testing.assert_array_equal(grey, [[255, 0, 119]])
    wide = parse_pgm(b"P5 2 1 65535\n" + np.array([65535, 0], dtype=">u2").tobytes())
    np.testing.assert_array_equal(wide, [[255, 0]])


@pytest.mark.parametrize(
    ("data", "line", "column", "words"),
    [
        (b"P6\n1 1\n255\n\x00", 1, 1, "'P5' or 'P2'"),
        (b"P5\n# c\n4 x\n255\n", 3, 3, "the height"),
        (b"P5\n4 2\n0\n", 3, 1, "maximum grey value"),
        (b"P2\n3 2\n9\n1 2 3\n4 10 6\n", 5, 3, "0..9"),
        (b"P2\n3 2\n9\n1 2 3\n4 5\n", 6, 1, "got 5"),
        (b"P2\n2 1\n9\n1 2 3\n", 4, 5, "got more"),
    ],
)
def test_pgm_errors_name_line_and_column(data: bytes, line: int, column: int, words: str) -> None:
    with pytest.raises(MapFormatError) as info:
        parse_pgm(data, "x.pgm")
    assert (info.value.source, info.value.line, info.value.column) == ("x.pgm", line, column)
    assert words in str(info.value)


def test_truncated_binary_raster() -> None:
    with pytest.raises(MapFormatError, match="expected 6 bytes"):
        parse_pgm(b"P5 3 2 255\nabc")


def test_missing_image_is_named(tmp_path: Path) -> None:
    yaml_path = tmp_path / "m.yaml"
    yaml_path.write_text("resolution: 0.05\nimage: gone.pgm\n", encoding="utf-8")
    with pytest.raises(MapFormatError, match=r"gone\.pgm") as info:
        read_rosmap(yaml_path)
    assert (info.value.source, info.value.line, info.value.column) == (str(yaml_path), 2, 1)


@pytest.mark.parametrize(
    ("text", "line", "column", "words"),
    [
        ("image: m.pgm\nresolution: 0.05\nthreshold: 3\n", 3, 1, "unknown key 'threshold'; expected one of"),
        ("image: m.pgm\nresolution: -1\n", 2, 1, "resolution as a number > 0"),
        ("image: m.pgm\nresolution: 0.1\nmode: fancy\n", 3, 1, "trinary, scale, raw"),
        ("image: m.pgm\nresolution: 0.1\nnegate: 2\n", 3, 1, "negate 0 or 1"),
        ("image: m.pgm\nresolution: 0.1\nfree_thresh: 0.9\n", 3, 1, "free_thresh <= occupied_thresh"),
        ("image: m.pgm\nresolution: 0.1\norigin: [1]\n", 3, 1, "origin"),
        ("image: m.pgm\nresolution: [0.1\n", 3, 1, "valid YAML"),
        ("image: m.pgm\n", None, None, "'resolution'"),
        ("- a\n- b\n", None, None, "mapping"),
    ],
)
def test_yaml_errors(tmp_path: Path, text: str, line: int | None, column: int | None, words: str) -> None:
    write_p5(tmp_path / "m.pgm", np.full((2, 2), FREE, dtype=np.uint8))
    yaml_path = tmp_path / "m.yaml"
    yaml_path.write_text(text, encoding="utf-8")
    with pytest.raises(MapFormatError) as info:
        read_rosmap(yaml_path)
    assert (info.value.source, info.value.line, info.value.column) == (str(yaml_path), line, column)
    assert words in str(info.value)


def test_raw_mode_and_no_free_tile(tmp_path: Path) -> None:
    write_p5(tmp_path / "raw.pgm", np.array([[0, 0, 100, 0]], dtype=np.uint8))
    yaml_path = tmp_path / "raw.yaml"
    yaml_path.write_text("image: raw.pgm\nresolution: 0.5\nmode: raw\n", encoding="utf-8")
    np.testing.assert_array_equal(read_rosmap(yaml_path).obstacles, [[0, 0, 1, 0]])
    with pytest.raises(MapFormatError, match=r"free 0\.5 m tile"):
        read_rosmap(write_map(tmp_path, np.full((3, 3), OCCUPIED, dtype=np.uint8), name="black"))
    with pytest.raises(ValueError, match="tile_size_m"):
        read_rosmap(yaml_path, tile_size_m=0)


def test_png_images_via_pillow(tmp_path: Path) -> None:
    from PIL import Image

    pixels = sample_pixels()
    Image.fromarray(pixels).save(tmp_path / "floor.png")
    yaml_path = tmp_path / "floor.yaml"
    yaml_path.write_text(YAML.format(image="floor.png", res=0.25, negate=0), encoding="utf-8")
    np.testing.assert_array_equal(read_rosmap(yaml_path).obstacles, expected_obstacles())


def test_pgm__a_raster_longer_than_its_header_is_an_error_naming_both_sizes() -> None:
    # Header 40x20, data 40x40: it used to load as the header-sized top half, silently.
    data = b"P5\n40 20\n255\n" + bytes(40 * 40)
    with pytest.raises(MapFormatError) as info:
        parse_pgm(data, "floor.pgm")
    message = str(info.value)
    assert "differs from its header" in message and "40x20 pixels (800 bytes)" in message
    assert "1600 bytes, 40x40 pixels at the header's width" in message
    # One line end after the raster is what some writers add: still the header's size.
    assert parse_pgm(b"P5\n2 1\n255\n\x00\xff\n").shape == (1, 2)


def test_rosmap__an_exponent_yaml_reads_as_text_is_explained(tmp_path: Path) -> None:
    yaml_path = write_map(tmp_path, sample_pixels())
    yaml_path.write_text(yaml_path.read_text().replace("resolution: 0.25", "resolution: 1e-9"))
    with pytest.raises(MapFormatError) as info:
        read_rosmap(yaml_path)
    assert "expected resolution as a number > 0.0, got '1e-9', which YAML reads as text" in str(info.value)
    assert "write 1.0e-09" in str(info.value)


# ---------------------------------------------------------------- issue 29: hostile ROS maps
def _load(yaml_path: Path):
    from components.env.maps.loader import load_map

    return load_map(yaml_path)


def test_rosmap__a_map_past_the_tile_limit_is_refused_before_allocating(tmp_path: Path) -> None:
    import tracemalloc

    # A 2x2 image at 10000 m a pixel is 40000x40000 tiles: a MemoryError at 5 GB before.
    yaml_path = write_map(tmp_path, np.full((2, 2), FREE, dtype=np.uint8), res=10000)
    tracemalloc.start()
    try:
        with pytest.raises(MapFormatError) as info:
            _load(yaml_path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 2**24  # nothing of the map's size was allocated
    assert (info.value.line, info.value.column) == (2, 1)
    message = str(info.value)
    assert "resolution 10000 m a pixel makes the 2x2-pixel image 40000x40000 tiles of 0.5 m" in message
    assert "(1.6e+09 tiles, about 35.8 GiB to load)" in message and "expected the image's metres a pixel" in message


def test_rosmap__a_quoted_number_gets_the_hint_about_its_quotes(tmp_path: Path) -> None:
    yaml_path = write_map(tmp_path, sample_pixels())
    for quoted in ("'0.25'", '"0.25"'):
        yaml_path.write_text(yaml_path.read_text().replace("resolution: 0.25", f"resolution: {quoted}"))
        with pytest.raises(MapFormatError) as info:
            _load(yaml_path)
        assert "got '0.25', a quoted string (write resolution: 0.25 without the quotes" in str(info.value)
        assert "exponent" not in str(info.value)
        yaml_path.write_text(yaml_path.read_text().replace(f"resolution: {quoted}", "resolution: 0.25"))


def test_rosmap__a_duplicate_key_is_refused_naming_it(tmp_path: Path) -> None:
    # YAML keeps the last value: a second resolution line silently changed the map's scale.
    yaml_path = write_map(tmp_path, sample_pixels())
    yaml_path.write_text(yaml_path.read_text() + "resolution: 0.5\n")
    with pytest.raises(MapFormatError) as info:
        _load(yaml_path)
    assert (info.value.line, info.value.column) == (7, 1)
    assert "duplicate key 'resolution' (first on line 2)" in str(info.value)


def test_rosmap__a_16_bit_png_reads_as_the_same_16_bit_pgm(tmp_path: Path) -> None:
    from PIL import Image

    # 8-bit sample values spread to 16 bits; convert("L") clipped all of them above 255 to white,
    # so unknown and dark pixels became free floor.
    wide = sample_pixels().astype(np.uint16) * 257
    Image.fromarray(wide).save(tmp_path / "wide.png")
    assert Image.open(tmp_path / "wide.png").mode == "I;16"
    h, w = wide.shape
    (tmp_path / "wide.pgm").write_bytes(f"P5\n{w} {h}\n65535\n".encode() + wide.astype(">u2").tobytes())
    for image in ("wide.png", "wide.pgm"):
        (tmp_path / "wide.yaml").write_text(YAML.format(image=image, res=0.25, negate=0), encoding="utf-8")
        np.testing.assert_array_equal(_load(tmp_path / "wide.yaml").obstacles, expected_obstacles())
