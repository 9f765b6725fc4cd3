"""The dashboard in a real browser (Debian's Chromium, headless, through ChromeDriver), against
a running service:

    check_dashboard.py BASE_URL SCREENSHOT.png

1. loads `/` and runs the preloaded worked instance's co-design: the table shows the certified
   optimum 1.502328 (mathematics section 8);
1b. saves it as a scenario, co-designs lambda_bar 0.8 and saves that, compares the two side by
   side (costs, levels, policies), loads the first back and opens a scenario from a file;
2. picks the sweep's parameter from the spec's names (`P(r1 | r1, s1, H)`, with its complement)
   and runs a 5-point sweep (exact and lp): the table has 5 rows and the SVG chart 5 points per
   series, and the sweep was computed once: one `POST /v1/jobs` and no other computing POST
   (counted by `/metrics`), its chart and CSV fetched from the job's result;
2b. runs a 10,000-point sweep as a job: its progress bar moves, and Cancel stops it (the job
   ends `cancelled` with points left undone, and the page says so);
3. submits a spec with a channel row summing to 0.9: the page shows the server's problem,
   naming that row;
3b. co-designs the worked instance at lambda_bar 0.64 (lp): infeasible, and the page says the
   smallest level any policy reaches, to 1/4096 of (0.64, 1), checked against the service;
4. loads the three-loop floor in the Floor tab and co-designs it: one row per loop, each
   certified, and the floor's optimum 1.328817 (mathematics section 13);
5. on the worked instance again: the Trade-off tab without a plant says so before sending;
   "Add the batch reactor plant" sets the method the almost-sure design takes (lp), and the
   co-design then answers (cost 1.404810 at 10 ms, mathematics section 9);
5b. runs the trade-off on that spec, as a job: a row per interval (17) and its chart;
5c. simulates that co-design's policy at 10 ms: 1000 runs, none diverged, and the envelope;
6. estimates the channel from the example link log in the Estimate tab: every entry's posterior
   mean and credible interval as `/v1/channels/estimate` answers them, then "Use the estimate in
   the spec" and a co-design on it, whose cost is the service's for that channel;
7. opens Swagger UI at `/docs` (no redirect): it renders the document, one block per
   operation, with its Authorize button for the bearer tokens;
8. saves a screenshot of the sweep (taken after step 2);
9. finds no console error but the 422 the refused row asked for.

At each state (the co-design, the sweep, the cancelled long sweep, the refused row, the floor,
the estimate) axe-core (tests/browser/axe, pinned) audits the page: no serious or critical
violation; and the state is saved as a screenshot at a desktop's 1400 x 1100 and a phone's
390 x 844 (`STATE-desktop.png`, `STATE-phone.png` beside SCREENSHOT.png).
"""

import json
import os
import sys
import tempfile
import urllib.request

from selenium import webdriver
from selenium.webdriver.chrome.options import Options
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.webdriver.support import expected_conditions as ec
from selenium.webdriver.support.ui import Select, WebDriverWait

base, screenshot = sys.argv[1], sys.argv[2]

options = Options()
options.binary_location = "/usr/bin/chromium"
for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
            "--window-size=1400,1100"):
    options.add_argument(arg)
driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=options)
driver.set_script_timeout(60)
wait = WebDriverWait(driver, 30)
shots = os.path.dirname(screenshot)
here = os.path.dirname(os.path.abspath(__file__))
with open(os.path.join(here, "axe", "node_modules", "axe-core", "axe.min.js")) as f:
    AXE = f.read()


def audit(state):
    """axe-core on the page as it stands: no serious or critical violation; then the state's
    screenshots at both sizes."""
    driver.execute_script(AXE)
    found = driver.execute_async_script("""
        const done = arguments[arguments.length - 1];
        axe.run(document, { resultTypes: ["violations"] })
          .then((r) => done(r.violations.map((v) => ({ id: v.id, impact: v.impact, help: v.help,
            nodes: v.nodes.map((n) => n.target.join(" ")).slice(0, 5) }))))
          .catch((e) => done({ error: String(e) }));
    """)
    assert isinstance(found, list), found
    bad = [v for v in found if v["impact"] in ("serious", "critical")]
    assert not bad, f"{state}: accessibility violations {bad}"
    minor = sorted({v["id"] for v in found})
    driver.save_screenshot(os.path.join(shots, f"{state}-desktop.png"))
    # On a phone the panels stack: the answer is below the spec, so the shot starts at it.
    driver.set_window_size(390, 844)
    driver.execute_script("document.getElementById('run').scrollIntoView()")
    driver.save_screenshot(os.path.join(shots, f"{state}-phone.png"))
    driver.execute_script("window.scrollTo(0, 0)")
    driver.set_window_size(1400, 1100)
    print(f"  {state}: axe-core finds no serious or critical violation" + (f" (minor: {minor})" if minor else ""))


def run_and_wait():
    driver.find_element(By.ID, "run").click()
    wait.until(lambda d: d.find_element(By.ID, "run").is_enabled()
               and not d.find_element(By.ID, "status").text.startswith("running"))
    return driver.find_element(By.ID, "status").text


def post(path, body, content_type):
    data = body if isinstance(body, bytes) else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, headers={"content-type": content_type})
    with urllib.request.urlopen(req, timeout=60) as res:
        return json.load(res)


def posts():
    """`POST` requests answered so far, by route (from `/metrics`)."""
    counts = {}
    with urllib.request.urlopen(base + "/metrics", timeout=10) as res:
        for line in res.read().decode().splitlines():
            if line.startswith("sdmc_http_requests_total{") and 'method="POST"' in line:
                route = line.split('route="', 1)[1].split('"', 1)[0]
                counts[route] = counts.get(route, 0) + int(float(line.rsplit(" ", 1)[1]))
    return counts


def table_rows():
    return driver.find_elements(By.CSS_SELECTOR, "#result-table tr")


def cell(label):
    for row in table_rows():
        cells = row.find_elements(By.TAG_NAME, "td")
        if cells and cells[0].text == label:
            return cells[1].text
    raise AssertionError(f"no row {label!r} in the result table")


try:
    driver.get(base + "/")
    wait.until(lambda d: d.find_element(By.ID, "spec").get_attribute("value").startswith("{"))
    assert "sdmc-codesign" in driver.title, driver.title

    # 1. The preloaded co-design.
    status = run_and_wait()
    assert status.startswith("done"), status
    assert cell("status") == "optimal", cell("status")
    assert cell("cost") == "1.502328", cell("cost")
    print("co-design: optimal, cost", cell("cost"))
    audit("codesign")

    # 1b. Scenarios: the worked co-design saved, another level co-designed and saved, the two
    # compared, the first loaded back, and a scenario opened from a file.
    def save_as(label):
        name = driver.find_element(By.ID, "sc-name")
        name.clear()
        name.send_keys(label)
        driver.find_element(By.ID, "sc-save").click()
        return driver.find_element(By.ID, "status").text

    assert save_as("worked") == 'saved "worked" with its co-design'
    spec = driver.find_element(By.ID, "spec")
    doc = json.loads(spec.get_attribute("value"))
    doc["stability"]["lambda_bar"] = 0.8
    driver.execute_script("arguments[0].value = arguments[1];", spec, json.dumps(doc, indent=2))
    assert save_as("unrun") == 'saved "unrun" (no co-design of this spec yet)'
    status = run_and_wait()
    assert status.startswith("done"), status
    cost_08 = cell("cost")
    doc["method"] = "exact"
    alone = post("/v1/codesign", doc, "application/json")
    assert abs(float(cost_08) - alone["cost"]) <= 1e-6 * alone["cost"], (cost_08, alone["cost"])
    assert save_as("level 0.8") == 'saved "level 0.8" with its co-design'
    Select(driver.find_element(By.ID, "sc-list")).select_by_value("worked")
    Select(driver.find_element(By.ID, "sc-other")).select_by_value("level 0.8")
    driver.find_element(By.ID, "sc-compare").click()
    compared = {}
    for row in driver.find_elements(By.CSS_SELECTOR, "#compare-table tr")[1:]:
        cells = [c.text for c in row.find_elements(By.TAG_NAME, "td")]
        compared[cells[0]] = cells[1:]
    assert compared["cost"] == ["1.502328", cost_08], compared
    assert compared["lambda_bar"] == ["0.9", "0.8"], compared
    assert "P(go | s1)" in compared and "P(H | r1)" in compared, sorted(compared)
    Select(driver.find_element(By.ID, "sc-list")).select_by_value("worked")
    driver.find_element(By.ID, "sc-load").click()
    assert json.loads(spec.get_attribute("value"))["stability"]["lambda_bar"] == 0.9
    doc["stability"]["lambda_bar"] = 0.7
    del doc["method"]
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump({"name": "from a file", "spec": doc}, f)
    driver.find_element(By.ID, "sc-file").send_keys(f.name)
    wait.until(lambda d: d.find_element(By.ID, "status").text.startswith('opened "from a file"'))
    assert json.loads(spec.get_attribute("value"))["stability"]["lambda_bar"] == 0.7
    saved = [o.text for o in Select(driver.find_element(By.ID, "sc-list")).options]
    assert saved == ["worked", "unrun", "level 0.8", "from a file"], saved
    print(f"scenarios: saved {saved}; worked against level 0.8 costs {compared['cost']}")
    audit("scenarios")
    driver.find_element(By.ID, "reset").click()

    # 2. A 5-point sweep with exact and lp.
    driver.find_element(By.CSS_SELECTOR, '.tabs button[data-tab="sweep"]').click()
    # The parameter picked from the spec's own names, each with its complement.
    pick = Select(driver.find_element(By.ID, "sweep-pick"))
    labels = [o.text for o in pick.options]
    assert len(labels) == 16 + 8 + 4 + 1 + 1, labels
    pick.select_by_visible_text("Q(s2 | s1, go)")
    parameter = driver.find_element(By.ID, "sweep-parameter").get_attribute("value")
    complement = driver.find_element(By.ID, "sweep-complement").get_attribute("value")
    assert (parameter, complement) == ("/environment/transitions/s1/go/s2", "s1"), (parameter, complement)
    pick.select_by_visible_text("P(r1 | r1, s1, H)")
    parameter = driver.find_element(By.ID, "sweep-parameter").get_attribute("value")
    complement = driver.find_element(By.ID, "sweep-complement").get_attribute("value")
    assert (parameter, complement) == ("/channel/r1/s1/H/r1", "r2"), (parameter, complement)
    print(f"sweep: {len(labels) - 1} parameters picked from the spec, e.g. {labels[0]!r}")
    steps = driver.find_element(By.ID, "sweep-steps")
    steps.clear()
    steps.send_keys("5")
    for box in driver.find_elements(By.CSS_SELECTOR, "input[name=sweep-method]"):
        if box.is_selected() != (box.get_attribute("value") in ("exact", "lp")):
            box.click()
    before = posts()
    status = run_and_wait()
    assert status.startswith("done"), status
    rows = table_rows()
    assert len(rows) == 1 + 5, f"{len(rows)} rows"
    header = [c.text for c in rows[0].find_elements(By.TAG_NAME, "th")]
    assert header == ["P(r1 | r1, s1, H)", "exact status", "exact cost", "lp status",
                      "lp cost"], header
    for row in rows[1:]:
        cells = [c.text for c in row.find_elements(By.TAG_NAME, "td")]
        assert cells[1] == "optimal" and cells[3] == "optimal", cells
    wait.until(ec.presence_of_element_located((By.CSS_SELECTOR, "#plot svg")))
    circles = driver.find_elements(By.CSS_SELECTOR, "#plot svg circle")
    by_colour = {}
    for c in circles:
        by_colour[c.get_attribute("fill")] = by_colour.get(c.get_attribute("fill"), 0) + 1
    assert sorted(by_colour.values()) == [5, 5], by_colour
    print("sweep: 5 rows, an SVG with 5 points per series", by_colour)
    driver.save_screenshot(screenshot)
    driver.find_element(By.ID, "csv").click()
    after = posts()
    sent = {r: after.get(r, 0) - before.get(r, 0) for r in after if after.get(r, 0) != before.get(r, 0)}
    assert sent == {"/v1/jobs": 1}, sent
    print("sweep: computed once, POSTs sent", sent)
    audit("sweep")

    # 2b. A long sweep as a job: the bar moves, Cancel stops it.
    steps.clear()
    steps.send_keys("10000")
    for box in driver.find_elements(By.CSS_SELECTOR, "input[name=sweep-method]"):
        if box.is_selected() != (box.get_attribute("value") == "exact"):
            box.click()
    driver.find_element(By.ID, "run").click()
    bar = driver.find_element(By.ID, "progress")
    fraction = lambda: float(bar.get_attribute("value") or 0)
    wait.until(lambda d: 0 < fraction() < 1)
    first = fraction()
    wait.until(lambda d: fraction() > first)
    moved = fraction()
    assert moved < 1, moved
    driver.find_element(By.ID, "cancel").click()
    wait.until(lambda d: d.find_element(By.ID, "run").is_enabled())
    status = driver.find_element(By.ID, "status").text
    assert status.startswith("cancelled after"), status
    with urllib.request.urlopen(base + "/v1/jobs?state=cancelled&limit=100", timeout=10) as res:
        cancelled = json.load(res)["jobs"]
    assert cancelled, "no cancelled job"
    progress = cancelled[-1]["progress"]
    assert progress["points"] == 10000 and progress["points_done"] < 10000, progress
    print(f"long sweep: the bar moved {first:.3f} -> {moved:.3f}; cancelled at", progress, "-", status)
    audit("sweep-cancelled")

    # 3. A row that sums to 0.9.
    driver.find_element(By.CSS_SELECTOR, '.tabs button[data-tab="codesign"]').click()
    spec = driver.find_element(By.ID, "spec")
    doc = json.loads(spec.get_attribute("value"))
    assert doc["channel"]["r1"]["s1"]["L"] == {"r1": 0.9, "r2": 0.1}
    doc["channel"]["r1"]["s1"]["L"]["r1"] = 0.8
    driver.execute_script("arguments[0].value = arguments[1];", spec, json.dumps(doc, indent=2))
    status = run_and_wait()
    assert status.startswith("422"), status
    problem = driver.find_element(By.ID, "problem")
    assert problem.is_displayed()
    field = driver.find_element(By.ID, "problem-field").text
    detail = driver.find_element(By.ID, "problem-detail").text
    assert field == "channel.r1.s1.L", field
    assert "channel.r1.s1.L" in detail and "sum to 1" in detail and "0.9" in detail, detail
    print("bad row: the page shows", repr(detail))
    audit("refused")

    # 3b. An infeasible co-design says why, and the nearest level that is feasible.
    driver.find_element(By.ID, "reset").click()
    spec = driver.find_element(By.ID, "spec")
    doc = json.loads(spec.get_attribute("value"))
    doc["stability"]["lambda_bar"] = 0.64
    driver.execute_script("arguments[0].value = arguments[1];", spec, json.dumps(doc, indent=2))
    Select(driver.find_element(By.ID, "cd-method")).select_by_visible_text("lp")
    status = run_and_wait()
    assert status.startswith("done"), status
    assert cell("status") == "infeasible", cell("status")
    why = driver.find_element(By.ID, "infeasible-why").text
    head = "The smallest level any policy reaches is between "
    assert why.startswith("Infeasible: no policy reaches the contraction level lambda_bar = 0.64.") and head in why, why
    low, high = (float(v) for v in why.split(head, 1)[1].split(";", 1)[0].split(" and "))
    assert 0.64 < low < high < 1 and high - low <= 1.01 * (1 - 0.64) / 4096, (low, high)
    doc["method"] = "lp"
    for level, feasible in ((high + 1e-6, True), (low - 1e-6, False)):
        doc["stability"]["lambda_bar"] = level
        answer = post("/v1/codesign", doc, "application/json")
        assert (answer["status"] != "infeasible") == feasible, (level, answer["status"])
    print("infeasible:", why)
    audit("infeasible")
    Select(driver.find_element(By.ID, "cd-method")).select_by_visible_text("exact")

    # 4. The three-loop floor.
    driver.find_element(By.CSS_SELECTOR, '.tabs button[data-tab="floor"]').click()
    driver.find_element(By.ID, "load-floor").click()
    status = run_and_wait()
    assert status.startswith("done"), status
    rows = table_rows()
    loops = [[c.text for c in r.find_elements(By.TAG_NAME, "td")] for r in rows[1:]]
    assert [l[0] for l in loops] == ["loop1", "loop2", "loop3"], loops
    assert all(l[5] == "true" for l in loops), loops
    summary = driver.find_element(By.ID, "floor-summary").text
    assert "optimal" in summary and "cost 1.328817" in summary and "verified true" in summary, summary
    print("floor: 3 loops, each certified;", summary)
    audit("floor")

    # 5. The page's own defaults do not fail.
    driver.find_element(By.ID, "reset").click()
    driver.find_element(By.CSS_SELECTOR, '.tabs button[data-tab="tradeoff"]').click()
    status = run_and_wait()
    assert status == "not sent: see the problem above", status
    assert driver.find_element(By.ID, "problem-field").text == "plant"
    driver.find_element(By.ID, "add-plant").click()
    method = driver.find_element(By.ID, "cd-method").get_attribute("value")
    assert method == "lp", method
    driver.find_element(By.CSS_SELECTOR, '.tabs button[data-tab="codesign"]').click()
    status = run_and_wait()
    assert status.startswith("done"), status
    assert cell("status") == "optimal" and cell("cost") == "1.40481", (cell("status"), cell("cost"))
    print("defaults: the trade-off asks for a plant first; with it the co-design answers", cell("cost"))

    # 5b. The trade-off, with the plant, as a job: a row per interval and its chart.
    driver.find_element(By.CSS_SELECTOR, '.tabs button[data-tab="tradeoff"]').click()
    status = run_and_wait()
    assert status.startswith("done"), status
    rows = table_rows()
    header = [c.text for c in rows[0].find_elements(By.TAG_NAME, "th")]
    assert header[0] == "interval_s" and len(rows) == 1 + 17, (header, len(rows))
    wait.until(ec.presence_of_element_located((By.CSS_SELECTOR, "#plot svg")))
    print(f"trade-off: {len(rows) - 1} intervals, columns {header[1:]}, and its chart")
    audit("tradeoff")

    # 5c. The simulation of that co-design's policy at 10 ms: 1000 runs, none diverged.
    driver.find_element(By.CSS_SELECTOR, '.tabs button[data-tab="simulate"]').click()
    status = run_and_wait()
    assert status.startswith("done"), status
    assert cell("runs") == "1000" and cell("diverged runs") == "0", (cell("runs"), cell("diverged runs"))
    wait.until(ec.presence_of_element_located((By.CSS_SELECTOR, "#plot svg")))
    print("simulation: 1000 runs,", cell("diverged runs"), "diverged, and the envelope's chart")
    audit("simulate")

    # 6. The channel from a link log, then a co-design on it.
    driver.find_element(By.ID, "reset").click()
    driver.find_element(By.CSS_SELECTOR, '.tabs button[data-tab="estimate"]').click()
    driver.find_element(By.ID, "load-log").click()
    log = driver.find_element(By.ID, "est-log").get_attribute("value")
    assert log.startswith("trace,state,action,power,rate\n") and log.count("\n") == 2001, log[:80]
    status = run_and_wait()
    assert status.startswith("done"), status
    query = "rates=r1,r2&powers=L,H&states=s1,s2&actions=stay,go&credibility=0.95"
    curl = driver.find_element(By.ID, "curl").text
    assert query in curl and "--data-binary @link-log.csv" in curl, curl
    want = post("/v1/channels/estimate?" + query, log.encode(), "text/csv")
    entries = {}
    for row in table_rows()[1:]:
        cells = [c.text for c in row.find_elements(By.TAG_NAME, "td")]
        entries[cells[0]] = [float(v) for v in cells[1:]]
    assert len(entries) == 16 + 8, sorted(entries)
    for r, by_state in want["channel"].items():
        for st, by_power in by_state.items():
            for p, row in by_power.items():
                for to, mean in row.items():
                    low, high = want["intervals"]["channel"][r][st][p][to]
                    got = entries[f"P({to} | {r}, {st}, {p})"]
                    expected = [mean, low, high, want["slots"]["channel"][r][st][p]]
                    for g, e in zip(got, expected):
                        assert abs(g - e) <= 1e-6 * max(abs(e), 1e-3), (r, st, p, to, got, expected)
    summary = driver.find_element(By.ID, "estimate-summary").text
    assert summary.startswith(f"{want['logged_slots']} slots in {want['traces']} traces"), summary
    driver.find_element(By.ID, "use-estimate").click()
    doc = json.loads(driver.find_element(By.ID, "spec").get_attribute("value"))
    assert doc["channel"] == want["channel"], doc["channel"]
    assert doc["environment"]["transitions"] == want["environment"]["transitions"]
    driver.find_element(By.CSS_SELECTOR, '.tabs button[data-tab="codesign"]').click()
    status = run_and_wait()
    assert status.startswith("done"), status
    doc["method"] = driver.find_element(By.ID, "cd-method").get_attribute("value")
    alone = post("/v1/codesign", doc, "application/json")
    assert cell("status") == alone["status"], (cell("status"), alone["status"])
    assert abs(float(cell("cost")) - alone["cost"]) <= 1e-6 * alone["cost"], (cell("cost"), alone["cost"])
    print("estimate: 24 entries as the service gives them;", summary, "; co-design on it", cell("cost"))
    audit("estimate")

    # 7. Swagger UI at /docs itself, its assets resolved against /docs/.
    document = json.load(urllib.request.urlopen(base + "/openapi.json"))
    operations = sum(len(item) for item in document["paths"].values())
    driver.get(base + "/docs")
    wait.until(lambda d: len(d.find_elements(By.CSS_SELECTOR, ".opblock")) == operations)
    assert driver.current_url == base + "/docs", driver.current_url
    assert driver.find_elements(By.CSS_SELECTOR, ".btn.authorize"), "no Authorize button"
    print(f"docs: Swagger UI at /docs shows all {operations} operations")

    # No console error but the one the refused row asked for (the 422 of its submission).
    errors = [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"
              and not ("/v1/jobs" in e["message"] and "status of 422" in e["message"])]
    assert not errors, errors
    print("console: no error")
    print("screenshot:", screenshot)
except BaseException:
    driver.save_screenshot(screenshot)
    print("failed; screenshot:", screenshot, "; browser log:", file=sys.stderr)
    for entry in driver.get_log("browser"):
        print(" ", entry, file=sys.stderr)
    raise
finally:
    driver.quit()
