"""report.html in a real browser: Debian's Chromium (/usr/bin/chromium, or $CROSSDEM_CHROMIUM)
driven by Playwright with that system browser (no browser download). For `validate` on a small
packing with every reference code, and for `paper --quick`: the page loads without console
errors, every figure renders with a non-zero size, the verdict text is the report's, the tables
sort, and a screenshot of the first screen is kept in the target folder (a CI artifact)."""

import os
import pathlib
import shutil

import pytest
from playwright.sync_api import sync_playwright

import crossdem
from conftest import ROOT, target_dir

CHROMIUM = os.environ.get("CROSSDEM_CHROMIUM", "/usr/bin/chromium")
# The flags a closed network needs: no background connections, no updates, no sync.
FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
ARTIFACTS = target_dir() / "report-html"


@pytest.fixture(scope="module")
def browser():
    if not pathlib.Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} not found: apt-get install chromium (scripts/test installs it)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=FLAGS)
        yield b
        b.close()


def open_report(browser, html, screenshot):
    """Load the page; return it with the console errors and page errors seen."""
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    errors = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    requests = []
    page.on("request", lambda r: requests.append(r.url))
    page.goto(html.resolve().as_uri())
    page.wait_for_load_state("load")
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / screenshot))
    assert errors == [], errors
    assert [u for u in requests if not u.startswith("file:")] == [], "no network"
    return page


def check_figures(page, at_least):
    sizes = page.eval_on_selector_all(
        "figure.fig svg",
        "els => els.map(e => { const r = e.getBoundingClientRect(); return [r.width, r.height]; })",
    )
    assert len(sizes) >= at_least, sizes
    assert all(w > 0 and h > 0 for w, h in sizes), sizes


def check_sorting(page):
    """Clicking a numeric column's header sorts the rows by it."""
    table = page.locator("table.sortable").nth(1)
    header = table.locator("th", has_text="value").first
    header.click()
    keys = table.locator("tbody td:nth-child(4)").evaluate_all(
        "tds => tds.map(t => Number(t.getAttribute('data-sort')))"
    )
    assert keys == sorted(keys)
    header.click()
    keys = table.locator("tbody td:nth-child(4)").evaluate_all(
        "tds => tds.map(t => Number(t.getAttribute('data-sort')))"
    )
    assert keys == sorted(keys, reverse=True)


def test_validate_report_in_the_browser(browser, fcc):
    out = target_dir() / "python-tests" / "validate"
    shutil.rmtree(out, ignore_errors=True)  # run the codes again: no result reused from before
    report = crossdem.validate(fcc, codes=("lammps", "liggghts", "yade"), out=out)
    page = open_report(browser, out / "report.html", "validate.png")
    verdict = page.locator("#verdict")
    assert verdict.get_attribute("data-verdict") == report["verdict"]
    label = {"pass": "pass", "marginal": "marginal", "fail": "FAIL"}[report["verdict"]]
    assert verdict.inner_text() == f"Verdict: {label}"
    check_figures(page, 2)
    check_sorting(page)
    for run in report["runs"]:
        if run["label"] != "crossdem":
            link = page.locator(f'a[href="{run["label"]}/"]')
            assert link.count() == 1 and (out / run["label"]).is_dir()
    sections = page.locator("section h2").all_inner_texts()
    assert any(s.startswith("relaxed.K:") for s in sections), sections


def test_paper_report_in_the_browser(browser, run_cli):
    # The README's main job writes out/paper; running it again resumes that study (seconds when
    # it is complete) and writes the report with this build.
    out = ROOT / "out" / "paper"
    run_cli("paper", "--quick", "--out", out)
    page = open_report(browser, out / "report.html", "paper.png")
    md = (out / "report.md").read_text()
    section = md.split("## Headline numbers against the paper\n", 1)[1]
    first_paragraph = section.strip().split("\n\n", 1)[0]
    expected = " ".join(first_paragraph.split()).replace("**", "").replace("`", "")
    assert expected.startswith("K/mu relaxed:")
    assert page.locator("#verdict").inner_text() == expected
    svgs = [f for f in os.listdir(out) if f.endswith(".svg")]
    check_figures(page, len(svgs))
    assert page.title().startswith("crossdem paper")
