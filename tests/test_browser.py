"""The live display in a real browser: Debian's headless Chromium, driven by
Playwright, against `tether run` as its own process (as tests/test_daemon.py
starts it), on a free loopback port.

What a user sees is what is checked: every module drawn to scale with its
state; a click on a module and one on the platen moving it, the drawing
following it along its path to the destination pixel; a rejection's reason;
another client's moves appearing live; the queue with what each request
waits for, and cancelling one's own; ownership; the page's kinematics
agreeing with tether.model.kinematics; the incident banner; a dropped
connection noticed and resumed with ``since`` so that no event is missed, a
refused token answered with a new session, and a daemon restart survived.

No test asserts a duration: each waits for a condition with a timeout.
"""

from __future__ import annotations

import math
import os
import random
import shutil
import time
from pathlib import Path

import httpx
import pytest

from tether.client import Client, state
from tether.model.kinematics import Profile, path_time, position_at
from tether.runtime.worlds import PROFILES
from tests.processes import Daemon, Simulator

CHROMIUM = "/usr/bin/chromium" if os.path.exists("/usr/bin/chromium") else shutil.which("chromium")
_MISSING = None
try:
    import playwright.sync_api as sync_api
except ImportError:
    _MISSING = "playwright is not installed (make setup installs it from requirements.lock)"
if _MISSING is None and CHROMIUM is None:
    _MISSING = ("no Chromium at /usr/bin/chromium: apt-get install chromium (.ci/run installs it); "
                "Playwright's own browser downloads are not used")
if _MISSING is not None:
    if os.environ.get("CI"):           # CI installs both: there a missing one is a failure, not a skip
        raise RuntimeError(_MISSING)
    pytest.skip(_MISSING, allow_module_level=True)

# Without the background-networking switches Chromium reaches for the network
# at start-up, and this closed network refuses it.
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "test-artifacts"
WAIT = 15_000   # ms any one condition may take


@pytest.fixture(scope="module")
def daemon(tmp_path_factory):
    d = Daemon(tmp_path_factory.mktemp("display") / "data")
    yield d
    if d.proc.poll() is None:
        d.stop()


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


def open_page(browser, url: str):
    ctx = browser.new_context(viewport={"width": 1440, "height": 1000})
    page = ctx.new_page()
    page.errors = []
    page.on("pageerror", lambda e: page.errors.append(str(e)))
    page.goto(url + "/")
    page.wait_for_function("window.tetherDisplay && window.tetherDisplay.debug.live"
                           " && document.querySelectorAll('[data-module]').length > 0", timeout=WAIT)
    return page


@pytest.fixture()
def page(browser, daemon):
    page = open_page(browser, daemon.url)
    yield page
    errors = page.errors
    page.context.close()
    assert not errors, errors


# --- what the page draws, in pixels ------------------------------------------------

def workspace(url: str) -> tuple[float, float]:
    ws = state(url).raw["workspace"]
    return float(ws["width"]), float(ws["height"])


def to_pixel(page, url: str, p) -> tuple[float, float]:
    """Where workspace point p (mm, y up) is on the screen: the platen's box is the workspace."""
    box = page.locator("[data-platen]").bounding_box()
    w, h = workspace(url)
    return box["x"] + p[0] / w * box["width"], box["y"] + (1 - p[1] / h) * box["height"]


def centre(page, module: str) -> tuple[float, float]:
    """The rendered centre of the module's footprint."""
    b = page.locator(f'[data-module="{module}"] [data-footprint]').bounding_box()
    return b["x"] + b["width"] / 2, b["y"] + b["height"] / 2


def drawn_state(page, module: str) -> str:
    return page.locator(f'[data-module="{module}"]').get_attribute("data-state")


def modules(url: str) -> dict:
    return {m["id"]: m for m in state(url).raw["modules"]}


def wait_idle_at(page, url: str, module: str, to, timeout: float = WAIT) -> None:
    """Until the page draws the module idle at `to` (within 1.5 px)."""
    page.wait_for_function(f'document.querySelector(\'[data-module="{module}"]\').dataset.state === "idle"'
                           f' && !window.tetherDisplay.display.cell.modules.get("{module}").move', timeout=timeout)
    deadline = time.monotonic() + timeout / 1000
    while True:
        got, want = centre(page, module), to_pixel(page, url, to)
        if math.dist(got, want) <= 1.5 or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    assert math.dist(got, want) <= 1.5, (module, got, want)


def click_module(page, module: str) -> None:
    page.locator(f'[data-module="{module}"]').click()


def click_at(page, url: str, p) -> tuple[float, float]:
    """Click the whole pixel nearest to workspace point p (browsers report
    whole pixels); answers the workspace point that pixel is."""
    x, y = (round(v) for v in to_pixel(page, url, p))
    page.mouse.click(x, y)
    box = page.locator("[data-platen]").bounding_box()
    w, h = workspace(url)
    return (x - box["x"]) / box["width"] * w, (1 - (y - box["y"]) / box["height"]) * h


def session_of(page) -> dict:
    return page.evaluate("window.tetherDisplay.session")


def api_move(url: str, token: str, rid: str) -> dict:
    return httpx.get(f"{url}/v1/moves/{rid}", headers={"Authorization": f"Bearer {token}"}).json()


def distance_to_polyline(p, pts) -> float:
    best = math.inf
    for a, b in zip(pts, pts[1:]):
        ax, ay, bx, by = *a, *b
        dx, dy = bx - ax, by - ay
        L = dx * dx + dy * dy
        f = 0.0 if L == 0 else max(0.0, min(1.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / L))
        best = min(best, math.dist(p, (ax + f * dx, ay + f * dy)))
    return best if len(pts) > 1 else math.dist(p, pts[0])


SAMPLER = """(id) => new Promise((resolve) => {
  const out = [];
  let seenMoving = false;
  const t0 = performance.now();
  const tick = () => {
    const g = document.querySelector(`[data-module="${id}"]`);
    const b = g.querySelector('[data-footprint]').getBoundingClientRect();
    out.push([b.x + b.width / 2, b.y + b.height / 2, g.dataset.state]);
    if (g.dataset.state === 'moving') seenMoving = true;
    if ((seenMoving && g.dataset.state === 'idle') || performance.now() - t0 > 15000) resolve(out);
    else requestAnimationFrame(tick);
  };
  tick();
})"""


# --- serving ------------------------------------------------------------------------------

def test_the_daemon_serves_the_display_and_a_json_index(daemon):
    r = httpx.get(daemon.url + "/")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    assert "data-display" in r.text and "/static/display.js" in r.text
    js = httpx.get(daemon.url + "/static/display.js")
    assert js.status_code == 200 and js.headers["content-type"].startswith("text/javascript")
    css = httpx.get(daemon.url + "/static/display.css")
    assert css.status_code == 200 and css.headers["content-type"].startswith("text/css")
    index = httpx.get(daemon.url + "/v1/").json()
    assert index["service"] == "tether" and index["display"] == "/" and "m1" in index["modules"]
    for bad in ("/static/nothing.js", "/static/..%2Fcore.py", "/static/api.py", "/static/.hidden.js"):
        r = httpx.get(daemon.url + bad)
        assert r.status_code == 404 and r.json()["error"]["code"] == "not_found", bad
    for name in ("index.html", "display.js", "display.css"):   # package data, nothing fetched from elsewhere
        text = (ROOT / "runtime" / "daemon" / "static" / name).read_text()
        assert "http://" not in text.replace("http://www.w3.org/2000/svg", "") and "https://" not in text, name


# --- the platen ----------------------------------------------------------------------------

def test_the_page_shows_every_module_to_scale_with_its_state(page, daemon):
    st = state(daemon.url).raw
    w, h = workspace(daemon.url)
    box = page.locator("[data-platen]").bounding_box()
    assert box["width"] > 300 and abs(box["width"] / box["height"] - w / h) < 1e-3   # to scale
    scale = box["width"] / w
    for m in st["modules"]:
        g = page.locator(f'[data-module="{m["id"]}"]')
        assert g.get_attribute("data-state") == m["state"] in ("idle", "waiting", "committed", "moving")
        assert m["id"] in g.text_content() and m["state"] in g.text_content()
        c = (m["at"][0] - m["tool"][0], m["at"][1] - m["tool"][1])
        assert math.dist(centre(page, m["id"]), to_pixel(page, daemon.url, c)) <= 1.5
        fp = page.locator(f'[data-module="{m["id"]}"] [data-footprint]').bounding_box()
        assert abs(fp["width"] - m["size"][0] * scale) <= 1 and abs(fp["height"] - m["size"][1] * scale) <= 1
        cable = page.locator(f'[data-cable="{m["id"]}"] rect').bounding_box()   # the strip reaches its edge
        edge = {"south": cable["y"] + cable["height"] - (box["y"] + box["height"]), "north": cable["y"] - box["y"],
                "west": cable["x"] - box["x"], "east": cable["x"] + cable["width"] - (box["x"] + box["width"])}
        assert abs(edge[m["cable"]]) <= 1.5, (m["id"], m["cable"], edge)
        row = page.locator(f'[data-module-row="{m["id"]}"]')
        assert m["state"] in row.inner_text()
    assert page.locator("[data-module]").count() == len(st["modules"])
    assert page.locator("[data-stat=cycles]").inner_text() not in ("", "–")


def test_a_click_on_a_module_then_one_on_the_platen_moves_it_and_the_drawing_follows(page, daemon):
    start = modules(daemon.url)["m1"]["at"]
    to = (520.0, 420.0)
    click_module(page, "m1")
    assert page.locator("[data-selected]").inner_text() == "m1"
    assert page.locator('[data-module="m1"]').get_attribute("class").find("selected") >= 0
    page.evaluate(f"() => {{ window.__sampling = ({SAMPLER})('m1'); }}")   # samples every frame until idle
    to = click_at(page, daemon.url, to)
    samples = page.evaluate("window.__sampling")
    states = [s[2] for s in samples]
    assert "moving" in states and states[-1] == "idle"
    moving = [(x, y) for x, y, s in samples if s == "moving"]
    assert len({(round(x, 1), round(y, 1)) for x, y in moving}) >= 3      # it moved on the screen, frame by frame
    wait_idle_at(page, daemon.url, "m1", to)
    # Every drawn position lies on the committed path, ever further along it.
    mine = page.locator("[data-own] [data-own-request]").first
    rid = mine.get_attribute("data-own-request")
    token = session_of(page)["token"]
    done = api_move(daemon.url, token, rid)
    assert done["status"] == "done" and math.dist(done["to"], to) <= 0.08   # where the click was, to 0.1 mm
    assert math.dist(modules(daemon.url)["m1"]["at"], done["to"]) < 1e-6
    pts = [to_pixel(page, daemon.url, p) for p in done["path"]]
    assert math.dist(pts[0], to_pixel(page, daemon.url, start)) <= 1.5
    along = []
    for p in moving:
        assert distance_to_polyline(p, pts) <= 1.5, (p, pts)
        along.append(math.dist(pts[0], p) if len(pts) == 2 else 0.0)
    if len(pts) == 2:
        assert all(b >= a - 1.5 for a, b in zip(along, along[1:]))
    page.wait_for_function(f'document.querySelector(\'[data-own-request="{rid}"]\').dataset.status === "done"',
                           timeout=WAIT)
    assert page.locator(f'#timeline [data-move="{done["move"]}"]').count() == 1   # on the timeline


def test_a_rejected_request_shows_its_reason(page, daemon):
    click_module(page, "m8")
    click_at(page, daemon.url, (3.0, 897.0))                  # the footprint would leave the platen
    msg = page.locator("[data-messages] [data-message=rejected]").first
    msg.wait_for(timeout=WAIT)
    assert "destination outside the workspace" in msg.inner_text()
    rid = msg.get_attribute("data-request")
    own = page.locator(f'[data-own-request="{rid}"]')
    assert own.get_attribute("data-status") == "rejected" and "destination outside the workspace" in own.inner_text()

    page.locator('[data-attribute="immediate"]').click()       # an occupied destination, now or never
    assert page.locator('[data-attribute="immediate"]').get_attribute("aria-pressed") == "true"
    occupant = modules(daemon.url)["m5"]["at"]
    click_module(page, "m6")
    click_at(page, daemon.url, occupant)
    page.wait_for_function("document.querySelectorAll('[data-messages] [data-message=rejected]').length === 2",
                           timeout=WAIT)
    msg = page.locator("[data-messages] [data-message=rejected]").first
    rid = msg.get_attribute("data-request")
    reason = api_move(daemon.url, session_of(page)["token"], rid)["reason"]
    assert "cannot start now" in reason and reason in msg.inner_text()
    assert drawn_state(page, "m6") == "idle"


def test_esc_cancels_a_selection(page, daemon):
    click_module(page, "m6")
    assert page.locator("[data-selected]").inner_text() == "m6"
    page.keyboard.press("Escape")
    assert page.locator("[data-selected]").inner_text() == "none"
    before = modules(daemon.url)["m6"]["at"]
    click_at(page, daemon.url, (600.0, 800.0))                 # no selection: the click sends nothing
    click_at(page, daemon.url, (600.0, 800.0))
    time.sleep(0.3)                                            # (a request, had one gone, would be in by now)
    token = session_of(page)["token"]
    assert httpx.get(f"{daemon.url}/v1/moves", headers={"Authorization": f"Bearer {token}"}).json()["moves"] == []
    assert page.locator("[data-own] [data-own-request]").count() == 0
    assert modules(daemon.url)["m6"]["at"] == before


def test_another_clients_moves_appear_live(page, daemon):
    with Client(daemon.url) as other:
        to = (600.0, 600.0)
        m = other.move("m3", to)
        wait_idle_at(page, daemon.url, "m3", to)
        log = page.evaluate("window.tetherDisplay.debug.stateLog")
        m3 = [s for mid, s in log if mid == "m3"]
        assert "moving" in m3 and m3[-1] == "idle"
        move_id = api_move(daemon.url, other.token, m.id)["move"]
        assert page.locator(f'#timeline [data-move="{move_id}"]').count() == 1


def test_ownership_queues_and_cancelling_ones_own_request(page, daemon):
    me = session_of(page)["id"]
    with Client(daemon.url) as other:
        got = other.move("m7", (980.0, 300.0), ["acquire"])
        assert other.wait(got.id).status == "done"
        page.wait_for_function('window.tetherDisplay.display.cell.modules.get("m7").owner !== null', timeout=WAIT)
        assert other.id[:5] in page.locator('[data-module="m7"]').text_content()    # its owner, on the platen
        click_module(page, "m7")
        click_at(page, daemon.url, (800.0, 300.0))          # another's module: the request waits
        own = page.locator("[data-own] [data-own-request]").first
        own.wait_for(timeout=WAIT)
        rid = own.get_attribute("data-own-request")
        page.wait_for_function(f'document.querySelector(\'[data-own-request="{rid}"]\').dataset.status === "queued"',
                               timeout=WAIT)
        queued = page.locator(f'[data-module-row="m7"] [data-queued="{rid}"]')
        queued.wait_for(timeout=WAIT)
        sync_api.expect(queued).to_contain_text("owned by", timeout=WAIT)
        sync_api.expect(queued).to_contain_text("you")
        sync_api.expect(own).to_contain_text("owned by", timeout=WAIT)
        page.locator(f'[data-own] [data-cancel="{rid}"]').click()
        page.wait_for_function(f'document.querySelector(\'[data-own-request="{rid}"]\').dataset.status === "cancelled"',
                               timeout=WAIT)
        assert api_move(daemon.url, session_of(page)["token"], rid)["status"] == "cancelled"
        page.locator(f'[data-module-row="m7"] [data-queued="{rid}"]').wait_for(state="detached", timeout=WAIT)
    page.wait_for_function('window.tetherDisplay.display.cell.modules.get("m7").owner === null', timeout=WAIT)

    # The page's own ownership: acquire (with notify), then release.
    for name in ("acquire", "notify"):
        page.locator(f'[data-attribute="{name}"]').click()
    click_module(page, "m5")
    to = click_at(page, daemon.url, (260.0, 330.0))
    wait_idle_at(page, daemon.url, "m5", to)
    page.wait_for_function(f'window.tetherDisplay.display.cell.modules.get("m5").owner === "{me}"', timeout=WAIT)
    assert "owner you" in page.locator('[data-module="m5"]').text_content()
    own = page.locator("[data-own] [data-own-request]").first
    page.wait_for_function("(() => { const e = document.querySelector('[data-own] [data-own-request]');"
                           " return e.dataset.status === 'done' && e.textContent.includes('notified'); })()",
                           timeout=WAIT)
    assert "notify · acquire" in own.inner_text()
    page.locator('[data-attribute="release"]').click()         # release un-picks acquire
    assert page.locator('[data-attribute="acquire"]').get_attribute("aria-pressed") == "false"
    click_module(page, "m5")
    to = click_at(page, daemon.url, (150.0, 450.0))
    wait_idle_at(page, daemon.url, "m5", to)
    page.wait_for_function('window.tetherDisplay.display.cell.modules.get("m5").owner === null', timeout=WAIT)
    assert "owner" not in page.locator('[data-module="m5"]').text_content()


# --- kinematics: the page's against the model's -----------------------------------------------

def test_the_pages_kinematics_agree_with_the_model(page):
    rng = random.Random(13)
    cases = []
    for k in range(300):
        pairs = rng.choice(PROFILES)
        n = rng.randint(1, 5)
        pts = [[round(rng.uniform(0, 1200), rng.choice([0, 1, 3, 12])), round(rng.uniform(0, 900), rng.choice([0, 1, 3, 12]))]
               for _ in range(n)]
        if n > 2 and rng.random() < 0.3:
            pts[1] = list(pts[0])                                # a zero-length segment
        if rng.random() < 0.2:
            pts = [[p[0], pts[0][1]] for p in pts]               # rectilinear pieces
        prof = Profile.from_pairs(pairs)
        total = path_time(prof, pts)
        times = [0.0, total, -0.25, total + 0.5, rng.uniform(0, total), rng.uniform(0, total), rng.uniform(0, total)]
        acc = 0.0
        for a, b in zip(pts, pts[1:]):                           # every via point, to the bit
            acc += prof.segment_time(math.hypot(b[0] - a[0], b[1] - a[1]))
            times.append(acc)
        times += [t * (1 - 1e-12) for t in times[-2:]]
        cases.append({"profile": pairs, "path": pts, "times": times,
                      "want": [list(position_at(prof, pts, t)) for t in times], "total": total})
    got = page.evaluate("""(cases) => {
      const k = window.tetherDisplay.kinematics;
      return cases.map((c) => { const p = new k.Profile(c.profile);
        return { total: k.pathTime(p, c.path), at: c.times.map((t) => k.positionAt(p, c.path, t)) }; });
    }""", cases)
    worst = 0.0
    for c, g in zip(cases, got):
        assert abs(g["total"] - c["total"]) <= 1e-9
        for want, have in zip(c["want"], g["at"]):
            worst = max(worst, abs(want[0] - have[0]), abs(want[1] - have[1]))
    assert worst <= 1e-6, worst


# --- banners and the connection ----------------------------------------------------------------

def test_an_incident_shows_a_banner(browser, tmp_path):
    """The real monitor stops the cell: a module of `tether sim` drifts off its place."""
    from tether.runtime.drivers.remote import ask
    sim = Simulator(tmp_path / "sim.sock")
    d = Daemon(tmp_path / "data", "--controller", str(sim.socket))
    try:
        page = open_page(browser, d.url)
        banner = page.locator("[data-incident]")
        assert banner.is_hidden()
        ask(sim.socket, "fault", module="m6", kind="drift", rate=[40.0, 0.0])
        banner.wait_for(state="visible", timeout=WAIT)
        text = banner.inner_text()
        assert "m6" in text and "tracking limit" in text and "stopped the cell" in text, text
        assert not page.errors, page.errors
        page.context.close()
    finally:
        if d.proc.poll() is None:
            d.stop()
        sim.stop()


def test_a_dropped_connection_is_noticed_and_resumed_with_since_missing_nothing(page, daemon):
    dbg = page.evaluate("window.tetherDisplay.debug")
    page.evaluate("window.tetherDisplay.drop(true)")         # closed, and kept closed for now
    notice = page.locator("[data-connection]")
    notice.wait_for(state="visible", timeout=WAIT)
    assert page.locator("[data-connection-state]").get_attribute("data-connection-state") == "down"
    last = page.evaluate("window.tetherDisplay.debug.lastSeq")
    with Client(daemon.url) as other:                          # meanwhile, the cell goes on
        home = modules(daemon.url)["m2"]["at"]
        to = (700.0, 250.0) if math.dist(home, (700.0, 250.0)) > 1 else (850.0, 200.0)
        assert other.wait(other.move("m2", to).id).status == "done"
        assert math.dist(centre(page, "m2"), to_pixel(page, daemon.url, home)) <= 1.5   # the page has not heard
        page.evaluate("window.tetherDisplay.release()")
        page.wait_for_function("window.tetherDisplay.debug.live", timeout=WAIT)
        notice.wait_for(state="hidden", timeout=WAIT)
        wait_idle_at(page, daemon.url, "m2", to)
    after = page.evaluate("window.tetherDisplay.debug")
    assert after["connects"] == dbg["connects"] + 1 and f"since={last}&" in after["urls"][-1]
    page.wait_for_function(f"window.tetherDisplay.debug.lastSeq === {state(daemon.url).raw['seq']}", timeout=WAIT)
    seqs = page.evaluate("window.tetherDisplay.debug.seqs")
    assert seqs == list(range(seqs[0], seqs[-1] + 1)) and seqs[-1] > last   # no gap, no repeat
    assert not after.get("gaps")

    # Closed by the daemon's side of things (here: by the page, not held): it comes back by itself.
    page.evaluate("window.tetherDisplay.drop()")
    page.wait_for_function(f"window.tetherDisplay.debug.connects === {after['connects'] + 1}"
                           " && window.tetherDisplay.debug.live", timeout=WAIT)

    # A token the daemon refuses (the session ended): the page opens a new session and goes on.
    old = session_of(page)
    r = httpx.delete(f"{daemon.url}/v1/sessions/{old['id']}", headers={"Authorization": f"Bearer {old['token']}"})
    assert r.status_code == 200
    page.evaluate("window.tetherDisplay.drop()")
    page.wait_for_function(f"window.tetherDisplay.session && window.tetherDisplay.session.id !== '{old['id']}'"
                           " && window.tetherDisplay.debug.live",
                           timeout=WAIT)
    assert page.locator("[data-session]").inner_text() == session_of(page)["id"]
    click_module(page, "m2")
    to = click_at(page, daemon.url, (700.0, 330.0))
    wait_idle_at(page, daemon.url, "m2", to)
    seqs = page.evaluate("window.tetherDisplay.debug.seqs")
    assert seqs == list(range(seqs[0], seqs[-1] + 1))


def test_a_busy_cell_and_its_screenshot(page, daemon):
    """Several modules moving at once, some displaced, one request waiting: the picture in docs/."""
    with Client(daemon.url) as other:
        now = modules(daemon.url)
        plan = [("m1", (900.0, 450.0)), ("m4", (450.0, 600.0)), ("m3", (850.0, 700.0)), ("m6", (400.0, 250.0)),
                ("m8", (1050.0, 750.0)), ("m2", (300.0, 150.0))]
        plan = [(mid, to) for mid, to in plan if math.dist(now[mid]["at"], to) > 1]
        page.locator('[data-attribute="notify"]').click()         # and one of the page's own
        click_module(page, "m7")
        click_at(page, daemon.url, (1050.0, 400.0) if math.dist(now["m7"]["at"], (1050.0, 400.0)) > 1 else (1000.0, 300.0))
        sent = [other.move(mid, to) for mid, to in plan]
        page.wait_for_function("document.querySelectorAll('[data-module][data-state=moving]').length >= 3",
                               timeout=WAIT)
        page.wait_for_timeout(350)    # a moment into the motions: paths half travelled
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "display.png"), full_page=True)
        if os.environ.get("TETHER_DOCS_SCREENSHOT"):                # the README's picture, when asked for
            page.screenshot(path=str(ROOT / "docs" / "display.png"), full_page=True)
        quiet = "(() => { const m = window.tetherDisplay.display.cell.modules;" \
                " return [...m.values()].every((x) => !x.move); })()"
        page.wait_for_function(quiet, timeout=30_000)            # nothing moving or committed any more
        for mid, st in modules(daemon.url).items():             # and the page draws each where the daemon says
            wait_idle_at(page, daemon.url, mid, st["at"]) if st["state"] == "idle" else None
        assert all(m.final or m.status == "queued" for m in (other.get(x.id) for x in sent))
    assert (ARTIFACTS / "display.png").stat().st_size > 10_000


def test_a_daemon_restart_is_survived(browser, tmp_path):
    d = Daemon(tmp_path / "data")
    try:
        page = open_page(browser, d.url)
        sid = session_of(page)["id"]
        d.stop()                                                 # SIGTERM: the sockets close with 1001
        page.locator("[data-connection]").wait_for(state="visible", timeout=WAIT)
        assert "shutting down" in page.locator("[data-connection]").inner_text()
        d.start()                                                # the same port and journal
        page.wait_for_function("window.tetherDisplay.debug.live", timeout=WAIT)
        page.locator("[data-connection]").wait_for(state="hidden", timeout=WAIT)
        assert session_of(page)["id"] == sid                     # the journal kept the session
        click_module(page, "m1")
        to = click_at(page, d.url, (500.0, 330.0))
        wait_idle_at(page, d.url, "m1", to)
        assert not page.errors, page.errors
        page.context.close()
    finally:
        if d.proc.poll() is None:
            d.stop()
