"""Draw docs/replay_failure.png: a failure replay with its caption, as a browser shows it.

Records one episode of the paper run's first bad point (``docs/runs/paper``: x = -2.94 mm,
theta = 19.09 deg, phi = 0, seed 3891107939: jammed) in Drake, opens the replay page in
headless Chromium (Debian's /usr/bin/chromium through Playwright), pauses the animation at
``--time`` seconds and saves a screenshot.

Run from the repository root: ``python tools/make_replay_figure.py [--time 0.9] [--out FILE]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))  # the Chromium launcher of the browser tests

from chromium import launch  # noqa: E402

from pih_drake.params import ActionParams  # noqa: E402

#: The grid point (x step 7 of 34 over [-5, 5] mm, theta step 14 of 22 over [0, 30] deg).
PARAMS, SEED, LABEL = ActionParams(-50 / 17, 210 / 11, 0.0), 3891107939, "bad point 1"


def screenshot(page_path: Path, out: Path, t: float, size=(960, 600)) -> None:
    """Open ``page_path`` offline, pause the replay at ``t`` s and save a PNG to ``out``."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = launch(pw)
        try:
            page = browser.new_page(viewport={"width": size[0], "height": size[1]})
            page.route("http*://**", lambda route: route.abort())
            page.goto(page_path.absolute().as_uri())
            page.wait_for_function("() => window.viewer && window.viewer.animator.duration > 0")
            page.evaluate(
                f"() => {{ const a = window.viewer.animator; a.pause(); a.seek({t});"
                " window.pihReplay.auto = false; }"
            )
            page.wait_for_timeout(800)
            page.screenshot(path=str(out))
        finally:
            browser.close()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time", type=float, default=0.9, help="animation time, s (default 0.9)")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "replay_failure.png")
    ap.add_argument("--keep", type=Path, help="also keep the replay page here")
    args = ap.parse_args(argv)

    from pih_drake.sim import replay_page
    from pih_drake.sim.runner import EpisodeRunner

    with tempfile.TemporaryDirectory() as tmp:
        html = args.keep or Path(tmp) / "replay.html"
        from pih_drake.cell.scenario import load_scenario
        from pih_drake.sim.settings import fixed_model, load_sim_settings

        # the fixed model (the weld, nothing drawn) its figures were made on
        runner = EpisodeRunner(
            *fixed_model(load_scenario(), load_sim_settings())
        )  # alive until exit: Meshcat must die on this thread
        result = runner.run(PARAMS, SEED, record=html)
        html.write_text(replay_page.set_label(html.read_text(), LABEL))
        screenshot(html, args.out, args.time)
    print(f"{args.out}: {result.reason}, t = {args.time:g} s of {result.sim_time_s:.3f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
