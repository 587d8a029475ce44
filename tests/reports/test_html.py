"""The HTML report rendered in a real headless Chromium: every page reachable from
``reports/index.html`` loads every image, every link resolves, nothing comes from the network.
Run on the demo and on the real deployment modena-20160909T1758 (through the driver, every stage).

``UPDATE_SCREENSHOTS=1`` also writes the demo's screenshot to docs/report.png (the README's)."""

from __future__ import annotations

import json
import os
import urllib.parse
from pathlib import Path

import pytest
from PIL import Image

from pipeline.run import run
from pipeline.run.catalog import ROOT
from tests.reports.browser import Browser, chromium

pytestmark = pytest.mark.slow
DEPLOYMENTS = {"demo": ROOT / "catalog" / "deployments" / "demo.toml",
               "modena-20160909T1758": ROOT / "catalog" / "shared" / "modena-20160909T1758.toml"}


@pytest.fixture(scope="module")
def browser():
    if chromium() is None:
        pytest.skip("SKIPPED LOUDLY: Debian's chromium is not installed, so the HTML report was not checked in a "
                    "browser; `make install` installs it (apt-get install chromium)")
    with Browser() as b:
        yield b


@pytest.fixture(scope="module")
def outputs(tmp_path_factory, shared_data):
    out = tmp_path_factory.mktemp("out")
    summary = run(list(DEPLOYMENTS.values()), out=out, scheduler="sync")
    assert summary.ok, summary.render()
    return out


def _path(url: str) -> Path:
    return Path(urllib.parse.unquote(urllib.parse.urlsplit(url).path))


def crawl(browser: Browser, index: Path) -> dict[Path, dict]:
    """Every HTML page reachable from ``index`` by its links -> what the browser saw on it."""
    seen: dict[Path, dict] = {}
    todo = [index.resolve()]
    while todo:
        page = todo.pop()
        if page in seen:
            continue
        seen[page] = browser.load(page.as_uri())
        for link in seen[page]["links"]:
            target = _path(link)
            if link.startswith("file:") and target.suffix == ".html" and target.is_file():
                todo.append(target.resolve())
    return seen


@pytest.mark.parametrize("name", sorted(DEPLOYMENTS))
def test_every_image_loads_and_every_link_resolves(browser, outputs, name, tmp_path):
    index = outputs / name / "reports" / "index.html"
    pages = crawl(browser, index)
    missions = sorted(p.stem for p in (outputs / name / "replay").glob("*.parquet") if ".tracks" not in p.name)
    assert {p.stem for p in pages} == {"index", *missions}  # the index links every mission's page
    images = 0
    for page, info in pages.items():
        broken = [i["src"] for i in info["images"] if not i["ok"]]
        assert not broken, f"{page}: images that did not load: {broken}"
        images += len(info["images"])
        for link in info["links"]:
            assert link.startswith("file:"), f"{page}: a link off this machine: {link}"
            target = _path(link)
            assert target.exists(), f"{page}: link to a missing file: {link}"
            fragment = urllib.parse.urlsplit(link).fragment
            if fragment:
                assert fragment in pages[target.resolve()]["ids"], f"{page}: no #{fragment} in {target}"
        off = [r for r in info["resources"] if not r.startswith("file:")]
        assert not off, f"{page}: fetched from the network: {off}"
    # one map per mission and the deployment's four figures
    assert images == len(missions) + 4, images
    mission_page = pages[(index.parent / "missions" / f"{missions[0]}.html").resolve()]
    replays = {_path(link).suffix for link in mission_page["links"] if "/replays/" in link}
    assert {".rrd", ".mcap"} <= replays
    browser.load(index.resolve().as_uri())
    shot = browser.screenshot(tmp_path / "report.png")
    with Image.open(shot) as im:
        assert im.size == (browser.width, browser.height)
        assert len(im.convert("L").getcolors(maxcolors=1 << 16) or range(1 << 16)) > 16  # not a blank page
    if name == "demo" and os.environ.get("UPDATE_SCREENSHOTS"):
        (ROOT / "docs" / "report.png").write_bytes(shot.read_bytes())


def test_segments_table_sorts_when_a_header_is_clicked(browser, outputs):
    page = next((outputs / "demo" / "reports" / "missions").glob("*.html"))
    browser.load(page.resolve().as_uri())
    js = ("(() => {const t = document.querySelector('table.sortable'); const th = t.querySelectorAll('th');"
          " const col = Array.from(th).findIndex(h => h.textContent.startsWith('surfacing error'));"
          " th[col].click(); th[col].click();"  # twice: descending
          " return JSON.stringify(Array.from(t.tBodies[0].rows).map(r => parseFloat(r.cells[col].textContent)));})()")
    values = json.loads(browser.call("Runtime.evaluate", expression=js, returnByValue=True)
                                      ["result"]["value"])
    assert len(values) > 5 and values == sorted(values, reverse=True)
