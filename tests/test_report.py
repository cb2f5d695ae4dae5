"""The HTML report: self-contained, complete, and loads cleanly in headless Chromium."""
from __future__ import annotations

import base64
import re
import shutil

import pytest

from gaitopt.cli import build_parser
from gaitopt.views import report

CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync")


@pytest.fixture(scope="module")
def written(solved_dir, tmp_path_factory):
    """report.html written exactly as `gaitopt solve --report` does: write_report(out_dir)."""
    d = tmp_path_factory.mktemp("report")
    for name in ("robot.urdf", "trajectory.csv", "solution.json"):
        shutil.copy(solved_dir / name, d / name)
    path = report.write_report(d)
    return d, path


def test_write_report_path_and_self_contained(written):
    d, path = written
    assert path == d / "report.html" and path.stat().st_size > 50_000
    text = path.read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>")
    assert "<script" not in text.lower() and "<link" not in text.lower()
    srcs = re.findall(r'\b(?:src|href)="([^"]*)"', text)
    assert srcs and all(s.startswith("data:") for s in srcs), [s[:40] for s in srcs if not s.startswith("data:")]
    assert not re.search(r"url\((?!data:)", text)  # no external CSS resources
    gifs = re.findall(r'src="data:image/gif;base64,([^"]+)"', text)
    assert len(gifs) == 1 and base64.b64decode(gifs[0])[:6] == b"GIF89a"


def test_report_content(written, solved_dir):
    from gaitopt.results.io import read_solution

    sol = read_solution(solved_dir / "solution.json")
    text = written[1].read_text(encoding="utf-8")
    for section in ("Status", "Verification", "Table III", "Animation", "Snapshots", "Configuration"):
        assert section in text
    assert sol["status"] in text
    hip = sol["actuator_types"]["hip"]["peak_torque_Nm"]
    assert f"{hip:.4g}" in text and f"{sol['paper_table_iii']['knee']['peak_torque_Nm']:.4g}" in text
    assert f"step_length = {sol['config']['gait']['step_length']!r}" in text
    assert text.count('src="data:image/png;base64,') == 7  # six plots + snapshots


def test_report_marks_failed_checks(solved_dir):
    from gaitopt.results.io import read_solution

    sol = read_solution(solved_dir / "solution.json")
    sol["failed_checks"] = ["stance_foot_drift"]
    html = report.verification_table(sol)
    row = next(r for r in html.split("<tr>") if "drift of the pinned foot" in r)
    assert "FAILED" in row and html.count("FAILED") == 1


def test_report_subcommand_is_wired():
    args = build_parser().parse_args(["report", "some/dir", "--steps", "3"])
    assert args.func.__name__ == "cmd_report" and args.steps == 3 and args.out is None


# ------------------------------------------------------------ headless Chromium
def _browser(tmp_path):
    webdriver = pytest.importorskip("selenium.webdriver")
    from selenium.webdriver.chrome.service import Service

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver_exe = shutil.which("chromedriver")
    if not chromium or not driver_exe:
        pytest.skip("headless Chromium not installed (apt-get install -y chromium chromium-driver)")
    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for flag in CHROMIUM_FLAGS:
        opts.add_argument(flag)
    opts.add_argument(f"--user-data-dir={tmp_path / 'chromium-profile'}")
    opts.add_argument("--window-size=1200,900")
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(options=opts, service=Service(executable_path=driver_exe))


PAGE_STATE = """
const imgs = Array.from(document.images);
return {
  images: imgs.length,
  broken: imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.alt),
  tables: Array.from(document.querySelectorAll('table')).map(t => t.id),
  actuatorRows: document.querySelectorAll('#actuators tr').length,
  title: document.title,
};
"""


def load_and_inspect(driver, path):
    """Open ``path``; return (page state, console errors)."""
    driver.get(path.as_uri())
    state = driver.execute_script(PAGE_STATE)
    errors = [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"]
    return state, errors


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    drv = _browser(tmp_path_factory.mktemp("chromium"))
    yield drv
    drv.quit()


def test_report_loads_in_chromium_without_errors(browser, written, tmp_path):
    state, errors = load_and_inspect(browser, written[1])
    assert errors == []
    assert state["broken"] == [] and state["images"] == 8  # six plots, snapshots, animation
    assert {"summary", "verification", "actuators", "joints"} <= set(state["tables"])
    assert state["actuatorRows"] >= 7
    assert state["title"].startswith("gaitopt report")
    shot = tmp_path / "report.png"
    assert browser.save_screenshot(str(shot)) and shot.stat().st_size > 10_000


def test_chromium_check_catches_broken_pages(browser, tmp_path):
    """The check above can fail: a script error and a broken image are seen."""
    bad = tmp_path / "bad.html"
    bad.write_text('<!DOCTYPE html><html><body><img alt="x" src="data:image/png;base64,AAAA">'
                   "<script>undefined_function();</script></body></html>")
    state, errors = load_and_inspect(browser, bad)
    assert state["broken"] == ["x"]
    assert any("undefined_function" in e["message"] for e in errors)
