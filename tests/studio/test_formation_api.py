"""The studio's formation API against a real server: every generator previews, bad parameters
answer 422 naming the field, a formation that cannot keep its spacing shows the drones at
fault, uploads are checked (type, size, readable) and a refused one stores nothing, and a
saved formation is renamed, exported (JSON, CSV) and deleted — by its owner only."""

from __future__ import annotations

import json

import numpy as np
import pytest

from planner.formation_files import formation_from_json_dict
from planner.formations.points_csv import read_points
from server.shows.generators import KINDS
from tests.studio import files

UPLOADS = {"image": ("logo.png", files.logo_png), "mesh": ("box.stl", files.box_stl),
           "csv": ("points.csv", files.points_csv)}
EXTRA = {"text": {"text": "HI"}, "polygon": {"sides": 6}, "star": {"arms": 5},
         "helix": {"turns": 2}, "grid3d": {"columns": 3}}


def upload(client, kind: str, name: str, data: bytes):
    return client.post("/formations/uploads", data={"kind": kind},
                       files={"file": (name, data, "application/octet-stream")})


def stored_files(world) -> list[str]:
    root = world[0].data_dir / "uploads"
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file()) \
        if root.exists() else []


def field_of(answer) -> str:
    assert answer.status_code == 422, answer.text
    error = answer.json()["error"]
    assert error["code"] == "invalid_request"
    return error["detail"][0]["loc"][-1]


@pytest.mark.parametrize("kind", KINDS)
def test_every_generator_previews(alice, kind: str) -> None:
    params = {"kind": kind, "drones": 12, "spacing_m": 2.0, **EXTRA.get(kind, {})}
    if kind in UPLOADS:
        name, make = UPLOADS[kind]
        made = upload(alice, kind, name, make())
        assert made.status_code == 201, made.text
        params["upload"] = made.json()["id"]
    answer = alice.post("/formations/preview", json=params)
    assert answer.status_code == 200, answer.text
    got = answer.json()
    assert got["ok"] and got["problems"] == [] and got["message"] is None
    points = np.array(got["points"])
    assert points.shape == (12, 3) and len(got["colors"]) == 12
    assert got["min_spacing_m"] >= 2.0 - 1e-9
    assert points[:, 2].min() >= 0


@pytest.mark.parametrize(("params", "field"), [
    ({"kind": "star", "drones": 10, "arms": 2}, "arms"),
    ({"kind": "ring", "drones": 0}, "drones"),
    ({"kind": "ring", "drones": 10, "spacing_m": -1}, "spacing_m"),
    ({"kind": "ring", "drones": 10, "colour": [1, 2, 3]}, "colour"),
    ({"kind": "ring", "drones": 10, "coloring": {"mode": "gradient", "axis": "w"}}, "axis"),
    ({"kind": "text", "drones": 10, "text": "   "}, "text"),
    ({"kind": "helix", "drones": 10, "height_m": 5}, "height_m"),
    ({"kind": "ring", "drones": 10, "coloring": {"mode": "source"}}, "coloring"),
    ({"kind": "pentagram", "drones": 10}, "body"),
    ({"kind": "sphere", "drones": 50, "center_m": [0, 0, 2]}, "center_m"),
    ({"kind": "image", "drones": 10, "upload": "0" * 64 + ".png"}, "upload"),
])
def test_bad_parameters_name_the_field(alice, params: dict, field: str) -> None:
    answer = alice.post("/formations/preview", json=params)
    got = field_of(answer)
    assert got == field or field in json.dumps(answer.json()["error"]["detail"][0]["loc"])


def test_below_ground_says_how_to_fix_it(alice) -> None:
    answer = alice.post("/formations/preview",
                        json={"kind": "sphere", "drones": 50, "center_m": [0, 0, 2]})
    assert "below ground; raise center_m" in answer.json()["error"]["message"]


def test_spacing_problems_name_the_drones_at_fault(alice) -> None:
    """60 drones on a ring of radius 5 m cannot keep 2 m: the ring is still shown, each drone
    too close to its neighbour is listed with it, and the generator says how many fit."""
    answer = alice.post("/formations/preview",
                        json={"kind": "ring", "drones": 60, "size_m": 5.0, "spacing_m": 2.0})
    assert answer.status_code == 200, answer.text
    got = answer.json()
    assert not got["ok"] and len(got["points"]) == 60
    assert "closer than the minimum spacing 2.000 m" in got["message"]
    assert got["largest_n"] == 15
    radius = np.linalg.norm(np.array(got["points"])[:, [0, 2]] - [0, 30], axis=1)
    assert np.allclose(radius, 5.0)                      # the ring asked for, not another
    assert {p["drone"] for p in got["problems"]} == set(range(60))
    assert all(p["distance_m"] < 2.0 and p["nearest"] != p["drone"] for p in got["problems"])


def test_a_partly_crowded_layout_blames_only_the_close_drones(alice) -> None:
    """A CSV with one pair 0.5 m apart among points 3 m apart: just those two are at fault."""
    rows = b"x,y,z\n0,0,20\n0.5,0,20\n3,0,20\n6,0,20\n9,0,20\n"
    made = upload(alice, "csv", "close.csv", rows).json()
    got = alice.post("/formations/preview", json={"kind": "csv", "upload": made["id"],
                                                  "spacing_m": 2.0}).json()
    assert not got["ok"]
    assert sorted((p["drone"], p["nearest"]) for p in got["problems"]) == [(0, 1), (1, 0)]


def test_image_colours_come_from_the_picture(alice) -> None:
    made = upload(alice, "image", "logo.png", files.logo_png()).json()
    got = alice.post("/formations/preview", json={"kind": "image", "upload": made["id"],
                                                  "drones": 40}).json()
    colours = {tuple(c) for c in got["colors"]}
    assert colours <= {(220, 30, 30), (30, 60, 220)} and len(colours) == 2
    solid = alice.post("/formations/preview", json={
        "kind": "image", "upload": made["id"], "drones": 40,
        "coloring": {"mode": "solid", "color": [0, 255, 0]}}).json()
    assert {tuple(c) for c in solid["colors"]} == {(0, 255, 0)}


def test_gradient_runs_along_the_axis(alice) -> None:
    got = alice.post("/formations/preview", json={
        "kind": "line", "drones": 5, "plane": "vertical",
        "coloring": {"mode": "gradient", "axis": "x", "start": [0, 0, 0],
                     "end": [200, 100, 0]}}).json()
    order = np.argsort(np.array(got["points"])[:, 0])
    assert [got["colors"][i] for i in order] == [[0, 0, 0], [50, 25, 0], [100, 50, 0],
                                                 [150, 75, 0], [200, 100, 0]]


@pytest.mark.parametrize(("kind", "name", "data", "status", "says"), [
    ("image", "logo.exe", files.logo_png(), 422, "is not a image file"),
    ("image", "broken.png", b"\x89PNG not really", 422, "cannot be used"),
    ("image", "huge.png", b"x" * (2 * 1024 * 1024 + 1), 413, "at most 2 MiB"),
    ("mesh", "broken.obj", b"v 0 0 0\nv 1 0 0\n", 422, "cannot be used"),
    ("csv", "bad.csv", b"x,y,z\n1,2\n", 422, "3 (x,y,z) or 6"),
    ("csv", "empty.csv", b"", 422, "is empty"),
])
def test_a_refused_upload_stores_nothing(world, alice, kind, name, data, status, says) -> None:
    before = stored_files(world)
    answer = upload(alice, kind, name, data)
    assert answer.status_code == status, answer.text
    assert says in answer.json()["error"]["message"]
    assert stored_files(world) == before


def test_an_image_without_ink_is_named(alice) -> None:
    made = upload(alice, "image", "blank.png", files.blank_png()).json()
    answer = alice.post("/formations/preview",
                        json={"kind": "image", "upload": made["id"], "drones": 5})
    assert field_of(answer) == "upload" and "no ink found" in answer.json()["error"]["message"]
    assert str(made["id"]) not in answer.json()["error"]["message"]  # the file name, not a path


def test_save_rename_export_delete(alice) -> None:
    shown = alice.post("/formations/preview", json={
        "kind": "heart", "drones": 16, "coloring": {"mode": "solid", "color": [255, 0, 80]}}
    ).json()
    made = alice.post("/formations", json={"name": "my heart", "points": shown["points"],
                                           "colors": shown["colors"]})
    assert made.status_code == 201, made.text
    fid = made.json()["id"]
    renamed = alice.patch(f"/formations/{fid}", json={"name": "valentine"})
    assert renamed.status_code == 200 and renamed.json()["name"] == "valentine"
    assert alice.patch(f"/formations/{fid}", json={"name": "  "}).status_code == 422
    exported = alice.get(f"/formations/{fid}/export.json")
    assert exported.status_code == 200
    assert 'filename="valentine.json"' in exported.headers["content-disposition"]
    back = formation_from_json_dict(exported.json())
    assert back.name == "valentine" and np.allclose(back.points, shown["points"])
    table = alice.get(f"/formations/{fid}/export.csv")
    assert table.status_code == 200 and table.headers["content-type"].startswith("text/csv")
    assert table.text.splitlines()[0] == "x,y,z,r,g,b"
    rows = [line.split(",") for line in table.text.splitlines()[1:]]
    assert np.allclose(np.array(rows, dtype=float)[:, :3], shown["points"], atol=1e-4)
    assert np.array(rows, dtype=float)[:, 3:].tolist() == [[255, 0, 80]] * 16
    assert alice.delete(f"/formations/{fid}").status_code == 204
    assert alice.get(f"/formations/{fid}/export.csv").status_code == 404


def test_exported_csv_reads_back_as_a_formation(alice, tmp_path) -> None:
    shown = alice.post("/formations/preview", json={"kind": "star", "drones": 20}).json()
    fid = alice.post("/formations", json={"name": "s", "points": shown["points"],
                                          "colors": shown["colors"]}).json()["id"]
    (tmp_path / "s.csv").write_text(alice.get(f"/formations/{fid}/export.csv").text)
    points, colors = read_points(tmp_path / "s.csv")
    assert np.allclose(points, shown["points"], atol=1e-4) and colors is not None


def test_another_students_formation_and_upload_do_not_exist_for_me(alice, bob) -> None:
    shown = alice.post("/formations/preview", json={"kind": "ring", "drones": 8}).json()
    fid = alice.post("/formations", json={"name": "mine", "points": shown["points"],
                                          "colors": shown["colors"]}).json()["id"]
    for answer in (bob.get(f"/formations/{fid}"), bob.patch(f"/formations/{fid}",
                                                            json={"name": "stolen"}),
                   bob.get(f"/formations/{fid}/export.json"),
                   bob.get(f"/formations/{fid}/export.csv"), bob.delete(f"/formations/{fid}")):
        assert answer.status_code == 404, answer.text
        assert answer.json()["error"]["message"] == f"no formation {fid}"
    assert alice.get(f"/formations/{fid}").json()["name"] == "mine"
    logo = upload(alice, "image", "logo.png", files.logo_png()).json()["id"]
    answer = bob.post("/formations/preview", json={"kind": "image", "upload": logo, "drones": 5})
    assert field_of(answer) == "upload"
