"""index.html as a reader sees it: opened from disk in a real headless Chromium.

What a string check of the HTML cannot show: that the page parses to the title it should, that
every figure decodes (an <img> whose file is missing or not a PNG loads with naturalWidth 0),
that every link resolves (a file beside the page, or an id in the parsed DOM) and that the
verdict table and the table of contents are there, linked to the sections.

Needs selenium (``pip install selenium``) and Debian's Chromium and its driver
(``apt-get install -y chromium chromium-driver``: /usr/bin/chromium, /usr/bin/chromedriver);
without them the test is skipped with the reason, so a bare machine passes.  One browser
session for all the checks, on the session's quick report (``quick_report``).
"""

from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed (pip install selenium)")
    if not CHROMIUM.exists() or not CHROMEDRIVER.exists():
        pytest.skip(f"{CHROMIUM} or {CHROMEDRIVER} is absent (apt-get install -y chromium chromium-driver)")
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = str(CHROMIUM)
    # the background-networking flags matter: on a closed network Chromium otherwise waits on
    # its component updater and sync and the session hangs; a fresh profile keeps runs apart
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--disable-dev-shm-usage", "--window-size=1200,900",
                 f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}"):
        opts.add_argument(flag)
    # the driver's path given, Selenium Manager never looks for (or downloads) one
    driver = webdriver.Chrome(service=Service(executable_path=str(CHROMEDRIVER)), options=opts)
    driver.set_page_load_timeout(60)
    try:
        yield driver
    finally:
        driver.quit()


#: what the page holds, read in one script: the browser's own view after it has parsed the page
#: and loaded (or failed to load) every image
_READ_PAGE = """
const a = [...document.querySelectorAll('a[href]')].map(x => x.getAttribute('href'));
const ids = [...document.querySelectorAll('[id]')].map(x => x.id);
const imgs = [...document.images].map(i => ({src: i.getAttribute('src'), complete: i.complete,
                                            width: i.naturalWidth}));
const rows = id => [...document.querySelectorAll('#' + id + ' tr')].map(
    r => [...r.cells].map(c => ({text: c.textContent, href: (c.querySelector('a') || {}).hash || null})));
return {title: document.title, hrefs: a, ids: ids, imgs: imgs,
        verdict_rows: rows('verdict-table'),
        verdict_counts: (document.getElementById('verdict-counts') || {}).innerText || null,
        contents: [...document.querySelectorAll('#contents a')].map(x => x.getAttribute('href')),
        stage_ids: [...document.querySelectorAll('h2[id], h3[id]')].map(h => h.id)};
"""


def test_the_report_loads_and_every_image_and_link_resolves(quick_report, browser):
    out, results = quick_report
    browser.get((out / "index.html").resolve().as_uri())
    page = browser.execute_script(_READ_PAGE)

    assert page["title"] == f"rovlab reproduction: {results['vehicle']}"

    # every figure decoded
    assert len(page["imgs"]) >= 10
    broken = [i["src"] for i in page["imgs"] if not (i["complete"] and i["width"] > 0)]
    assert not broken, f"images that did not load: {broken}"

    # every link: an id in this page, or a file in the report folder (the page opens offline)
    ids = set(page["ids"])
    assert len(ids) == len(page["ids"]), "duplicate ids"
    bad = []
    for href in page["hrefs"]:
        parts = urlsplit(href)
        if parts.scheme or parts.netloc:
            bad.append(f"{href}: points outside the report")
        elif not parts.path:
            if parts.fragment not in ids:
                bad.append(f"{href}: no element with that id")
        else:
            target = (out / unquote(parts.path)).resolve()
            if not target.is_file() or out.resolve() not in target.parents:
                bad.append(f"{href}: no such file in the report")
    assert not bad, "links that do not resolve:\n" + "\n".join(bad)

    # the table of contents: the verdicts, then every paper and stage section, in order
    assert page["contents"] == ["#verdicts"] + [f"#{i}" for i in page["stage_ids"] if i != "verdicts"]
    from rovlab.studies import paper000, paper001

    assert len(page["stage_ids"]) == 1 + 2 + len(paper001.STAGES) + len(paper000.STAGES)

    # the verdict table: one row per verdict of results.json (plus a header and a row per
    # paper), each linked to its section; or the one line that says why there is none
    verdicts = results["verdicts"]
    if verdicts:
        claims = [r for r in page["verdict_rows"] if len(r) == 6 and r[0]["text"] != "claim"]
        assert [(r[0]["text"], r[0]["href"], r[4]["text"]) for r in claims] == [
            (v["claim"], f"#{v['section']}", v["verdict"]) for v in verdicts]
        assert page["verdict_counts"].startswith(f"{len(verdicts)} headline claim")
    else:
        assert page["verdict_rows"] == [] and page["verdict_counts"].startswith("No verdicts")

