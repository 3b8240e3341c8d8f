"""Formation generators: exact counts, guaranteed spacing or a SpacingError naming the pair
and the largest N that fits; recognisable text and images; transforms; the CLI."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image

from planner import formations as fm
from planner.formations.spacing import SpacingError, farthest_point_order
from planner.io import load_formation
from server.cli import main

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("formation_files")
    img = np.full((60, 80, 3), 255, np.uint8)
    img[10:40, 20:50] = (255, 0, 0)  # a red square on white
    Image.fromarray(img).save(d / "red_square.png")
    two = np.full((40, 100, 3), 255, np.uint8)
    two[5:35, 5:35] = (255, 0, 0)
    two[5:35, 65:95] = (0, 0, 255)
    Image.fromarray(two).save(d / "two_blocks.png")
    trimesh.creation.icosphere(subdivisions=3, radius=1.0).export(d / "ball.obj")
    trimesh.creation.box(extents=(2, 2, 2)).export(d / "cube.stl")
    (d / "points.csv").write_text("x,y,z,r,g,b\n0,0,10,255,0,0\n3,0,10,0,255,0\n0,3,10,0,0,255\n"
                                  "3,3,10,9,9,9\n")
    (d / "close.csv").write_text("0,0,10\n0.5,0,10\n5,0,10\n")
    return {p.stem: p for p in d.iterdir()}


def analytic(kind):
    return {
        "grid": lambda n, s: fm.grid(n, s),
        "grid3d": lambda n, s: fm.grid3d(n, s),
        "line": lambda n, s: fm.line(n, s),
        "ring": lambda n, s: fm.ring(n, s),
        "polygon": lambda n, s: fm.polygon(n, s, sides=6),
        "star": lambda n, s: fm.star(n, s),
        "heart": lambda n, s: fm.heart(n, s),
        "sphere": lambda n, s: fm.sphere(n, s),
        "helix": lambda n, s: fm.helix(n, s),
        "text": lambda n, s: fm.text("Hi!", n, s),
        "text_outline": lambda n, s: fm.text("OK", n, s, fill="outline"),
    }[kind]


@pytest.mark.parametrize("kind", ["grid", "grid3d", "line", "ring", "polygon", "star", "heart",
                                  "sphere", "helix", "text", "text_outline"])
@pytest.mark.parametrize("n", [1, 2, 7, 150])
def test_every_generator_gives_exactly_n_points_at_the_spacing(kind, n):
    f = analytic(kind)(n, 1.7)
    assert len(f) == n and f.points.shape == (n, 3) and f.colors.shape == (n, 3)
    f.check_spacing(1.7)
    if n >= 2:  # the automatic size is tight: not wildly larger than needed
        assert f.min_spacing()[0] < 1.7 * 3


def test_file_generators_give_n_points_at_the_spacing(files):
    for f in (fm.image(files["red_square"], 60, 1.0), fm.mesh(files["ball"], 80, 1.0),
              fm.mesh(files["cube"], 50, 2.0), fm.from_csv(files["points"], 2.0, 3)):
        assert len(f) in (60, 80, 50, 3)
        f.check_spacing(1.0)


@pytest.mark.parametrize("make", [
    lambda n: fm.ring(n, 2.0, radius_m=5.0),
    lambda n: fm.polygon(n, 2.0, sides=4, radius_m=6.0),
    lambda n: fm.star(n, 2.0, radius_m=8.0),
    lambda n: fm.heart(n, 2.0, height_m=20.0),
    lambda n: fm.sphere(n, 2.0, radius_m=4.0),
    lambda n: fm.text("T", n, 2.0, height_m=12.0),
])
def test_too_many_drones_raise_naming_the_pair_and_the_largest_n_that_fits(make):
    with pytest.raises(SpacingError) as info:
        make(400)
    err = info.value
    assert isinstance(err, ValueError)
    i, j = err.pair
    assert f"points {i} and {j}" in str(err) and f"at most {err.largest_n} drones" in str(err)
    assert err.distance_m < 2.0
    assert 1 <= err.largest_n < 400
    make(err.largest_n).check_spacing(2.0)  # the promised number does fit


def test_grid_pitch_below_spacing_allows_one_drone_only():
    with pytest.raises(SpacingError, match="at most 1 drones"):
        fm.grid(4, 2.0, pitch_m=1.0)


def test_bad_arguments_are_value_errors():
    for call in (lambda: fm.ring(0, 1.0), lambda: fm.ring(3, -1.0), lambda: fm.text("  ", 5, 1),
                 lambda: fm.polygon(5, 1.0, sides=2), lambda: fm.ring(3, 1.0, color=(300, 0, 0))):
        with pytest.raises(ValueError):
            call()


def _raster(uv: np.ndarray, cols: int, rows: int) -> np.ndarray:
    """Occupancy grid (rows, cols) of planar points, row 0 at the top."""
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    c = np.clip(((uv[:, 0] - lo[0]) / (hi[0] - lo[0]) * cols).astype(int), 0, cols - 1)
    r = np.clip(((hi[1] - uv[:, 1]) / (hi[1] - lo[1]) * rows).astype(int), 0, rows - 1)
    grid = np.zeros((rows, cols), bool)
    grid[r, c] = True
    return grid


def test_text_T_fills_the_bar_and_leaves_the_corners_under_it_empty():
    f = fm.text("T", 120, 1.0)
    uv = f.points[:, [0, 2]]  # vertical canvas: u = x, v = z
    grid = _raster(uv, 5, 5)
    assert grid[0].all()  # the top bar spans the whole width
    assert not grid[1:, 0].any() and not grid[1:, -1].any()  # nothing under the bar's ends
    assert grid[1:, 2].all()  # the stem runs down the middle
    assert np.allclose(f.points[:, 1], 0.0)  # on the vertical canvas


def test_text_reads_left_to_right_on_the_canvas_and_lies_flat_when_asked():
    f = fm.text("L", 60, 1.0)
    grid = _raster(f.points[:, [0, 2]], 4, 4)
    assert grid[:, 0].all() and grid[-1].all() and not grid[0, -1]  # an L, not a mirrored one
    flat = fm.text("L", 60, 1.0, plane="horizontal", center_m=(5, 5, 20))
    assert np.allclose(flat.points[:, 2], 20.0)


def test_hello_with_200_drones_is_fast():
    start = time.perf_counter()
    f = fm.text("HELLO", 200, 2.0)
    assert time.perf_counter() - start < 1.0
    f.check_spacing(2.0)


def test_image_of_a_red_square_gives_red_points_inside_the_square_only(files):
    f = fm.image(files["red_square"], 50, 1.0, width_m=15.0, plane="horizontal")
    assert np.all(f.colors == (255, 0, 0))
    lo, hi = f.points.min(axis=0), f.points.max(axis=0)
    # the square is 30x30 px: its drones span (almost) a square 15 m wide, nothing beyond
    assert np.ptp(f.points[:, 0]) <= 15.0 and np.ptp(f.points[:, 1]) <= 15.0
    assert np.ptp(f.points[:, 0]) > 12.0 and np.ptp(f.points[:, 1]) > 12.0
    assert hi[0] - lo[0] == pytest.approx(hi[1] - lo[1], rel=0.1)


def test_image_colours_follow_the_picture(files):
    f = fm.image(files["two_blocks"], 60, 1.0, plane="horizontal")
    left = f.points[:, 0] < np.median(f.points[:, 0])
    assert np.all(f.colors[f.points[:, 0] < f.points[:, 0].min() + 3] == (255, 0, 0))
    assert np.all(f.colors[f.points[:, 0] > f.points[:, 0].max() - 3] == (0, 0, 255))
    assert left.sum() == pytest.approx(30, abs=6)
    mono = fm.image(files["two_blocks"], 20, 1.0, use_image_colors=False, color=(1, 2, 3))
    assert np.all(mono.colors == (1, 2, 3))


def test_image_errors_are_clear(files, tmp_path):
    (tmp_path / "not.png").write_text("hello")
    with pytest.raises(ValueError, match="cannot read image"):
        fm.image(tmp_path / "not.png", 5, 1.0)
    Image.new("RGB", (20, 20), "white").save(tmp_path / "blank.png")
    with pytest.raises(ValueError, match="no ink"):
        fm.image(tmp_path / "blank.png", 5, 1.0)


def test_mesh_points_lie_on_the_surface(files):
    f = fm.mesh(files["ball"], 100, 1.5, size_m=20.0, center_m=(0, 0, 50))
    r = np.linalg.norm(f.points - (0, 0, 50), axis=1)
    assert np.all(np.abs(r - 10.0) < 0.2)  # on the (icosphere) surface, radius 10 m
    f.check_spacing(1.5)
    with pytest.raises(ValueError, match="cannot read mesh|no surface"):
        fm.mesh(files["points"], 5, 1.0)


def test_csv_points_keep_their_colours_and_check_spacing(files):
    f = fm.from_csv(files["points"], 2.0)
    assert len(f) == 4 and f.colors[1].tolist() == [0, 255, 0]
    sub = fm.from_csv(files["points"], 2.0, 2)
    assert len(sub) == 2
    with pytest.raises(SpacingError, match="points 0 and 1 are 0.500 m apart.*at most 2"):
        fm.from_csv(files["close"], 1.0)
    with pytest.raises(ValueError, match="fewer than the 9"):
        fm.from_csv(files["points"], 1.0, 9)


def test_farthest_point_gaps_never_grow():
    pts = np.random.default_rng(3).uniform(0, 10, (500, 2))
    idx, gap = farthest_point_order(pts, 100)
    assert len(set(idx.tolist())) == 100
    assert np.all(np.diff(gap[1:]) <= 1e-12)


def test_transforms_return_new_formations():
    f = fm.star(40, 1.0, center_m=(0, 0, 30))
    d0 = f.min_spacing()[0]
    r = fm.rotate(f, 37.0, axis=(1, 1, 0))
    assert r.min_spacing()[0] == pytest.approx(d0) and f.points is not r.points
    assert np.allclose(r.points.mean(0), f.points.mean(0))
    t = fm.translate(f, (1, 2, 3))
    assert np.allclose(t.points - f.points, (1, 2, 3))
    s = fm.scale(f, 2.0)
    assert s.min_spacing()[0] == pytest.approx(2 * d0)
    box = fm.fit_in_box(f, (10, 10, 10), center_m=(0, 0, 50))
    assert np.ptp(box.points, axis=0).max() == pytest.approx(10.0)
    assert np.allclose((box.points.min(0) + box.points.max(0)) / 2, (0, 0, 50))
    flat = fm.ring(12, 1.0, plane="horizontal")
    up = fm.place_on_plane(flat, "vertical", center_m=(0, 0, 40))
    assert np.allclose(up.points[:, 1], 0.0) and np.ptp(up.points[:, 2]) > 0
    assert np.allclose(np.sort(up.points[:, 2] - 40), np.sort(flat.points[:, 1]))


def test_gradient_and_solid_colours():
    f = fm.line(11, 1.0, plane="vertical")
    g = fm.gradient(f, "x", (0, 0, 0), (200, 100, 0))
    west, east = np.argmin(f.points[:, 0]), np.argmax(f.points[:, 0])
    assert g.colors[west].tolist() == [0, 0, 0] and g.colors[east].tolist() == [200, 100, 0]
    assert np.all(np.diff(g.colors[np.argsort(f.points[:, 0]), 0].astype(int)) >= 0)
    assert np.all(fm.solid(f, (5, 6, 7)).colors == (5, 6, 7))


# ------------------------------------------------------------------------ the CLI
def test_cli_text_formation(tmp_path, capsys):
    out = tmp_path / "hello.json"
    assert main(["formation", "text", "HELLO", "--drones", "120", "--spacing", "2",
                 "--out", str(out), "--color", "255,0,0"]) == 0
    f = load_formation(out)
    assert len(f) == 120 and np.all(f.colors == (255, 0, 0))
    f.check_spacing(2.0)
    assert f.points[:, 2].min() > 0  # centred 30 m up by default
    assert "120 drones" in capsys.readouterr().out


def test_cli_shapes_images_meshes_csv(tmp_path, files):
    runs = {
        "ring.json": ["ring", "--drones", "30", "--size", "20", "--gradient", "z:0,0,255:255,0,0"],
        "grid.json": ["grid", "--drones", "25", "--center", "0,0,0"],
        "img.json": ["image", str(files["two_blocks"]), "--drones", "40", "--spacing", "1.5"],
        "mesh.json": ["mesh", str(files["cube"]), "--drones", "30", "--center", "0,0,40"],
        "pts.json": ["csv", str(files["points"]), "--spacing", "2"],
        "helix.json": ["helix", "--drones", "40", "--turns", "2"],
    }
    for name, argv in runs.items():
        assert main(["formation", *argv, "--out", str(tmp_path / name)]) == 0, name
    ring = load_formation(tmp_path / "ring.json")
    top, bottom = np.argmax(ring.points[:, 2]), np.argmin(ring.points[:, 2])
    assert ring.colors[top].tolist() == [255, 0, 0] and ring.colors[bottom].tolist() == [0, 0, 255]
    assert np.allclose(load_formation(tmp_path / "grid.json").points[:, 2], 0.0)
    assert len(load_formation(tmp_path / "pts.json")) == 4


def test_cli_errors_are_one_line_and_write_nothing(tmp_path, capsys):
    out = tmp_path / "x.json"
    cases = [["ring", "--drones", "50", "--size", "3"],
             ["text", "--drones", "5"],
             ["image", str(tmp_path / "missing.png"), "--drones", "5"],
             ["ring", "--drones", "40", "--center", "0,0,0"]]  # half of it below ground
    for argv in cases:
        assert main(["formation", *argv, "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("showlab formation: ") and "\n" not in err and "Traceback" not in err
        assert not out.exists() and not list(tmp_path.glob("*.partial"))
    main(["formation", "ring", "--drones", "50", "--size", "3", "--out", str(out)])
    assert "at most 9 drones" in capsys.readouterr().err


def test_cli_formation_as_a_subprocess(tmp_path):
    out = tmp_path / "star.json"
    done = subprocess.run([sys.executable, "-m", "server.cli", "formation", "star", "--drones",
                           "40", "--spacing", "2", "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    doc = json.loads(out.read_text())
    assert doc["format"] == "showlab-formation" and len(doc["points"]) == 40
