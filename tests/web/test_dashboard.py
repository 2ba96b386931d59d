"""The dashboard in a real browser (Debian's chromium + chromedriver through python3-selenium)
against a real coordinator with real workers on a loopback DDS domain, or `perch serve`.

    test_dashboard.py live|hover|compare|serve

live: the page loads without console errors and its cells appear and change colour (read
back from the canvas pixels) as the sweep fills. hover: the tooltip of known cells shows the
k/n and interval of envelope.csv (written by `perch envelope ID --out`, not by the page).
compare: two sweeps side by side, the gained/lost counts equal to those computed here from
the two envelope.csv files. serve: `perch serve DIR DIR` (read-only, no coordinator) shows
`perch run`'s envelopes with the right k/n and refuses submits. adaptive: an adaptive
envelope's refined points through `perch serve`, at their size and colour, hover k/n. feed:
the sweep list and workers arrive by /api/v1/events, nothing polled. Each case saves screenshots in
$PERCH_TEST_OUTPUT (default: the build's test-output/web)."""

import csv
import json
import os
import re
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "service"))
from api_client import request, wait_api  # noqa: E402
from harness import Cluster, Failure, check  # noqa: E402

from selenium import webdriver  # noqa: E402
from selenium.webdriver.chrome.options import Options  # noqa: E402
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.action_chains import ActionChains  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402


def sweep_text(src, name, samples, replace=()):
    text = open(os.path.join(src, "client/examples/vertical-wall.yaml")).read()
    text = text.replace("name: vertical-wall", f"name: {name}")
    text = re.sub(r"samples_per_cell: \d+", f"samples_per_cell: {samples}", text)
    for a, b in replace:
        check(a in text, f"{a} not in the example sweep")
        text = text.replace(a, b)
    return text


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


class Browser:
    def __init__(self, tmp, out_dir, case):
        self.out_dir, self.case = out_dir, case
        opts = Options()
        opts.binary_location = "/usr/bin/chromium"
        for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--no-proxy-server",
                    "--window-size=1500,1150", "--disable-dev-shm-usage",
                    f"--user-data-dir={tmp}/chromium-profile"):
            opts.add_argument(arg)
        opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
        self.driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=opts)
        self.driver.set_script_timeout(30)

    def js(self, script, *args):
        return self.driver.execute_script(script, *args)

    def open(self, url):
        self.driver.get(url)
        self.wait("the page is ready", "return window.perch && (window.perch.ready || window.perch.error)")
        err = self.js("return window.perch.error")
        check(not err, f"page error: {err}")

    def wait(self, what, script, timeout=60):
        end = time.time() + timeout
        while time.time() < end:
            v = self.js(script)
            if v:
                return v
            time.sleep(0.1)
        raise Failure(f"browser: timed out waiting for {what}")

    def console_errors(self):
        return [e for e in self.driver.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]

    def screenshot(self, name):
        path = os.path.join(self.out_dir, f"{self.case}-{name}.png")
        self.driver.save_screenshot(path)
        print(f"     screenshot {path}")
        return path

    def pixel(self, view, cell):
        """The canvas colour [r, g, b] at the centre of `cell` of view `view`."""
        return self.js("""
            const v = window.perch.views[arguments[0]], c = v.cellCenter(arguments[1]);
            const canvas = v.panels[c.panel].canvas, b = canvas.getBoundingClientRect();
            const dpr = v.panels[c.panel].dpr;
            const d = canvas.getContext('2d').getImageData(Math.floor((c.x - b.left) * dpr),
                                                           Math.floor((c.y - b.top) * dpr), 1, 1).data;
            return [d[0], d[1], d[2]];""", view, cell)

    def hover(self, view, cell):
        """Moves the mouse over a cell; returns the tooltip's text."""
        self.js("const v = window.perch.views[arguments[0]], c = v.cellCenter(arguments[1]);"
                "v.panels[c.panel].canvas.scrollIntoView({block: 'center'})", view, cell)
        c = self.js("return window.perch.views[arguments[0]].cellCenter(arguments[1])", view, cell)
        canvas = self.driver.find_elements(
            By.CSS_SELECTOR, f".sweep:nth-of-type({view + 1}) canvas")[c["panel"]]
        rect = self.js("const b = arguments[0].getBoundingClientRect(); return [b.left, b.top, b.width, b.height]",
                       canvas)
        dx = c["x"] - (rect[0] + rect[2] / 2)
        dy = c["y"] - (rect[1] + rect[3] / 2)
        ActionChains(self.driver).move_to_element_with_offset(canvas, int(round(dx)), int(round(dy))).perform()
        self.wait("the tooltip", "const t = document.getElementById('tooltip'); return t.style.display === 'block' && "
                  f"t.dataset.cell === '{cell}'", timeout=10)
        return self.driver.find_element(By.ID, "tooltip").text

    def hover_point(self, view, i):
        """Moves the mouse over refined point `i`; returns the tooltip's text."""
        self.js("const v = window.perch.views[arguments[0]], c = v.refinedCenter(arguments[1]);"
                "v.panels[c.panel].canvas.scrollIntoView({block: 'center'})", view, i)
        c = self.js("return window.perch.views[arguments[0]].refinedCenter(arguments[1])", view, i)
        canvas = self.driver.find_elements(
            By.CSS_SELECTOR, f".sweep:nth-of-type({view + 1}) canvas")[c["panel"]]
        rect = self.js("const b = arguments[0].getBoundingClientRect(); return [b.left, b.top, b.width, b.height]",
                       canvas)
        ActionChains(self.driver).move_to_element_with_offset(
            canvas, int(round(c["x"] - (rect[0] + rect[2] / 2))),
            int(round(c["y"] - (rect[1] + rect[3] / 2)))).perform()
        self.wait("the tooltip", "const t = document.getElementById('tooltip'); return t.style.display === 'block' && "
                  f"t.dataset.cell === 'r{i}'", timeout=10)
        return self.driver.find_element(By.ID, "tooltip").text

    def quit(self):
        self.driver.quit()


def check_tooltip(text, row):
    m = re.search(r"k/n = (\d+)/(\d+)", text)
    check(m, f"no k/n in the tooltip: {text!r}")
    check((int(m.group(1)), int(m.group(2))) == (int(row["k"]), int(row["n"])),
          f"tooltip {m.group(0)} but envelope.csv says {row['k']}/{row['n']} (cell {row['cell']})")
    # The tooltip rounds the interval to 3 decimals, envelope.csv writes 6: equal to within
    # the tooltip's rounding (plus the CSV's).
    w = re.search(r"95% Wilson \[([\d.]+), ([\d.]+)\]", text)
    check(w, f"no interval in the tooltip: {text!r}")
    lo, hi = float(row["wilson_lo"]), float(row["wilson_hi"])
    check(abs(float(w.group(1)) - lo) <= 0.0005 + 1e-6 and abs(float(w.group(2)) - hi) <= 0.0005 + 1e-6,
          f"interval: {w.group(0)} vs envelope.csv {lo}, {hi}")
    dom = row["dominant_failure"] or "none"
    check(f"dominant failure: {dom}" in text, f"dominant failure: {text!r} vs {dom}")


def pick_cells(rows):
    """A few telling cells: uncertain ones (0 < k < n), an all-success and an all-failure one."""
    mixed = [r for r in rows if 0 < int(r["k"]) < int(r["n"])]
    full = [r for r in rows if int(r["n"]) > 0 and r["k"] == r["n"]]
    none = [r for r in rows if int(r["n"]) > 0 and int(r["k"]) == 0]
    chosen = mixed[:2] + full[:1] + none[:1]
    check(len(chosen) >= 3, "the sweep has too few kinds of cells to check")
    return chosen


class Coordinated:
    """A coordinator with its API and `workers` single-thread workers w1, w2, ..."""

    def __init__(self, c, workers):
        self.c = c
        self.port = 20000 + c.domain
        c.start_coordinator(args=["--api-port", str(self.port)])
        wait_api(self.port)
        for i in range(workers):
            c.start_worker(f"w{i + 1}")
        c.wait_workers(workers)
        token = open(c.db + ".api-token").read().strip()
        self.auth = {"Authorization": f"Bearer {token}", "Content-Type": "application/yaml"}
        self.url = f"http://127.0.0.1:{self.port}/"

    def submit(self, text):
        r = request(self.port, "POST", "/api/v1/sweeps", text, self.auth)
        check(r.status == 201, f"submit: {r.status} {r.body}")
        return r.json()["sweep_id"]


def case_live(c, browser):
    co = Coordinated(c, 1)
    sid = co.submit(sweep_text(c.src, "live-fill", 600))
    browser.open(co.url + f"#sweep={sid}")
    check(browser.js("return window.perch.views.length") == 1, "one view")
    first = browser.js("return window.perch.views[0].cells.size")
    state = browser.js("return document.querySelector('.status').dataset.state")
    check(state == "running", f"the sweep is {state} already; make it larger")
    # A cell that has not run yet: hatched now, coloured later.
    later = browser.js("""const v = window.perch.views[0];
        for (let i = 755; i >= 0; --i) if (v.colourOf(i) === 'not_run') return i; return -1;""")
    check(later >= 0, "every cell ran before the page looked")
    before = browser.pixel(0, later)
    browser.wait("more cells", f"return window.perch.views[0].cells.size > {first} + 50", timeout=120)
    browser.screenshot("filling")
    mid = browser.js("return window.perch.views[0].cells.size")
    browser.wait("the end", "return window.perch.views[0].ended", timeout=300)
    time.sleep(0.3)  # the last frame
    browser.screenshot("complete")
    total = browser.js("return window.perch.views[0].cells.size")
    check(total == 756, f"{total} cells on the page at the end")
    colour = browser.js(f"return window.perch.views[0].colourOf({later})")
    after = browser.pixel(0, later)
    check(colour != "not_run" and after != before,
          f"cell {later}: {colour}, pixel {before} -> {after}")
    expected = browser.js(f"""const c = window.perch.views[0].cells.get({later});
        return [dominant(c), strength(c.p_hat)]""")
    rgb = browser.js(f"return COLOURS['{expected[0]}']")
    want = [round(255 * (1 - expected[1] * (1 - x))) for x in rgb]
    check(all(abs(a - b) <= 3 for a, b in zip(after, want)),
          f"cell {later} drawn {after}, expected {want} ({expected[0]})")
    state = browser.js("return document.querySelector('.status').dataset.state")
    check(state == "complete", f"status shows {state}")
    print(f"ok   cells filled live: {first} at load, {mid} mid-sweep, {total} at the end; cell "
          f"{later} went from hatched {before} to {expected[0]} {after}")
    workers = browser.driver.find_element(By.ID, "workers").text
    check("w1@" in workers, f"worker panel: {workers!r}")
    errors = browser.console_errors()
    check(not errors, f"console errors: {errors}")
    print("ok   no console errors; worker panel lists w1")


def case_hover(c, browser):
    co = Coordinated(c, 2)
    # A name with markup: shown as text, never run as HTML.
    sid = co.submit(sweep_text(c.src, "'hover <img src=x onerror=\"window.pwned=1\">'", 40))
    check(c.watch(sid).returncode == 0, "sweep did not complete")
    out = c.envelope(sid, os.path.join(c.tmp, "env"))
    rows = read_csv(os.path.join(out, "envelope.csv"))
    browser.open(co.url + f"#sweep={sid}")
    browser.wait("every cell", "return window.perch.views[0].ended && window.perch.views[0].cells.size === 756")
    for row in pick_cells(rows):
        text = browser.hover(0, int(row["cell"]))
        check_tooltip(text, row)
        check(text.startswith('hover <img src=x onerror="window.pwned=1"> cell ' + row["cell"]),
              f"tooltip title: {text!r}")
        check(not browser.js("return window.pwned"), "the sweep's name ran as HTML")
        print(f"ok   cell {row['cell']} (v_n {float(row['normal_velocity_m_s']):.2f}, v_t "
              f"{float(row['tangential_velocity_m_s']):.2f}): tooltip k/n {row['k']}/{row['n']} "
              "as envelope.csv")
    browser.screenshot("tooltip")
    errors = browser.console_errors()
    check(not errors, f"console errors: {errors}")


def gained_lost(base_rows, new_rows):
    key = lambda r: (r["configuration"], r["surface_angle_deg"], r["pitch_deg"],
                     r["normal_velocity_m_s"], r["tangential_velocity_m_s"])
    base = {key(r): float(r["p_hat"]) >= 0.5 for r in base_rows if int(r["n"]) > 0}
    gained = lost = 0
    for r in new_rows:
        if int(r["n"]) == 0 or key(r) not in base:
            continue
        s = float(r["p_hat"]) >= 0.5
        gained += s and not base[key(r)]
        lost += (not s) and base[key(r)]
    return gained, lost


def case_compare(c, browser):
    co = Coordinated(c, 2)
    a = co.submit(sweep_text(c.src, "base-foam", 30))
    b = co.submit(sweep_text(c.src, "double-foam", 30, [("median: 2.1", "median: 4.2")]))
    for sid in (a, b):
        check(c.watch(sid).returncode == 0, f"{sid} did not complete")
    rows_a = read_csv(os.path.join(c.envelope(a, os.path.join(c.tmp, "a")), "envelope.csv"))
    rows_b = read_csv(os.path.join(c.envelope(b, os.path.join(c.tmp, "b")), "envelope.csv"))
    gained, lost = gained_lost(rows_a, rows_b)
    check(gained + lost > 0, "the two designs do not differ; the test would prove nothing")
    browser.open(co.url + f"#sweep={a}&compare={b}")
    browser.wait("both sweeps complete", "return window.perch.views.length === 2 && "
                 "window.perch.views.every(v => v.ended && v.cells.size === 756)")
    time.sleep(0.3)
    summary = browser.js("return window.perch.views[1].summaryEl.textContent")
    want = f"vertical: {gained} cells gained, {lost} lost against {a}"
    check(summary == want, f"compare summary {summary!r}, expected {want!r}")
    browser.screenshot("side-by-side")
    names = browser.js("return [...document.querySelectorAll('.sweep h2')].map(h => h.textContent)")
    check(len(names) == 2 and "base-foam" in names[0] and "double-foam" in names[1], f"{names}")
    row = pick_cells(rows_b)[0]
    check_tooltip(browser.hover(1, int(row["cell"])), row)
    errors = browser.console_errors()
    check(not errors, f"console errors: {errors}")
    print(f"ok   compare {a} -> {b}: {gained} gained, {lost} lost, as computed from the two "
          "envelope.csv files; the right-hand tooltip matches its envelope.csv")


def case_serve(c, browser):
    d1, d2 = os.path.join(c.tmp, "wall"), os.path.join(c.tmp, "foam")
    c.run_embedded(c.write_sweep("wall.yaml", sweep_text(c.src, "serve-wall", 10)), d1)
    c.run_embedded(c.write_sweep("foam.yaml", sweep_text(c.src, "serve-foam", 10,
                                                         [("median: 2.1", "median: 4.2")])), d2)
    serve = c.start("serve", [f"{c.bin}/perch", "serve", d1, d2, "--port", "0"])
    line = c.wait_until("perch serve's address", lambda: re.search(
        r"http://127\.0\.0\.1:(\d+)/", open(serve.log_path).read()), timeout=20)
    port = int(line.group(1))
    info = request(port, "GET", "/api/v1").json()
    check(info["read_only"] and info["source"] == "directories", f"{info}")
    listed = [s["sweep_id"] for s in request(port, "GET", "/api/v1/sweeps").json()["sweeps"]]
    check(listed == ["wall", "foam"], f"sweeps {listed}")
    r = request(port, "POST", "/api/v1/sweeps", "name: x\n", {"Content-Type": "application/yaml"})
    check(r.status == 405 and "read-only" in r.json()["error"], f"submit on serve: {r.status}")
    r = request(port, "POST", "/api/v1/sweeps/wall/cancel", "")
    check(r.status == 405, f"cancel on serve: {r.status}")
    for name in ("envelope.csv", "envelope.png", "envelope.json"):
        body = request(port, "GET", f"/api/v1/sweeps/wall/{name}").body
        check(body == open(os.path.join(d1, name), "rb").read(), f"{name} is not the file's bytes")
    print("ok   perch serve: read-only API (405 on submit and cancel), files served as written")
    rows = read_csv(os.path.join(d1, "envelope.csv"))
    browser.open(f"http://127.0.0.1:{port}/#sweep=wall")
    browser.wait("every cell", "return window.perch.views[0].ended && window.perch.views[0].cells.size === 756")
    source = browser.driver.find_element(By.ID, "source").text
    check("read-only" in source, f"source {source!r}")
    for row in pick_cells(rows)[:3]:
        check_tooltip(browser.hover(0, int(row["cell"])), row)
    browser.screenshot("wall")
    # The picker switches to the other directory.
    browser.js("const p = document.getElementById('pick'); p.value = 'foam'; p.dispatchEvent(new Event('change'))")
    browser.wait("the foam sweep", "return window.perch.ready && window.perch.views[0].id === 'foam' && "
                 "window.perch.views[0].ended")
    rows2 = read_csv(os.path.join(d2, "envelope.csv"))
    row = pick_cells(rows2)[0]
    check_tooltip(browser.hover(0, int(row["cell"])), row)
    browser.screenshot("foam")
    errors = browser.console_errors()
    check(not errors, f"console errors: {errors}")
    print("ok   perch serve page: both directories, tooltips match their envelope.csv, no "
          "console errors")


ADAPTIVE = """extends: $SRC/client/examples/vertical-wall.yaml
name: serve-adaptive
normal_velocity: {min: 0.4, max: 3.4, count: 11}
tangential_velocity: {min: 0.0, max: 1.0, count: 5}
adaptive: {levels: [0.5], min_samples: 10, max_samples: 60, depth: 2}
"""


def case_adaptive(c, browser):
    """An adaptive sweep's refined points (envelope.json's adaptive.refined) through `perch
    serve`: every one drawn at its own size (the grid spacing halved per level of depth)
    in its outcome's colour, and hover shows its k/n."""
    d = os.path.join(c.tmp, "adaptive")
    c.run_embedded(c.write_sweep("adaptive.yaml", ADAPTIVE), d)
    doc = json.load(open(os.path.join(d, "envelope.json")))
    refined = doc["adaptive"]["refined"]
    check(len(refined) >= 4 and {r["depth"] for r in refined} == {1, 2},
          f"the sweep refined {len(refined)} points at depths "
          f"{sorted({r['depth'] for r in refined})}; the test needs both levels")
    serve = c.start("serve", [f"{c.bin}/perch", "serve", d, "--port", "0"])
    line = c.wait_until("perch serve's address", lambda: re.search(
        r"http://127\.0\.0\.1:(\d+)/", open(serve.log_path).read()), timeout=20)
    port = int(line.group(1))
    browser.open(f"http://127.0.0.1:{port}/#sweep=adaptive")
    browser.wait("every cell", "return window.perch.views[0].ended && "
                 f"window.perch.views[0].cells.size === {len(doc['cells'])}")
    time.sleep(0.3)
    check(browser.js("return window.perch.views[0].refined.length") == len(refined),
          "refined points on the page differ from envelope.json's")
    cell_w = browser.js("return window.perch.views[0].panels[0].cw")
    # The finest points are drawn on top: check the last point of each depth whose centre no
    # finer point covers, its size, colour and tooltip.
    checked = 0
    for depth in (1, 2):
        for i in reversed(range(len(refined))):
            r = refined[i]
            if r["depth"] != depth or r["n"] == 0:
                continue
            centre = browser.js(f"return window.perch.views[0].refinedCenter({i})")
            covered = browser.js(f"""const v = window.perch.views[0], p = v.panels[0];
                const c = v.refinedCenter({i}), b = p.canvas.getBoundingClientRect();
                const hit = v.refinedAt(p, c.x - b.left, c.y - b.top); return hit ? hit.i : -1""")
            if covered != i:
                continue
            want_w = cell_w * 0.5 ** depth
            check(abs(centre["w"] - want_w) < 1e-6, f"refined point {i} (depth {depth}) drawn "
                  f"{centre['w']} px wide, expected {want_w} (a grid cell is {cell_w})")
            pixel = browser.js("""const v = window.perch.views[0], c = v.refinedCenter(arguments[0]);
                const p = v.panels[c.panel], b = p.canvas.getBoundingClientRect();
                const d = p.canvas.getContext('2d').getImageData(Math.floor((c.x - b.left) * p.dpr),
                    Math.floor((c.y - b.top) * p.dpr), 1, 1).data; return [d[0], d[1], d[2]];""", i)
            dom = "success" if r["p_hat"] >= 0.5 or not r["dominant_failure"] else r["dominant_failure"]
            strength = 0.25 + 0.75 * min(1, abs(2 * r["p_hat"] - 1))
            rgb = browser.js(f"return COLOURS['{dom}']")
            want = [round(255 * (1 - strength * (1 - x))) for x in rgb]
            check(all(abs(a - b) <= 3 for a, b in zip(pixel, want)),
                  f"refined point {i} drawn {pixel}, expected {want} ({dom}, p {r['p_hat']})")
            text = browser.hover_point(0, i)
            m = re.search(r"k/n = (\d+)/(\d+)", text)
            check(m and (int(m.group(1)), int(m.group(2))) == (r["k"], r["n"]),
                  f"refined point {i}: tooltip {text!r}, envelope.json says {r['k']}/{r['n']}")
            check(f"depth {depth}" in text and "valid interval" in text, f"tooltip {text!r}")
            print(f"ok   refined point {i} (depth {depth}, v_n {r['normal_velocity']:.3f}, v_t "
                  f"{r['tangential_velocity']:.3f}): {centre['w']:.1f} px wide, {dom}, tooltip "
                  f"k/n {r['k']}/{r['n']} as envelope.json")
            checked += 1
            break
    check(checked == 2, "no uncovered refined point of each depth to check")
    browser.screenshot("refined")
    errors = browser.console_errors()
    check(not errors, f"console errors: {errors}")
    print(f"ok   {len(refined)} refined points drawn over the {len(doc['cells'])}-cell grid")


def case_feed(c, browser):
    """The sweep list and the workers come by /api/v1/events (nothing polled): a sweep
    submitted after the page loaded appears in the picker and its state changes to
    complete there, workers appear and leave, and the page fetches neither /api/v1/sweeps
    nor /api/v1/workers."""
    co = Coordinated(c, 1)
    first = co.submit(sweep_text(c.src, "feed-first", 4))
    check(c.watch(first).returncode == 0, "sweep did not complete")
    browser.open(co.url + f"#sweep={first}")
    browser.wait("the worker", "return document.getElementById('workers').textContent.includes('w1@')")
    second = co.submit(sweep_text(c.src, "feed-second", 60))
    browser.wait("the new sweep in the picker", "return [...document.getElementById('pick').options]"
                 f".some(o => o.value === '{second}' && o.textContent.includes('running'))", timeout=30)
    browser.screenshot("running")
    c.start_worker("w2")
    browser.wait("the second worker", "return document.getElementById('workers').textContent.includes('w2@')",
                 timeout=30)
    browser.wait("the new sweep complete in the picker", "return [...document.getElementById('pick').options]"
                 f".some(o => o.value === '{second}' && o.textContent.includes('complete 100%'))", timeout=300)
    browser.screenshot("complete")
    fetched = browser.js("""return performance.getEntriesByType('resource').map(e => new URL(e.name).pathname)
        .filter(p => p === '/api/v1/sweeps' || p === '/api/v1/workers')""")
    check(not fetched, f"the page polled: {fetched}")
    feed = browser.js("return window.perch.feed")
    check(feed["sweeps"] >= 2 and feed["workers"] >= 2, f"feed events {feed}")
    errors = browser.console_errors()
    check(not errors, f"console errors: {errors}")
    print(f"ok   sweep list and workers by /api/v1/events ({feed['sweeps']} sweeps events, "
          f"{feed['workers']} workers events), no request to /api/v1/sweeps or /api/v1/workers")


CASES = {"live": (case_live, 82), "hover": (case_hover, 83), "compare": (case_compare, 84),
         "serve": (case_serve, 85), "adaptive": (case_adaptive, 86), "feed": (case_feed, 87)}


def run(case):
    fn, domain = CASES[case]
    c = Cluster(f"web-{case}", domain)
    out_dir = os.environ.get("PERCH_TEST_OUTPUT") or os.path.join(c.tmp, "screenshots")
    os.makedirs(out_dir, exist_ok=True)
    for old in os.listdir(out_dir):  # this case's screenshots of an earlier run
        if old.startswith(case + "-") and old.endswith(".png"):
            os.remove(os.path.join(out_dir, old))
    browser = None
    ok = False
    try:
        browser = Browser(c.tmp, out_dir, case)
        fn(c, browser)
        ok = True
    except Exception as e:  # noqa: BLE001 - every failure with the logs and a screenshot
        print(f"FAIL web-{case}: {e}", file=sys.stderr)
        import traceback
        traceback.print_exc()
        if browser:
            try:
                browser.screenshot("failure")
                for entry in browser.driver.get_log("browser"):
                    print("console:", entry, file=sys.stderr)
            except Exception:  # noqa: BLE001
                pass
        c.dump_logs()
    finally:
        if browser:
            browser.quit()
        c.stop_all()
        if ok:
            subprocess.run(["rm", "-rf", c.tmp])
    print(f"{'PASS' if ok else 'FAIL'} web-{case}")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    run(sys.argv[1])
