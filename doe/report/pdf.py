"""report.pdf: report.html printed by headless Chromium (a real browser engine), when one is
installed (Debian: ``apt-get install chromium``)."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

from navdoe.atomic import write_with

BROWSERS = ("chromium", "chromium-browser", "chromium-headless-shell", "google-chrome")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-extensions", "--mute-audio", "--hide-scrollbars")
"""Chromium without network, sandbox, GPU or background services (for machines and CI)."""


def find_browser() -> str | None:
    """The path of an installed Chromium, or None."""
    return next((p for p in map(shutil.which, BROWSERS) if p), None)


def print_pdf(html: Path, pdf: Path, timeout: float = 300) -> Path | None:
    """Print ``html`` to ``pdf`` (A4, no header or footer) with Chromium; None when no Chromium
    is installed. RuntimeError when it fails."""
    browser = find_browser()
    if browser is None:
        return None
    with tempfile.TemporaryDirectory() as profile:
        def run(path: Path) -> None:
            done = subprocess.run(
                [browser, *FLAGS, f"--user-data-dir={profile}", "--no-pdf-header-footer",
                 f"--print-to-pdf={path}", html.resolve().as_uri()],
                capture_output=True, text=True, timeout=timeout)
            if done.returncode != 0 or not path.is_file() or path.stat().st_size == 0:
                raise RuntimeError(f"{browser} could not print {html}: "
                                   f"{done.stderr.strip()[-500:]}")

        write_with(pdf, lambda p: run(Path(p)))
    return pdf
