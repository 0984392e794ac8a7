"""The 3D replay (amfmu.replay, tools/replay): the page is written from a run's time series and
holds everything it needs, stays under 10 MB for a 100 s run, and, opened from its file in
headless Chromium, shows the run's end-effector where the time series has it, plays, and draws
the helicopter and the push on it.

The run is the `disturbances` scenario for 6 s through the harness (the push on the helicopter
is 4-5 s), or the run directory that AMFMU_REPLAY_RUN_DIR names. The browser is Debian's
chromium (amfmu.browser: the DevTools protocol over a pipe, no driver)."""
import io
import json
import math
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from amfmu import browser, cosim, interface, replay, results, scenario
from conftest import build_fmu

T_RUN = 6.0  # s
T_SEEK = 4.5  # s, during the push on the helicopter


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    env = os.environ.get("AMFMU_REPLAY_RUN_DIR")
    if env:
        return Path(env)
    missing = [c for c in replay.REQUIRED if c not in cosim.COLUMNS]
    if missing:
        pytest.skip(f"the harness's time series has no {replay._ranges(missing)} yet (cosim.COLUMNS): "
                    "nothing to replay; set AMFMU_REPLAY_RUN_DIR to a run directory that has them")
    for model in interface.COMPONENTS.values():
        build_fmu(model)
    out = tmp_path_factory.mktemp("runs")
    results.run_one(scenario.load("disturbances"), out, cosim.FMU_DIR, make_plots=False, t_end=T_RUN)
    return out / "disturbances"


@pytest.fixture(scope="module")
def series(run_dir):
    columns, data = replay.read_timeseries(run_dir / "timeseries.csv")
    return {c: i for i, c in enumerate(columns)}, data


def _header_only_csv(path: Path, columns):
    path.mkdir(parents=True, exist_ok=True)
    rows = np.zeros((2, len(columns)))
    rows[1, 0] = 0.001
    np.savetxt(path / "timeseries.csv", rows, delimiter=",", header=",".join(columns), comments="", fmt="%.12g")


def test_a_time_series_without_the_base_pose_is_a_clear_error(tmp_path, capsys):
    old = [c for c in replay.REQUIRED if not c.startswith(("base_p", "base_R"))]
    _header_only_csv(tmp_path / "old", old)
    with pytest.raises(replay.ReplayError, match=r"no column\(s\) base_p\[1\.\.3\], base_R\[1\.\.9\]"):
        replay.write(tmp_path / "old")
    assert replay.main([str(tmp_path / "old")]) == 2
    assert "base_p[1..3], base_R[1..9]" in capsys.readouterr().err
    assert not (tmp_path / "old" / "replay.html").exists()
    with pytest.raises(replay.ReplayError, match="no such file"):
        replay.write(tmp_path / "nowhere")


def test_the_bundle_is_the_pinned_three_js_with_its_licence():
    js = replay.JS_DIR
    lock = json.loads((js / "package-lock.json").read_text())["packages"]
    pkg = json.loads((js / "package.json").read_text())["devDependencies"]
    for name in ("three", "esbuild"):
        assert re.fullmatch(r"\d+\.\d+\.\d+", pkg[name]), f"{name} is not pinned to one version: {pkg[name]}"
        assert lock[f"node_modules/{name}"]["version"] == pkg[name]
    head = replay.BUNDLE.read_text(encoding="utf-8")[:2000]
    assert f"three.js {pkg['three']}" in head and f"esbuild {pkg['esbuild']}" in head
    assert "Permission is hereby granted, free of charge" in head  # MIT: the notice travels with the copy


def test_the_committed_bundle_is_what_the_build_makes(tmp_path):
    """Runs only where `npm ci` was run in tools/replay (node_modules): the build of the pinned
    versions gives the committed file byte for byte."""
    js = replay.JS_DIR
    if not (js / "node_modules" / "esbuild").is_dir() or shutil.which("node") is None:
        pytest.skip("tools/replay/node_modules is not installed (cd tools/replay && npm ci)")
    out = tmp_path / "three-bundle.min.js"
    subprocess.run(["node", "build.mjs", "--out", str(out)], cwd=js, check=True, capture_output=True)
    assert out.read_bytes() == replay.BUNDLE.read_bytes(), "vendor/three-bundle.min.js is stale: npm run build"


def test_the_page_holds_all_it_needs(run_dir, series, tmp_path):
    col, data = series
    page = replay.write(run_dir, tmp_path / "replay.html")
    html = page.read_text(encoding="utf-8")
    # nothing loaded from elsewhere: no script or stylesheet by address, no fetch
    assert not re.search(r"<script[^>]*\bsrc=", html)
    assert not re.search(r"""<link(?![^>]*href="data:)[^>]*>""", html)
    assert "fetch(" not in replay.VIEWER.read_text()
    d = json.loads(re.search(r'<script type="application/json" id="replay-data">(.*?)</script>', html, re.S).group(1))
    assert d["format"] == replay.FORMAT
    # poses at 100 frames/s of simulated time, |ee_err| at every sample
    duration = data[-1, col["t"]] - data[0, col["t"]]
    assert d["frames"]["n"] == pytest.approx(duration * replay.FPS + 1, abs=1)
    assert len(replay.base64.b64decode(d["plot"]["err"])) == 4 * len(data)
    assert [b["name"] for b in d["bodies"]][:2] == ["helicopter", "lwr_link_0"] and "ee" in [b["name"] for b in d["bodies"]]


def test_a_100_s_run_stays_under_10_MB(run_dir, series, tmp_path):
    """The run tiled to 100 s at its step (1 ms): 100,001 samples, 10,001 frames."""
    col, data = series
    t = data[:, col["t"]]
    dt = float(np.median(np.diff(t)))
    period = len(data) - 1  # rows of one tile (its last row is the next tile's first)
    n = int(round(100.0 / dt)) + 1
    tiled = np.concatenate([data[:-1]] * math.ceil(n / period) + [data[-1:]])[:n].copy()
    tiled[:, col["t"]] = np.round(np.arange(n) * dt, 12)
    out = tmp_path / "long"
    out.mkdir()
    columns = list(col)
    np.savetxt(out / "timeseries.csv", tiled, delimiter=",", header=",".join(columns), comments="", fmt="%.12g")
    page = replay.write(out)
    size = page.stat().st_size
    short = replay.write(run_dir, tmp_path / "short.html").stat().st_size
    print(f"\nreplay page: {short / 1e6:.2f} MB for {t[-1] - t[0]:g} s, {size / 1e6:.2f} MB for 100 s")
    assert size < 10e6


def test_rows_without_a_state_are_not_shown(run_dir, series, tmp_path):
    """A run that diverged may end in rows without a finite state: the page stops before them."""
    col, data = series
    cut = data[: len(data) // 2].copy()
    cut[-3:, col["base_p[1]"]] = np.nan
    out = tmp_path / "diverged"
    out.mkdir()
    np.savetxt(out / "timeseries.csv", cut, delimiter=",", header=",".join(col), comments="", fmt="%.12g")
    d = replay.replay_data(out)
    t = np.frombuffer(replay.base64.b64decode(d["frames"]["t"]), "<f8")
    assert t[-1] == pytest.approx(cut[-4, col["t"]])


def _pixels(png: bytes):
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def test_the_replay_in_headless_chromium(run_dir, series, tmp_path):
    col, data = series
    page = replay.write(run_dir, tmp_path / "replay.html")
    try:
        chromium = browser.Chromium(width=1280, height=800)
    except browser.BrowserUnavailable as e:
        pytest.fail(f"the browser test needs Chromium: {e}")
    with chromium as b:
        p = b.page()
        p.open(page.as_uri())
        p.wait_for("window.replay && window.replay.ready === true")
        s = p.evaluate(browser.SEEK.format(t=T_SEEK))
        png = p.screenshot()
        where = p.evaluate("window.replay.screen('helicopter')")
        # it plays: time goes on at the speed chosen
        p.evaluate("window.replay.setSpeed(1); window.replay.play()")
        p.wait_for(f"window.replay.state().t > {s['t']} + 0.2", timeout=20)
        s2 = p.evaluate("window.replay.state()")
        p.evaluate("window.replay.pause()")
        ends = [p.evaluate(f"window.replay.seek({x}).t") for x in (-1, 1e9)]
        errors = p.errors()
        urls = p.requests()
    assert errors == []
    assert set(urls) <= {page.as_uri()}, f"the page asked for more than its own file: {urls}"
    assert s["webgl"] is True
    # the end-effector shown is the time series' ee at that row (float32 about the page's origin)
    t = data[:, col["t"]]
    row = int(np.argmin(np.abs(t - s["t"])))
    assert abs(t[row] - s["t"]) < 1e-9 and abs(s["t"] - T_SEEK) < 1e-9 and s["row"] == row
    ee = data[row, [col[f"ee[{k}]"] for k in (1, 2, 3)]]
    assert np.max(np.abs(np.array(s["ee"]) - ee)) < 1e-6, (s["ee"], ee)
    err = np.linalg.norm(data[row, [col[f"ee_err[{k}]"] for k in (1, 2, 3)]])
    assert s["ee_err"] == pytest.approx(err, rel=1e-6)
    base = data[row, [col[f"base_p[{k}]"] for k in (1, 2, 3)]]
    assert np.max(np.abs(np.array(s["base"]) - base)) < 1e-6
    # the push on the helicopter is on, as the time series has it
    push = [w for w in s["wrenches"] if w["label"] == "push on the helicopter"]
    assert push and push[0]["force"] == pytest.approx(data[row, [col[f"base_force[{k}]"] for k in (1, 2, 3)]])
    assert s["t"] + 0.2 < s2["t"] <= s["t_end"], (s["t"], s2["t"])
    assert ends == [pytest.approx(t[0]), pytest.approx(t[-1])]
    # the screenshot is a picture, with the helicopter (blue) where the page draws it and the push (green)
    px = _pixels(png)
    assert px.shape == (800, 1280, 3)
    assert len(np.unique(px.reshape(-1, 3), axis=0)) > 500
    blue = (px[..., 2] > px[..., 0] + 50) & (px[..., 2] > px[..., 1] + 20)
    green = (px[..., 1] > px[..., 0] + 60) & (px[..., 1] > px[..., 2] + 60)
    assert where["visible"]
    x, y = int(where["x"]), int(where["y"])
    assert blue[y - 12:y + 13, x - 12:x + 13].mean() > 0.3, "no helicopter at its place in the screenshot"
    view = slice(180, 600)  # the 3D view below the HUD and the legend (their colour swatches)
    assert blue[view].sum() > 2000 and green[view].sum() > 200


def test_a_missions_page_shows_its_waypoints(tmp_path):
    """The waypoints of a mission (the scenario's [[waypoint]] entries) are in the page, where
    the commanded path (ee_ref, from the Trajectory FMU) passes them."""
    sc = scenario.load("waypoints")
    results.run_one(sc, tmp_path, cosim.FMU_DIR, make_plots=False, t_end=2.5)
    page = replay.write(tmp_path / "waypoints", tmp_path / "replay.html")
    d = json.loads(re.search(r'<script type="application/json" id="replay-data">(.*?)</script>', page.read_text(encoding="utf-8"),
                             re.S).group(1))
    assert [w["t"] for w in d["waypoints"]] == [w.time for w in sc.waypoints]
    origin = np.array(d["origin"])
    for w, shown in zip(sc.waypoints, d["waypoints"], strict=True):
        assert np.allclose(np.array(shown["p"]) + origin, w.position, atol=1e-12)
    # the reference path at t = 0 is the first waypoint (frames relative to the origin)
    ee_ref = np.frombuffer(replay.base64.b64decode(d["frames"]["ee_ref"]), dtype=np.float32).reshape(-1, 3)
    assert np.allclose(ee_ref[0] + origin, sc.waypoints[0].position, atol=1e-6)
    assert "waypoints of the mission (Trajectory FMU)" in [label for _, label in d["legend"]]


def test_every_scenario_replay_opens_and_plays(tmp_path):
    """Each scenario's page (a 1.5 s run: the disturbed one flips the helicopter within it),
    opened from its file alone, gets ready without a console error or a request beyond the
    file, and plays."""
    for model in interface.COMPONENTS.values():
        build_fmu(model)
    pages = []
    for name in scenario.available():
        results.run_one(scenario.load(name), tmp_path, cosim.FMU_DIR, make_plots=False, t_end=1.5)
        pages.append(replay.write(tmp_path / name))
    try:
        chromium = browser.Chromium(width=800, height=600)
    except browser.BrowserUnavailable as e:
        pytest.fail(f"the browser test needs Chromium: {e}")
    with chromium as b:
        for page in pages:
            p = b.page()
            p.open(page.as_uri())
            p.wait_for("window.replay && window.replay.ready === true")
            t0 = p.evaluate("window.replay.seek(0).t")
            p.evaluate("window.replay.setSpeed(1); window.replay.play()")
            p.wait_for(f"window.replay.state().t > {t0} + 0.1", timeout=20)
            p.evaluate("window.replay.pause()")
            assert p.errors() == [], page
            assert set(p.requests()) <= {page.as_uri()}, page
