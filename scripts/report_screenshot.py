"""Render a reproduction report (report.html) to a PNG with headless Chromium and print its height.

Usage::

    python scripts/report_screenshot.py OUT/report.html [--png FILE] [--width 1200] [--open-details]

The page height (CSS px, folded ``<details>`` closed unless ``--open-details``) is measured
by Chromium itself: a copy of the page beside the original (so relative figure paths
resolve) carries a one-line script that writes ``document.documentElement.scrollHeight``
into the DOM once everything has loaded, and ``--dump-dom`` prints it. The screenshot is
then taken with a window exactly that tall, so the PNG is the whole page.
"""
from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

#: Chromium's own limit on a window side is ~16k px; taller pages are cut there
MAX_HEIGHT = 16000
_PROBE = ("<script>window.addEventListener('load', function () {{ {open} "
          "document.body.setAttribute('data-page-height', document.documentElement.scrollHeight); }});</script>")


def chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _run(args: list[str], timeout: float) -> str:
    base = [chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
            "--disable-dev-shm-usage", "--virtual-time-budget=10000"]
    res = subprocess.run(base + args, capture_output=True, text=True, timeout=timeout)
    if res.returncode != 0:
        raise RuntimeError(f"chromium exit status {res.returncode}: {res.stderr.strip()[-500:]}")
    return res.stdout


def page_height(html: Path, width: int = 1200, *, open_details: bool = False, timeout: float = 120.0) -> int:
    """Height of the rendered page in CSS px at window width ``width``."""
    html = Path(html).resolve()
    text = html.read_text(encoding="utf-8")
    opener = "document.querySelectorAll('details').forEach(function (d) { d.open = true; });" if open_details else ""
    probe = _PROBE.format(open=opener)
    text = text.replace("</body>", probe + "</body>", 1) if "</body>" in text else text + probe
    with tempfile.NamedTemporaryFile("w", suffix=".html", dir=html.parent, delete=False, encoding="utf-8") as f:
        f.write(text)
        tmp = Path(f.name)
    try:
        dom = _run([f"--window-size={width},1000", "--dump-dom", tmp.as_uri()], timeout)
    finally:
        tmp.unlink(missing_ok=True)
    m = re.search(r'data-page-height="(\d+)"', dom)
    if not m:
        raise RuntimeError("chromium did not report the page height (the load event never fired)")
    return int(m.group(1))


def screenshot(html: Path, png: Path, width: int = 1200, *, open_details: bool = False,
               timeout: float = 180.0) -> int:
    """Render ``html`` to ``png`` (the whole page up to MAX_HEIGHT); returns the page height (px)."""
    html, png = Path(html).resolve(), Path(png).resolve()
    height = page_height(html, width, open_details=open_details, timeout=timeout)
    src = html
    tmp = None
    if open_details:
        text = html.read_text(encoding="utf-8").replace("<details>", "<details open>")
        with tempfile.NamedTemporaryFile("w", suffix=".html", dir=html.parent, delete=False, encoding="utf-8") as f:
            f.write(text)
            tmp = src = Path(f.name)
    try:
        _run([f"--window-size={width},{min(height, MAX_HEIGHT)}", f"--screenshot={png}", src.as_uri()], timeout)
    finally:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
    if not png.exists():
        raise RuntimeError(f"chromium wrote no screenshot to {png}")
    return height


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("html", type=Path)
    ap.add_argument("--png", type=Path, help="output PNG (default: beside the report, report.png)")
    ap.add_argument("--width", type=int, default=1200, help="window width in CSS px")
    ap.add_argument("--open-details", action="store_true", help="unfold every <details> first")
    args = ap.parse_args(argv)
    if chromium() is None:
        print("report_screenshot: no chromium on PATH (apt-get install chromium)", file=sys.stderr)
        return 2
    if not args.html.is_file():
        print(f"report_screenshot: {args.html}: no such file", file=sys.stderr)
        return 2
    png = args.png or args.html.with_suffix(".png")
    h = screenshot(args.html, png, args.width, open_details=args.open_details)
    print(f"page height {h} px at width {args.width} px" + (" (details open)" if args.open_details else "")
          + f"; screenshot {png}" + (f" (cut at {MAX_HEIGHT} px)" if h > MAX_HEIGHT else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
