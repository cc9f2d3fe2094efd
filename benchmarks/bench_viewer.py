"""The 3D viewer's page: file size and load time in headless Chromium, three.js against plotly.

    python benchmarks/bench_viewer.py [--lengths 1000 5000] [--run RUN_DIR ...] [--repeats 3]

For each cave length: the paper cave, drawn with per-face colours as
  * three.js (the viewer's cave page: mesh, per-face colour, centrelines), and
  * plotly's offline HTML (`plotly.graph_objects.Mesh3d` with a per-face intensity, the
    whole plotly.js inlined), the alternative the viewer was chosen against.
Load time: from navigation to the first frame drawn (three.js: the viewer's own `ready`, after
`gl.finish()`; plotly: `Plotly.newPlot`'s promise), median of `--repeats` fresh page loads in
one headless Chromium (SwiftShader, no GPU). The anchor, measured in the same run: a page with
only the three.js bundle inlined and one triangle drawn. With `--run`, also the mission page
`caveswarm view` writes for each run folder (the budget: the 1 km paper mission under 25 MB,
interactive within 5 s), and how long moving the slider to another time takes there.

Until the mesh-resolution fix, manifold3d 4 merges the plain paper tube's coplanar faces
(about 500 faces); `--rough` (default 0.03 m) adds wall roughness so the mesh keeps every ring.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from caveswarm.viz.headless import Browser, find_chromium  # noqa: E402

READY_THREE = "window.caveswarmViewer && window.caveswarmViewer.ready"


def _anchor_page(path: Path) -> Path:
    from caveswarm.viz import viewer

    three = (Path(viewer.__file__).parent / "vendor" / "three.min.js").read_text()
    path.write_text(
        "<!DOCTYPE html><html><body style='margin:0'><script>" + three + "</script><script>"
        "const r = new THREE.WebGLRenderer(); r.setSize(1280, 800);"
        "document.body.appendChild(r.domElement); const s = new THREE.Scene();"
        "const g = new THREE.BufferGeometry(); g.setAttribute('position',"
        " new THREE.BufferAttribute(new Float32Array([0,0,0, 1,0,0, 0,1,0]), 3));"
        "s.add(new THREE.Mesh(g, new THREE.MeshBasicMaterial()));"
        "const c = new THREE.PerspectiveCamera(); c.position.z = 3; r.render(s, c);"
        "r.getContext().finish(); window.caveswarmViewer = { ready: true };</script></body></html>"
    )
    return path


def _plotly_page(cave, path: Path) -> Path | None:
    try:
        import plotly.graph_objects as go
    except ImportError:
        return None
    import numpy as np

    v = np.asarray(cave.mesh.vertices, np.float32)
    f = np.asarray(cave.mesh.faces, np.int32)
    intensity = np.asarray(cave.mesh.triangles_center[:, 0], np.float32)  # any per-face value
    fig = go.Figure(
        go.Mesh3d(
            x=v[:, 0], y=v[:, 1], z=v[:, 2], i=f[:, 0], j=f[:, 1], k=f[:, 2],
            intensity=intensity, intensitymode="cell", colorscale="Viridis", flatshading=True,
        )
    )  # fmt: skip
    fig.update_layout(width=1280, height=800, scene={"aspectmode": "data"})
    fig.write_html(
        path,
        include_plotlyjs=True,
        full_html=True,
        post_script="window.caveswarmViewer = { ready: true };",
    )
    return path


def _load_times(browser: Browser, page: Path, repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        browser.open(page.with_name("blank.html"), "true")
        out.append(browser.open(page, READY_THREE, timeout_s=300.0))
        err = browser.evaluate("window.caveswarmViewer && window.caveswarmViewer.error")
        if err:
            raise RuntimeError(f"{page.name}: {err}")
    return out


def _slider_s(browser: Browser, page: Path) -> float:
    """Seconds to show another time of the mission and draw it (median of 5 moves)."""
    browser.open(page, READY_THREE, timeout_s=300.0)
    n = browser.evaluate("window.caveswarmViewer.state().frames")
    times = []
    for k in (0, n // 4, n // 2, 3 * n // 4, n - 1):
        t0 = time.perf_counter()
        browser.evaluate(f"window.caveswarmViewer.setFrame({k}).frame")
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lengths", type=float, nargs="*", default=[1000.0, 5000.0])
    ap.add_argument("--run", type=Path, nargs="*", default=[], help="simulate --out folders")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--rough", type=float, default=0.03, help="wall roughness (m), see doc")
    ap.add_argument("--no-plotly", action="store_true")
    args = ap.parse_args()
    if find_chromium() is None:
        sys.exit("no Chromium: apt-get install chromium")

    from caveswarm.cave import generate, preset
    from caveswarm.viz.viewer import cave_page, display_mesh

    tmp = Path(tempfile.mkdtemp(prefix="bench_viewer."))
    (tmp / "blank.html").write_text("<!DOCTYPE html><title>blank</title>")
    rows = []
    with Browser() as browser:
        page = _anchor_page(tmp / "anchor.html")
        anchor = statistics.median(_load_times(browser, page, args.repeats))
        rows.append(("anchor: three.js alone, one triangle", "", page.stat().st_size / 1e6, anchor))
        for length in args.lengths:
            spec = preset("paper", length_m=length, roughness_amp_m=args.rough)
            cave = generate(spec, 0)
            n = len(cave.mesh.faces)
            dm = display_mesh(cave)
            pages = [("three.js", cave_page(cave, tmp / f"three_{length:.0f}.html"))]
            if not args.no_plotly:
                p = _plotly_page(cave, tmp / f"plotly_{length:.0f}.html")
                if p is not None:
                    pages.append(("plotly", p))
            for lib, page in pages:
                size = page.stat().st_size / 1e6
                t = statistics.median(_load_times(browser, page, args.repeats))
                drawn = f"{dm.faces.shape[0]:,} drawn" if lib == "three.js" else f"{n:,} drawn"
                rows.append((f"{lib}, cave {length:,.0f} m, {n:,} faces ({drawn})", "", size, t))
        for run in args.run:
            page = run / "mission.html"
            if not page.is_file():
                print(f"skip {run}: no mission.html", file=sys.stderr)
                continue
            size = page.stat().st_size / 1e6
            t = statistics.median(_load_times(browser, page, args.repeats))
            slide = _slider_s(browser, page)
            rows.append((f"mission page {run.name}", f"slider move {slide:.2f} s", size, t))
    load = os.getloadavg()[0]
    print(f"load average during the run: {load:.1f} on {os.cpu_count()} cores")
    print("| page | size (MB) | load to first frame (s, median) | note |")
    print("|---|---|---|---|")
    for what, note, size, t in rows:
        print(f"| {what} | {size:.2f} | {t:.2f} | {note} |")


if __name__ == "__main__":
    main()
