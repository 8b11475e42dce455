"""Headless Debian Chromium for the browser tests (Playwright, never `playwright install`)."""

from pathlib import Path

CHROMIUM = Path("/usr/bin/chromium")

#: Flags this sandboxed, offline, GPU-less machine needs (DEVELOPERS.md).
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--use-gl=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
]


def launch(playwright):
    """Launch Debian's Chromium headless through a ``sync_playwright()`` handle."""
    return playwright.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
