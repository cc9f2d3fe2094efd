"""The 3D viewer: the page `simulate --out` and `caveswarm view` write, opened from the file
system in headless Chromium with no network. Screenshots are saved (see conftest)."""

from __future__ import annotations

import base64
import gzip
import json
import re
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from caveswarm.viz.viewer import COLOURS, FaceRecord, display_mesh
from tests.conftest import cached_cave

READY = "window.caveswarmViewer && window.caveswarmViewer.ready"
# A short mission with a planned robot loss and a rock fall, so every marker has something
# to show (the mission lasts about 11 min of mission time).
MISSION = [
    "paper_250m",
    "--set", "cave.length_m=120",
    "--set", "team.n_robots=6",
    "--set", "mission.resolution_mm2_per_px=50",
    "--policy", "bucket_brigade",
    "--set", "mission.policy_params.stops=paper",
    "--set", "faults.losses=[{t_s=300.0, robot=3}]",
    "--set", "faults.rockfalls=[{t_s=420.0, station_m=100.0}]",
]  # fmt: skip
WALL = {"delivered": "#009e73", "imaged": "#e69f00", "not_imaged": "#d0d0d0"}
WALL["other"] = COLOURS["other"]


def caveswarm(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "caveswarm", *args], capture_output=True, text=True, cwd=cwd
    )


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("viewer") / "run"
    res = caveswarm("simulate", *MISSION, "--out", str(out), "--no-animation", "--quiet")
    assert res.returncode == 0, res.stderr
    return out


@pytest.fixture(scope="module")
def mission_page(run, browser):
    browser.events.clear()
    browser.open(run / "mission.html", READY)
    return browser


def _meta_and_arrays(page):
    html = page.read_text()
    meta = json.loads(
        re.search(r'<script id="cs-meta" type="application/json">(.*?)</script>', html, re.S)[1]
    )
    blob = gzip.decompress(base64.b64decode(
        re.search(r'<script id="cs-data"[^>]*>(.*?)</script>', html, re.S)[1].strip()
    ))  # fmt: skip
    arrays = {
        name: np.frombuffer(blob, np.dtype(a["dtype"]).newbyteorder("<"), a["length"], a["offset"])
        for name, a in meta["arrays"].items()
    }
    return html, meta, arrays


def _hex(c: str) -> np.ndarray:
    return np.array([int(c[k : k + 2], 16) for k in (1, 3, 5)], float)


# ---------------------------------------------------------------------------------------------
# The files
# ---------------------------------------------------------------------------------------------
def test_simulate_writes_the_page_and_the_face_record(run):
    assert (run / "mission.html").is_file() and (run / "faces.npz").is_file()
    faces = FaceRecord.load(run / "faces.npz")
    assert faces.exact_times
    delivered = np.isfinite(faces.delivered_t_s)
    assert delivered.any() and (~delivered & faces.target).any()
    # Delivered at the target resolution: imaged first, and at a resolution that meets it.
    assert (faces.imaged_t_s[delivered] <= faces.delivered_t_s[delivered]).all()
    assert (faces.delivered_res_mm2_per_px[delivered] <= faces.res_target_mm2_per_px).all()


def test_the_page_is_self_contained_and_carries_the_mission(run):
    html, meta, arrays = _meta_and_arrays(run / "mission.html")
    # Nothing loaded from elsewhere: no src or href attributes, no stylesheet links.
    assert not re.search(r"<(script|link|img|iframe)[^>]+(src|href)=", html)
    faces = FaceRecord.load(run / "faces.npz")
    assert meta["kind"] == "mission" and meta["display"]["faces"] == faces.target.size
    np.testing.assert_array_equal(arrays["target"].astype(bool), faces.target)
    np.testing.assert_array_equal(arrays["delivered_t"], faces.delivered_t_s.astype(np.float32))
    k = arrays["frame_t"].size
    assert arrays["robot_status"].size == k * meta["n_robots"]
    # The planned loss shows as failed from its time on, and the rock fall is placed.
    status = arrays["robot_status"].reshape(k, -1)
    after = arrays["frame_t"] >= 300.0
    assert (status[after, 3] == 2).all() and (status[~after, 3] != 2).all()
    assert [r["station_m"] for r in meta["rockfalls"]] == [100.0]
    # Routes: every routed robot's next hop is a node it has a link with at that time.
    nxt = arrays["route_next"].reshape(k, -1)
    pairs = arrays["link_pairs"].reshape(-1, 2)
    off = arrays["link_offsets"]
    for j in range(0, k, 17):
        linked = {tuple(sorted(p)) for p in pairs[off[j] : off[j + 1]].tolist()}
        for v in np.flatnonzero(nxt[j] >= 0):
            assert tuple(sorted((int(v), int(nxt[j, v])))) in linked


def test_view_rebuilds_the_same_page_from_the_run_folder(run, tmp_path):
    out = tmp_path / "again.html"
    res = caveswarm("view", str(run), "-o", str(out))
    assert res.returncode == 0, res.stderr
    assert "wrote" in res.stdout
    _, a_meta, a = _meta_and_arrays(run / "mission.html")
    _, b_meta, b = _meta_and_arrays(out)
    assert a_meta["arrays"].keys() == b_meta["arrays"].keys()
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_view_mistakes_are_one_line_and_exit_2(run, tmp_path):
    bad = tmp_path / "not_a_run"
    bad.mkdir()
    for args in (["view", str(tmp_path / "missing")], ["view", str(bad)],
                 ["view", str(run), "--frames", "1"]):  # fmt: skip
        res = caveswarm(*args)
        assert res.returncode == 2, (args, res.stderr)
        assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr
    (bad / "summary.json").write_text((run / "summary.json").read_text())
    (bad / "events.jsonl").write_text((run / "events.jsonl").read_text())
    res = caveswarm("view", str(bad))
    assert res.returncode == 2 and "faces.npz" in res.stderr
    assert not (bad / "mission.html").exists()


def test_display_decimation_keeps_faces_of_the_full_mesh():
    cave = cached_cave("paper", 0, length_m=60.0, roughness_amp_m=0.03)  # every ring kept
    full = display_mesh(cave)
    assert not full.decimated
    limit = len(cave.mesh.faces) // 3
    small = display_mesh(cave, max_faces=limit)
    assert small.decimated and 0.5 * limit < len(small.faces) <= limit
    assert len(np.unique(small.source_face)) == len(small.source_face)
    # Each drawn face stands where its full-mesh face is (within a clustering cell or so).
    drawn = small.vertices[small.faces].mean(axis=1)
    src = cave.mesh.triangles_center[small.source_face]
    assert np.median(np.linalg.norm(drawn - src, axis=1)) < 1.0


# ---------------------------------------------------------------------------------------------
# In the browser
# ---------------------------------------------------------------------------------------------
def test_loads_offline_without_console_errors(mission_page, artifacts):
    b = mission_page
    assert b.evaluate("window.caveswarmViewer.error") is None
    b.screenshot(artifacts / "mission_start.png")
    assert b.console_errors() == []
    assert all(u.startswith(("file:", "data:", "blob:")) for u in b.requests()), b.requests()


def test_canvas_shows_mapped_and_unmapped_walls_where_they_are(mission_page, artifacts):
    b = mission_page
    b.evaluate("window.caveswarmViewer.setMode('cover')")
    for what in ("tracks", "links", "routes", "labels"):
        b.evaluate(f"window.caveswarmViewer.show('{what}', false)")
    b.evaluate("window.caveswarmViewer.setShaded(false)")  # flat: the legend's colours exactly
    agree = {k: [0, 0] for k in WALL}
    frames = b.evaluate("window.caveswarmViewer.state().frames")
    for view in ("skylight", "overview"):
        for k in (frames // 2, frames - 1):
            b.evaluate(f"window.caveswarmViewer.setView('{view}')")
            b.evaluate(f"window.caveswarmViewer.setFrame({k})")
            probes = b.evaluate("window.caveswarmViewer.probe(32, 20)")
            shot = b.screenshot(artifacts / f"walls_{view}_{k}.png")
            px = np.asarray(Image.open(shot).convert("RGB"), float)
            assert px.std() > 10.0  # not blank
            for p in probes:
                if p["cls"] in ("background", "covered"):
                    continue
                got = px[p["y"], p["x"]]
                nearest = min(WALL, key=lambda c: np.abs(got - _hex(WALL[c])).sum())
                agree[p["cls"]][0] += nearest == p["cls"]
                agree[p["cls"]][1] += 1
    # Pixels of both the mapped (delivered) and the unmapped walls, nearly all where the faces
    # under them say (edges and the robots' markers take a few).
    for cls in ("delivered", "not_imaged"):
        hits, n = agree[cls]
        assert n >= 10 and hits >= 0.85 * n, (cls, agree)
    b.evaluate("window.caveswarmViewer.setShaded(true)")
    for what in ("tracks", "links", "routes", "labels"):
        b.evaluate(f"window.caveswarmViewer.show('{what}', true)")
    b.screenshot(artifacts / "mission_lit.png")


def test_moving_the_slider_changes_the_delivered_fraction(mission_page, run, artifacts):
    b = mission_page
    csv = np.loadtxt(run / "coverage_vs_time.csv", delimiter=",", skiprows=1, ndmin=2)

    def slide(k: int) -> tuple[float, str]:
        # As a user does: the range input moves, its input event fires.
        return b.evaluate(
            "(() => { const s = document.getElementById('cs-slider');"
            f" s.value = '{k}'; s.dispatchEvent(new Event('input'));"
            " const v = window.caveswarmViewer.state();"
            " return [v.t, document.getElementById('cs-delivered').textContent]; })()"
        )

    frames = b.evaluate("window.caveswarmViewer.state().frames")
    shown = []
    for k in (0, frames // 3, frames - 1):
        t, text = slide(k)
        want = csv[max(np.searchsorted(csv[:, 0], t, side="right") - 1, 0), 2]
        assert text == f"{100 * want:.1f} %", (k, t, text, want)
        shown.append(text)
        b.screenshot(artifacts / f"slider_{k}.png")
    assert shown[0] == "0.0 %" and shown[-1] != shown[0]


def test_play_advances_the_clock(mission_page):
    b = mission_page
    b.evaluate("window.caveswarmViewer.setFrame(0)")
    b.evaluate("document.getElementById('cs-play').click()")
    b.evaluate("new Promise((r) => setTimeout(r, 800))")
    b.evaluate("document.getElementById('cs-play').click()")  # pause
    frame = b.evaluate("window.caveswarmViewer.state().frame")
    assert frame > 0


def test_cave_page_shows_the_cave_with_its_centreline(tmp_path, browser, artifacts):
    glb = tmp_path / "cave.glb"
    res = caveswarm(
        "generate", "--length", "80", "--n-branches", "1", "--branch-length", "30", "-o", str(glb)
    )
    assert res.returncode == 0, res.stderr
    res = caveswarm("view", str(glb))
    assert res.returncode == 0, res.stderr
    page = tmp_path / "cave.html"
    _, meta, arrays = _meta_and_arrays(page)
    assert meta["kind"] == "cave" and len(meta["passages"]) == 2
    assert all(p["min_clearance_m"] > 0 for p in meta["passages"])
    browser.events.clear()
    browser.open(page, READY)
    assert browser.evaluate("window.caveswarmViewer.error") is None
    assert browser.console_errors() == []
    for view in ("overview", "passage"):
        browser.evaluate(f"window.caveswarmViewer.setView('{view}')")
        px = np.asarray(Image.open(browser.screenshot(artifacts / f"cave_{view}.png")), float)
        assert px.std() > 10.0
    hits = [p for p in browser.evaluate("window.caveswarmViewer.probe(16, 10)")
            if p["cls"] not in ("background", "covered")]  # fmt: skip
    assert hits, "the cave is in view"
