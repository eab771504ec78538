"""The report in a real browser: headless Chromium renders it to a PNG of the whole page (slow)."""
from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[3] / "scripts" / "report_screenshot.py"


def _script():
    spec = importlib.util.spec_from_file_location("report_screenshot", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("chromium") is None, reason="chromium is not on PATH")
def test_screenshot_of_the_report(reproduction, tmp_path):
    from PIL import Image

    from pistones.analysis.report.reproduce import write_report

    out, params, record = reproduction
    write_report(out, params, record, quick=True, claims=[("severity", "severity claim")])
    shot = _script()
    png = tmp_path / "report.png"
    height = shot.screenshot(out / "report.html", png, width=1200)
    with Image.open(png) as im:
        assert im.size == (1200, min(height, shot.MAX_HEIGHT))
        # the page is drawn, not blank: the heading and tables put dark pixels on the white page
        grey = im.convert("L")
        assert grey.getextrema()[0] < 80
    # unfolding every <details> makes the page taller: the folds hold content
    assert shot.page_height(out / "report.html", 1200, open_details=True) > height > 600
