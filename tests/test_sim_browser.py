"""A recorded episode replays offline in headless Chromium, names itself and shows the contact."""

import gc

import numpy as np
import pytest
from chromium import launch

from pih_drake.params import ActionParams
from pih_drake.sim import replay_page

pytestmark = [pytest.mark.drake, pytest.mark.browser]

playwright = pytest.importorskip("playwright.sync_api")

READY = "() => window.viewer && window.viewer.animator.duration > 0 && window.pihReplay"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A jam recorded into a folder and a miss recorded into a named file, with plain runs.

    The runner lives as long as the module's tests: Drake objects left to the garbage
    collector may be freed in Playwright's thread, and Meshcat aborts the process if it is
    destroyed off the thread that made it.
    """
    from pih_drake.sim.runner import EpisodeRunner

    tmp = tmp_path_factory.mktemp("replays")
    runner = EpisodeRunner()
    p = ActionParams(x_mm=-1.7, theta_deg=10.0, phi_deg=0.0)
    plain = runner.run(p, seed=4)
    rec = runner.run(p, seed=4, record=tmp)  # a directory: one file per episode
    other = tmp / "miss.html"
    miss = runner.run(ActionParams(x_mm=5.0, theta_deg=0.0), seed=4, record=other)
    files = list(tmp.glob("episode_*_s4.html"))
    yield {"plain": plain, "rec": rec, "files": files, "other": other, "miss": miss}
    del runner  # its Meshcat must be destroyed on this (main) thread, not by a stray GC
    gc.collect()


@pytest.fixture
def page():
    from playwright.sync_api import sync_playwright

    gc.collect()  # free cyclic Drake garbage here, on the main thread (see ``recorded``)
    with sync_playwright() as pw:
        browser = launch(pw)
        try:
            pg = browser.new_page(viewport={"width": 640, "height": 480})
            pg.errors = []
            pg.on("pageerror", lambda e: pg.errors.append(str(e)))
            pg.route("http*://**", lambda route: route.abort())  # offline: self-contained
            yield pg
        finally:
            browser.close()


def _frame(page, t: float) -> np.ndarray:
    """Screenshot of the replay paused at time t (s) as an (H, W, 3) array."""
    from io import BytesIO

    from matplotlib.image import imread

    page.evaluate(f"() => {{ const a = window.viewer.animator; a.pause(); a.seek({t}); }}")
    page.wait_for_timeout(400)
    return imread(BytesIO(page.screenshot()), format="png")[..., :3]


def test_recorded_episode_replays_offline_and_moves(recorded, page):
    files, rec, plain = recorded["files"], recorded["rec"], recorded["plain"]
    assert len(files) == 1
    html = files[0].read_text()
    assert "<html" in html.lower() and len(html) > 100_000
    assert rec.outcome_key() == plain.outcome_key()  # recording does not change physics
    page.goto(files[0].as_uri())
    page.wait_for_function(READY)
    duration = page.evaluate("() => window.viewer.animator.duration")
    assert duration == pytest.approx(rec.sim_time_s, abs=0.1)
    start, end = _frame(page, 0.0), _frame(page, duration)
    assert start.std() > 0.02  # a rendered scene, not a blank canvas
    moved = np.abs(start - end).max(axis=2) > 0.1
    assert moved.mean() > 0.002  # the pipe and arm visibly moved
    # a second recording goes to its own file and holds only its own episode
    page.goto(recorded["other"].as_uri())
    page.wait_for_function(READY)
    d2 = page.evaluate("() => window.viewer.animator.duration")
    assert d2 == pytest.approx(recorded["miss"].sim_time_s, abs=0.1) and d2 < duration
    assert not page.errors


def test_replay_caption_names_the_episode_with_its_outcome_and_diagnostics(recorded, page):
    rec = recorded["rec"]
    assert rec.reason == "jammed"
    page.goto(recorded["files"][0].as_uri())
    page.wait_for_function(READY)
    title = page.title()
    assert "jammed" in title and "x -1.70 mm" in title and "seed 4" in title
    caption = page.inner_text("#pih-caption")
    assert "FAILED: jammed" in caption
    assert "x = -1.700 mm" in caption and "θ = 10.000°" in caption and "seed 4" in caption
    dx, dy = rec.perturbation.dx_mm, rec.perturbation.dy_mm
    assert f"dx = {dx:.3f} mm, dy = {dy:.3f} mm" in caption
    assert f"{1e3 * rec.depth_m:.2f} mm past the entry face" in caption
    assert f"{rec.peak_force_N:.1f} N" in caption
    assert f"{1e3 * rec.peak_travel_m:.3f} mm" in caption
    assert "the pipe stopped in front of the bore" in caption
    assert "contact force on the pipe (1 cm = 10 N)" in caption  # the arrow legend
    assert page.is_visible("#pih-caption")
    assert not page.errors


def test_replay_plays_the_contact_phase_slowed_and_loops(recorded, page):
    page.goto(recorded["files"][0].as_uri())
    page.wait_for_function(READY)
    cfg = page.evaluate("() => window.pihReplay")
    assert cfg["slow"] == replay_page.SLOW_SCALE and cfg["loop"] is True
    assert 0.3 < cfg["slowFrom"] < 0.8  # just before the planned first touch
    # the approach at real speed, the contact phase slowed
    two_frames = "new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)))"
    scale = page.evaluate(
        "async () => { const a = window.viewer.animator; a.pause(); a.seek(0.02); a.play();"
        f" await {two_frames}; return a.mixer.timeScale; }}"
    )
    assert scale == 1.0
    page.evaluate(f"() => window.viewer.animator.seek({cfg['slowFrom'] + 0.02})")
    page.wait_for_function(f"() => window.viewer.animator.mixer.timeScale === {cfg['slow']}")
    phase = page.inner_text("#pih-phase")
    assert phase.startswith(("approach", "rotation")) and "0.10x" in phase
    # at the end it holds the last frame, then plays again from the start
    page.evaluate("() => window.viewer.animator.seek(window.viewer.animator.duration - 0.002)")
    page.wait_for_function("() => window.pihReplay.loops >= 1", timeout=15000)
    t = page.evaluate(
        "() => window.viewer.animator.playing"
        " && window.viewer.animator.actions.reduce((m, a) => Math.max(m, a.time), 0)"
    )
    assert t is not False and t < cfg["slowFrom"] + 0.5
    assert not page.errors


def test_replay_draws_the_fitting_see_through_and_the_pipe_solid(recorded, page):
    page.goto(recorded["files"][0].as_uri())
    page.wait_for_function(READY)
    materials = """(path) => {
        const node = window.viewer.scene_tree.find(path.split("/").filter((s) => s));
        const out = [];
        node.object.traverse((o) => { if (o.material) out.push([o.material.opacity,
            o.material.transparent]); });
        return out;
    }"""
    fitting = page.evaluate(materials, "/drake/visualizer/fitting/fitting/fitting/body")
    pipe = page.evaluate(materials, "/drake/visualizer/pipe/pipe/pipe/visual")
    assert fitting and all(
        op == pytest.approx(replay_page.FITTING_OPACITY) and tr for op, tr in fitting
    )
    assert pipe and all(op == 1.0 for op, _ in pipe)
