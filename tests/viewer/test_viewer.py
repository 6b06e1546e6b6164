#!/usr/bin/python3
"""The viewer in a real browser against a real agad.

Headless Chromium (Debian's chromium + chromium-driver, driven by python3-selenium) loads the
page from an agad started with --token on an ephemeral loopback port; the test enters a wrong
token then the right one, submits examples/mars_9kms.json (a compare job) from the examples
list, opens the job's page and checks every plot against the trajectory the API serves:
the traces drawn, their point counts and end values, and the axis ranges. The browser console
must show no error. With --screenshots DIR the main pages are saved as PNG (docs/images/).

--not-built: agad with an empty web folder still starts; / says the viewer is not built.
"""
import argparse, glob, json, os, re, shutil, subprocess, sys, tempfile, time, urllib.error, urllib.request

TOKEN = "viewer-test-token"


class Agad:
    def __init__(self, binary, workdir, *flags):
        self.log = open(os.path.join(workdir, "agad.log"), "w+")
        self.proc = subprocess.Popen([binary, "--listen", "127.0.0.1:0", "--db", os.path.join(workdir, "a.db"),
                                      *flags], stderr=self.log, stdout=self.log)
        port = None
        for _ in range(400):
            self.log.seek(0)
            m = re.search(r'"port":(\d+)', self.log.read())
            if m:
                port = int(m.group(1))
                break
            if self.proc.poll() is not None:
                break
            time.sleep(0.05)
        if not port:
            self.log.seek(0)
            raise AssertionError("agad did not report its port:\n" + self.log.read())
        self.url = f"http://127.0.0.1:{port}"

    def get(self, path, token=TOKEN):
        req = urllib.request.Request(self.url + path, headers={"Authorization": f"Bearer {token}"} if token else {})
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, dict(r.headers), r.read()

    def post(self, path, doc, token=TOKEN):
        req = urllib.request.Request(self.url + path, data=json.dumps(doc).encode(), method="POST",
                                     headers={"Authorization": f"Bearer {token}", "Content-Type": "application/json"})
        with urllib.request.urlopen(req, timeout=30) as r:
            return json.loads(r.read())

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.proc.terminate()
        self.proc.wait(timeout=30)
        self.log.close()


def check(cond, message):
    if not cond:
        raise AssertionError(message)


def not_built(args):
    with tempfile.TemporaryDirectory() as d, Agad(args.agad, d, "--web-root", os.path.join(d, "empty")) as agad:
        status, headers, body = agad.get("/", token=None)
        check(status == 200 and b"viewer is not built" in body, body[:300])
        status, _, body = agad.get("/v1/health", token=None)
        check(status == 200 and json.loads(body)["status"] == "ok", body)
    print("1 passed, 0 failed")


def browser_missing():
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "python3-selenium"
    for exe in ("/usr/bin/chromium", "/usr/bin/chromedriver"):
        if not os.path.exists(exe):
            return exe
    return None


def make_driver(profile, downloads):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    opts = webdriver.ChromeOptions()
    opts.binary_location = "/usr/bin/chromium"
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--disable-dev-shm-usage", f"--user-data-dir={profile}", "--window-size=1400,1000"):
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    opts.add_experimental_option("prefs", {"download.default_directory": downloads,
                                           "download.prompt_for_download": False})
    driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=opts)
    driver.execute_cdp_cmd("Browser.setDownloadBehavior", {"behavior": "allow", "downloadPath": downloads})
    return driver


T0 = time.time()


def wait_for(what, fn, timeout=60.0, step=0.1):
    print(f"[{time.time() - T0:6.1f} s] waiting for {what}", flush=True)
    end = time.time() + timeout
    last = None
    while time.time() < end:
        try:
            last = fn()
            if last:
                return last
        except Exception as e:  # the element may not exist yet
            last = e
        time.sleep(step)
    raise AssertionError(f"timed out waiting for {what} (last: {last!r})")


def console_errors(driver, allow=()):
    out = []
    for e in driver.get_log("browser"):
        if e["level"] != "SEVERE":
            continue
        if any(a in e["message"] for a in allow):
            continue
        out.append(e["message"])
    return out


def screenshot(driver, path, height):
    driver.set_window_size(1400, height)
    time.sleep(0.5)
    driver.save_screenshot(path)
    print("wrote", path)


def browser(args):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    missing = browser_missing()
    if missing:
        # CI installs them (scripts/setup.sh); there their absence is a failure, not a skip.
        print(f"viewer_browser: {missing} is not installed", file=sys.stderr)
        sys.exit(1 if os.environ.get("CI") else 77)
    passed = 0
    with tempfile.TemporaryDirectory() as d:
        downloads = os.path.join(d, "downloads")
        os.makedirs(downloads)
        with Agad(args.agad, d, "--token", TOKEN, "--workers", "4", "--web-root", args.web_root,
                  "--examples", args.examples) as agad:
            # Small optimize and montecarlo jobs, and a slow sleep to cancel from the list.
            opt = json.load(open(os.path.join(args.examples, "optimize_mars_9kms.json")))
            opt["spec"].update({"population": 24, "generations": 4, "neighbourhood": 6, "seeds": [1]})
            opt_id = agad.post("/v1/jobs", opt)["id"]
            mc = json.load(open(os.path.join(args.examples, "montecarlo_mars_steep_entry.json")))
            mc["spec"]["samples"] = 24
            mc["spec"]["dispersions"] = json.load(open(os.path.join(args.examples, "montecarlo_mars_tuned.json")))["spec"]["dispersions"]
            mc_id = agad.post("/v1/jobs", mc)["id"]
            patch_id = agad.post("/v1/jobs", json.load(open(os.path.join(args.examples, "patch_rosetta_mars.json"))))["id"]
            corridor_id = agad.post("/v1/jobs", json.load(open(os.path.join(args.examples, "corridor_chart_mars.json"))))["id"]
            sleep_id = agad.post("/v1/jobs", {"type": "sleep", "name": "a slow job to cancel", "spec": {"seconds": 600}})["id"]
            driver = make_driver(os.path.join(d, "profile"), downloads)
            try:
                # 1. The token: asked for before any /v1 request; a wrong one is refused.
                driver.get(agad.url + "/")
                wait_for("the token dialog", lambda: driver.execute_script(
                    "return document.getElementById('token-dialog').open"))
                driver.find_element(By.ID, "token-input").send_keys("wrong")
                driver.find_element(By.ID, "token-submit").click()
                wait_for("the refusal", lambda: "refused" in driver.find_element(By.ID, "token-error").text)
                console_errors(driver, allow=("401",))  # the refused request; read to clear
                field = driver.find_element(By.ID, "token-input")
                field.clear()
                field.send_keys(TOKEN)
                driver.find_element(By.ID, "token-submit").click()
                wait_for("the examples list", lambda: len(driver.find_elements(By.CSS_SELECTOR, "#example-select option")) > 5)
                check(TOKEN not in driver.current_url, "the token is in the URL")
                check(driver.execute_script("return sessionStorage.getItem('agad-token')") == TOKEN,
                      "the token is not kept in sessionStorage")
                passed += 1

                # 2. Submit the shipped example and follow the link to the job's page.
                Select(driver.find_element(By.ID, "example-select")).select_by_value("mars_9kms")
                driver.find_element(By.ID, "submit-example").click()
                link = wait_for("the submitted link", lambda: driver.find_element(By.ID, "submitted-link"))
                job_id = link.text
                check(re.fullmatch(r"[0-9a-f]{32}", job_id), job_id)
                wait_for("the job in the list", lambda: driver.find_elements(By.CSS_SELECTOR, f'tr[data-id="{job_id}"]'))
                wait_for("the job to finish in the list", lambda: driver.find_element(
                    By.CSS_SELECTOR, f'tr[data-id="{job_id}"]').get_attribute("data-status") == "succeeded", timeout=180)
                wait_for("the slow job running", lambda: driver.find_element(
                    By.CSS_SELECTOR, f'tr[data-id="{sleep_id}"]').get_attribute("data-status") == "running")
                wait_for("the other jobs to finish", lambda: all(driver.find_element(
                    By.CSS_SELECTOR, f'tr[data-id="{i}"]').get_attribute("data-status") == "succeeded"
                    for i in (opt_id, mc_id)), timeout=240)
                if args.screenshots:
                    screenshot(driver, os.path.join(args.screenshots, "viewer-jobs.png"), 700)
                # Cancel from the list.
                # The list is redrawn every 1.5 s, so a row found a moment ago may be gone: retry.
                wait_for("the cancel click", lambda: driver.find_element(
                    By.CSS_SELECTOR, f'tr[data-id="{sleep_id}"] button.cancel').click() or True)
                wait_for("the slow job cancelled", lambda: driver.find_element(
                    By.CSS_SELECTOR, f'tr[data-id="{sleep_id}"]').get_attribute("data-status") == "cancelled")
                _, _, body = agad.get(f"/v1/jobs/{sleep_id}")
                check(json.loads(body)["status"] == "cancelled", body)
                # The filters.
                Select(driver.find_element(By.ID, "filter-type")).select_by_visible_text("compare")
                wait_for("the type filter", lambda: [e.get_attribute("data-id") for e in
                         driver.find_elements(By.CSS_SELECTOR, "#jobs-table tbody tr")] == [job_id])
                Select(driver.find_element(By.ID, "filter-type")).select_by_visible_text("any")
                driver.find_element(By.ID, "filter-name").send_keys("slow job")
                wait_for("the name filter", lambda: [e.get_attribute("data-id") for e in
                         driver.find_elements(By.CSS_SELECTOR, "#jobs-table tbody tr")] == [sleep_id])
                passed += 1
                check(not console_errors(driver), f"console errors on the list: {console_errors(driver)}")
                link = driver.find_element(By.ID, "submitted-link")
                link.click()
                wait_for("the job page", lambda: driver.execute_script("return document.body.dataset.ready === '1'"),
                         timeout=400)
                check(driver.current_url == f"{agad.url}/jobs/{job_id}", driver.current_url)
                check(driver.find_element(By.ID, "job-status").text == "succeeded", "the job did not succeed")
                check(driver.execute_script("return document.getElementById('token-dialog').open") is False,
                      "the token was asked again on the job page")
                passed += 1

                # 3. Each plot holds the job's data.
                tables = {}
                for p in ("aga", "ga"):
                    status, headers, body = agad.get(f"/v1/jobs/{job_id}/trajectory?format=table&pass={p}")
                    tables[p] = json.loads(body)
                    check(headers.get("AGA-Frame") == "planetocentric_inertial", headers)
                col = lambda p, name: [r[tables[p]["columns"].index(name)] for r in tables[p]["rows"]]
                plots = driver.execute_script("return window.aga.plots")
                expected = {"altitude": ("altitude_m", 1e-3), "velocity": ("airspeed_mps", 1e-3),
                            "flight_path_angle": ("flight_path_angle_deg", 1), "g_load": ("g_load", 1),
                            "bank": ("bank_deg", 1)}
                for pid, (name, scale) in expected.items():
                    check(pid in plots, f"no {pid} plot: {sorted(plots)}")
                    p = plots[pid]
                    check([t["name"] for t in p["traces"]] == ["GA", "AGA"], p)
                    for t, pas in zip(p["traces"], ("ga", "aga")):
                        check(t["points"] == len(tables[pas]["rows"]), f"{pid} {pas}: {t['points']} points")
                    xs = col("aga", "time_s") + col("ga", "time_s")
                    ys = [v * scale for v in col("aga", name) + col("ga", name) if v is not None]
                    for axis, vals in (("xaxis", xs), ("yaxis", ys)):
                        lo, hi = min(vals), max(vals)
                        r = p[axis]
                        if hi - lo <= 1e-9 * max(1.0, abs(hi)):  # constant: Plotly centres a unit range on it
                            check(r[0] < lo < r[1], f"{pid} {axis} range {r} misses the value {lo}")
                            continue
                        span = hi - lo
                        check(r[0] <= lo + 1e-9 * span and r[1] >= hi - 1e-9 * span and
                              r[0] >= lo - 0.2 * span and r[1] <= hi + 0.2 * span,
                              f"{pid} {axis} range {r} does not fit the data [{lo}, {hi}]")
                    # Drawn: one SVG line per trace with a path (Plotly simplifies straight runs, so
                    # its length is no point count), and the data's end values.
                    drawn = driver.execute_script(
                        "return [...document.querySelectorAll(arguments[0] + ' .scatterlayer .trace path.js-line')]"
                        ".map(e => e.getAttribute('d') || '')", f"#plot-{pid}")
                    check(len(drawn) == 2 and all(d.startswith("M") and "L" in d for d in drawn),
                          f"{pid}: lines drawn {[d[:40] for d in drawn]}")
                    last = driver.execute_script(
                        "const d = document.getElementById(arguments[0]).data; return d.map(t => t.y[t.y.length - 1])",
                        f"plot-{pid}")
                    for v, pas in zip(last, ("ga", "aga")):
                        want = col(pas, name)[-1]
                        check(want is None or abs(v - want * scale) <= 1e-9 * max(1.0, abs(want * scale)),
                              f"{pid} {pas}: last value {v} != {want}")
                heat = plots["heat_flux"]
                check([t["name"] for t in heat["traces"]] == ["convective", "radiative", "total"], heat)
                check(all(t["points"] == len(tables["aga"]["rows"]) for t in heat["traces"]), heat)
                check(heat["yaxis"][1] >= max(col("aga", "heat_flux_w_cm2")) * (1 - 1e-9), heat)
                track = plots["ground_track"]
                lon = col("aga", "longitude_deg") + col("ga", "longitude_deg")
                check(track["xaxis"][0] <= min(lon) and track["xaxis"][1] >= max(lon), track)
                passed += 1

                # 4. The summary: GA and AGA side by side, the outcome at the top.
                heads = [e.text for e in driver.find_elements(By.CSS_SELECTOR, "#summary-table thead th")]
                check("GA (no atmosphere)" in heads and "AGA" in heads, heads)
                banner = driver.find_element(By.ID, "outcome-banner").text
                _, _, body = agad.get(f"/v1/jobs/{job_id}/result")
                outcome = json.loads(body)["summary"]["outcome"]
                check(outcome["aga"] in ("flyby", "captured", "impact", "time_limit"), outcome)
                check(re.search(r"(^|\W)GA pass .*AGA pass ", banner), banner)
                words = {"flyby": "flyby", "captured": "CAPTURED", "impact": "GROUND", "time_limit": "time limit"}
                check(words[outcome["aga"]] in banner.split("AGA pass")[1], banner)
                passed += 1

                # 5. Downloads: the CSV of a plot holds its data.
                driver.find_element(By.CSS_SELECTOR, "#card-altitude .dl-csv").click()
                csv_path = wait_for("the CSV download", lambda: [p for p in glob.glob(os.path.join(downloads, "*altitude.csv"))])[0]
                lines = open(csv_path).read().strip().split("\n")
                check(lines[0].startswith("GA_x,GA_y,AGA_x,AGA_y"), lines[0])
                check(len(lines) - 1 == max(len(tables["aga"]["rows"]), len(tables["ga"]["rows"])), len(lines))
                driver.find_element(By.CSS_SELECTOR, "#card-altitude .dl-svg").click()
                svg = wait_for("the SVG download", lambda: glob.glob(os.path.join(downloads, "*altitude.svg")))[0]
                check(open(svg).read(200).lstrip().startswith("<svg"), "not an SVG")
                driver.find_element(By.CSS_SELECTOR, "#card-altitude .dl-png").click()
                png = wait_for("the PNG download", lambda: glob.glob(os.path.join(downloads, "*altitude.png")))[0]
                check(open(png, "rb").read(8) == b"\x89PNG\r\n\x1a\n", "not a PNG")
                passed += 1

                errors = console_errors(driver)
                check(not errors, f"console errors on the job page: {errors}")
                if args.screenshots:
                    driver.execute_script("window.scrollTo(0, 0)")
                    screenshot(driver, os.path.join(args.screenshots, "viewer-compare.png"), 2300)
                passed += 1

                # 6. optimize: the Pareto front holds every member and the chosen one.
                driver.set_window_size(1400, 1000)
                driver.get(f"{agad.url}/jobs/{opt_id}")
                wait_for("the optimize page", lambda: driver.execute_script("return document.body.dataset.ready === '1'"), timeout=400)
                _, _, body = agad.get(f"/v1/jobs/{opt_id}/result")
                opt_result = json.loads(body)
                plots = driver.execute_script("return window.aga.plots")
                pareto = plots["pareto"]
                check([t["points"] for t in pareto["traces"]] == [len(opt_result["pareto"]), 1], pareto)
                keys = list(opt_result["pareto"][0]["objectives"])
                xs = [e["objectives"][keys[0]] for e in opt_result["pareto"]]
                check(pareto["xaxis"][0] <= min(xs) and pareto["xaxis"][1] >= max(xs), (pareto, xs))
                check(plots["altitude"]["traces"][0]["name"] == "GA", plots["altitude"])
                check(not console_errors(driver), "console errors on the optimize page")
                if args.screenshots:
                    screenshot(driver, os.path.join(args.screenshots, "viewer-optimize.png"), 2300)
                passed += 1

                # 7. montecarlo: a histogram per end condition, each of every sample; the scatter.
                driver.set_window_size(1400, 1000)
                driver.get(f"{agad.url}/jobs/{mc_id}")
                wait_for("the montecarlo page", lambda: driver.execute_script("return document.body.dataset.ready === '1'"), timeout=400)
                plots = driver.execute_script("return window.aga.plots")
                hists = [k for k in plots if k.startswith("hist_")]
                check(hists, sorted(plots))
                for k in hists:
                    check(plots[k]["traces"][0]["points"] == 24, plots[k])
                check(plots["scatter"]["traces"][0]["points"] == 24, plots["scatter"])
                check(not console_errors(driver), "console errors on the montecarlo page")
                if args.screenshots:
                    screenshot(driver, os.path.join(args.screenshots, "viewer-montecarlo.png"), 1500)
                passed += 1

                # 8. patch: the heliocentric orbits before and after, and the planet's. The conics
                # the page draws from each state must have the perihelion the job's own elements
                # (C++, aga::patch) give, a(1 - e), and pass through the encounter.
                driver.get(f"{agad.url}/jobs/{patch_id}")
                wait_for("the patch page", lambda: driver.execute_script("return document.body.dataset.ready === '1'"), timeout=400)
                _, _, body = agad.get(f"/v1/jobs/{patch_id}/result")
                helio = json.loads(body)["summary"]["heliocentric"]
                # The result's warnings first on the page (this patch runs on the built-in
                # ephemeris with no kernels loaded, so it has at least that one).
                warns = json.loads(body)["warnings"]
                check(any(w["code"] == "builtin_ephemeris" for w in warns), warns)
                shown = driver.find_element(By.ID, "warnings-banner").text
                check(all(w["message"] in shown and w["field"] in shown for w in warns), shown)
                # The headline: the question a patch answers, with units, first on the page.
                head = {h["name"]: h for h in json.loads(body)["headline"]}
                check(head["aga_benefit_mps"]["value"] is not None, head)
                row = driver.find_element(By.CSS_SELECTOR, "#headline tr[data-name='aga_benefit_mps']").text
                check("AGA minus GA speed change" in row and "m/s" in row, row)
                plots = driver.execute_script("return window.aga.plots")
                check("heliocentric" in plots, sorted(plots))
                names = [t["name"] for t in plots["heliocentric"]["traces"]]
                check(names == ["Mars orbit", "before", "after GA", "after AGA", "Sun", "encounter"], names)
                data = driver.execute_script(
                    "return document.getElementById('plot-heliocentric').data.map(t => [t.name, t.x, t.y])")
                au = 1.495978707e11
                enc = [helio["before"]["position_m"][0] / au, helio["before"]["position_m"][1] / au]
                for name, xs, ys in data:
                    key = {"before": "before", "after GA": "after_ga", "after AGA": "after_aga"}.get(name)
                    if key is None:
                        continue
                    o = helio[key]
                    radii = [(x * x + y * y) ** 0.5 for x, y in zip(xs, ys)]
                    # in the ecliptic plane the projection shortens r by at most cos(i): i < 12 deg here
                    want = o["sma_m"] * (1 - o["eccentricity"]) / au
                    check(o["eccentricity"] < 1 and abs(min(radii) - want) <= 0.03 * want,
                          f"{name}: perihelion {min(radii)} AU drawn, {want} AU from the job's elements")
                    near = min(((x - enc[0]) ** 2 + (y - enc[1]) ** 2) ** 0.5 for x, y in zip(xs, ys))
                    check(near < 0.02, f"{name} misses the encounter by {near} AU")
                xr, yr = plots["heliocentric"]["xaxis"], plots["heliocentric"]["yaxis"]
                check(xr[0] < min(0, enc[0]) and xr[1] > max(0, enc[0]) and yr[0] < min(0, enc[1]) and yr[1] > max(0, enc[1]),
                      f"the axes {xr}, {yr} leave out the Sun or the encounter {enc}")
                check(not console_errors(driver), "console errors on the patch page")
                if args.screenshots:
                    driver.set_window_size(1400, 900)
                    driver.execute_script("document.getElementById('card-heliocentric').scrollIntoView()")
                    time.sleep(0.5)
                    driver.save_screenshot(os.path.join(args.screenshots, "viewer-patch.png"))
                passed += 1

                # 9. corridor: the feasible band per V-infinity, its bounds the job's own.
                driver.get(f"{agad.url}/jobs/{corridor_id}")
                wait_for("the corridor page", lambda: driver.execute_script("return document.body.dataset.ready === '1'"), timeout=400)
                _, _, body = agad.get(f"/v1/jobs/{corridor_id}/result")
                corridors = sorted(json.loads(body)["summary"]["corridors"], key=lambda c: c["v_inf_mps"])
                plots = driver.execute_script("return window.aga.plots")
                check("corridor" in plots, sorted(plots))
                names = [t["name"] for t in plots["corridor"]["traces"]]
                check(names[:2] == ["steep bound", "shallow bound"] and all(n.startswith("limit: ") for n in names[2:]), names)
                data = driver.execute_script(
                    "return document.getElementById('plot-corridor').data.slice(0, 2).map(t => [t.x, t.y])")
                check(data[0][0] == [c["v_inf_mps"] / 1000 for c in corridors], data[0][0])
                check(data[0][1] == [c["feasible_deg"][0] for c in corridors], data[0][1])
                check(data[1][1] == [c["feasible_deg"][1] for c in corridors], data[1][1])
                yr = plots["corridor"]["yaxis"]
                check(yr[0] <= min(c["feasible_deg"][0] for c in corridors) and yr[1] >= max(c["feasible_deg"][1] for c in corridors), yr)
                check(not console_errors(driver), "console errors on the corridor page")
                if args.screenshots:
                    driver.set_window_size(1400, 900)
                    driver.execute_script("document.getElementById('card-corridor').scrollIntoView()")
                    time.sleep(0.5)
                    driver.save_screenshot(os.path.join(args.screenshots, "viewer-corridor.png"))
                passed += 1
            finally:
                driver.quit()
    print(f"{passed} passed, 0 failed")


def scaled_down(name, job):
    """The slow examples, smaller: the same page, in seconds instead of minutes."""
    spec = job["spec"]
    if job["type"] == "optimize":
        spec.update({"population": 16, "generations": 2, "neighbourhood": 4, "seeds": [1]})
    if job["type"] == "patch" and isinstance(spec.get("optimize"), dict):
        spec["optimize"].update({"population": 8, "generations": 2, "islands": 1})
    if job["type"] == "montecarlo":
        spec["samples"] = min(spec.get("samples", 100), 40)
        if isinstance(spec.get("tune"), dict):
            spec["tune"].update({"population": 7, "generations": 1, "cases": 2})
    if job["type"] == "sweep":  # 8 values an axis, evenly spread, ends kept: the same table's shape
        for axis in spec.get("axes", []):
            values = axis.get("values")
            if isinstance(values, list) and len(values) > 8:
                axis["values"] = [values[round(k * (len(values) - 1) / 7)] for k in range(8)]
            if isinstance(axis.get("count"), int):
                axis["count"] = min(axis["count"], 8)
    corridor = spec.get("corridor")
    if job["type"] == "corridor" and isinstance(corridor, dict):
        if isinstance(corridor.get("v_inf_mps"), list) and len(corridor["v_inf_mps"]) > 3:
            v = corridor["v_inf_mps"]
            corridor["v_inf_mps"] = [v[0], v[len(v) // 2], v[-1]]
    return job


# Raw JSON in a table cell: an object or a list of objects printed as text.
RAW_JSON = re.compile(r'^\s*[\[{].*[\]}]\s*$|":\s*[\[{"0-9-]')
UNIT = re.compile(r"\[[^\]]+\]\s*$")


def every_example(args):
    """Every example's job page reads like a report: a headline, warnings shown, no raw JSON in
    any table cell, every plot axis titled with a unit, nothing wider than a 1,400 px window."""
    from selenium.webdriver.common.by import By

    missing = browser_missing()
    if missing:
        print(f"viewer_every_example: {missing} is not installed", file=sys.stderr)
        sys.exit(1 if os.environ.get("CI") else 77)
    names = sorted(os.path.splitext(os.path.basename(p))[0] for p in glob.glob(os.path.join(args.examples, "*.json")))
    if args.only:
        names = [n for n in names if n in args.only.split(",")]
    failures = []
    with tempfile.TemporaryDirectory() as d:
        with Agad(args.agad, d, "--token", TOKEN, "--workers", "2", "--web-root", args.web_root,
                  "--kernels", args.kernels) as agad:
            ids = {}
            for name in names:
                job = scaled_down(name, json.load(open(os.path.join(args.examples, name + ".json"))))
                ids[name] = agad.post("/v1/jobs", job)["id"]
            driver = make_driver(os.path.join(d, "profile"), os.path.join(d, "downloads"))
            try:
                driver.get(agad.url + "/")
                driver.execute_script(f"sessionStorage.setItem('agad-token', '{TOKEN}')")
                for name in names:
                    jid = ids[name]
                    wait_for(f"{name} to finish", lambda: json.loads(agad.get(f"/v1/jobs/{jid}")[2])["status"]
                             in ("succeeded", "failed", "cancelled"), timeout=900, step=0.5)
                    status = json.loads(agad.get(f"/v1/jobs/{jid}")[2])
                    if status["status"] != "succeeded":
                        failures.append(f"{name}: the job {status['status']}: {status.get('error')}")
                        continue
                    result = json.loads(agad.get(f"/v1/jobs/{jid}/result")[2])
                    driver.set_window_size(1400, 1000)
                    driver.get(f"{agad.url}/jobs/{jid}")
                    wait_for(f"the {name} page", lambda: driver.execute_script("return document.body.dataset.ready === '1'"),
                             timeout=120)
                    bad = []
                    rows = driver.find_elements(By.CSS_SELECTOR, "#headline tr")
                    if not rows:
                        bad.append("no headline block")
                    warns = result.get("warnings") or []
                    if warns:
                        banner = driver.find_elements(By.ID, "warnings-banner")
                        text = banner[0].text if banner else ""
                        missed = [w["code"] for w in warns if w["message"] not in text]
                        if missed:
                            bad.append(f"warnings not shown: {missed}")
                    cells = driver.execute_script(
                        "return [...document.querySelectorAll('#summary-panel td, #headline td')]"
                        ".filter(td => !td.querySelector('table, details')).map(td => td.textContent)")
                    raw = [c for c in cells if RAW_JSON.search(c)]
                    if raw:
                        bad.append(f"{len(raw)} cells of raw JSON, e.g. {raw[0][:80]!r}")
                    plots = driver.execute_script("return window.aga.plots")
                    for pid, p in plots.items():
                        for t in p.get("titles", []):
                            if not UNIT.search(t):
                                bad.append(f"plot {pid}: the axis '{t}' has no unit")
                    if result.get("legs"):
                        # The tour's plots: each leg drawn as a two-body arc whose Kepler timing,
                        # computed in the page, ends at the leg's arrival epoch (the C++ Lambert
                        # solve and the page's conic agree).
                        for pid in ("tour_ecliptic", "tour_distance"):
                            if pid not in plots:
                                bad.append(f"no {pid} plot")
                        arcs = driver.execute_script("return window.aga.tourArcs") or []
                        if len(arcs) != len(result["legs"]):
                            bad.append(f"{len(arcs)} arcs drawn for {len(result['legs'])} legs")
                        for i, (arc, leg) in enumerate(zip(arcs, result["legs"])):
                            if abs(arc["t1"] - leg["arrival_tdb_s"]) > 1.0 or abs(arc["t0"] - leg["departure_tdb_s"]) > 1e-6:
                                bad.append(f"leg {i + 1}'s arc spans {arc['t0']}..{arc['t1']} s, the leg "
                                           f"{leg['departure_tdb_s']}..{leg['arrival_tdb_s']} s")
                    widths = driver.execute_script(
                        "return [document.documentElement.scrollWidth, document.documentElement.clientWidth]")
                    if widths[0] > widths[1]:
                        bad.append(f"the page is {widths[0]} px wide in a {widths[1]} px window")
                    errors = console_errors(driver)
                    if errors:
                        bad.append(f"console errors: {errors[:2]}")
                    print(f"{name}: {len(rows)} headline rows, {len(cells)} cells, {len(plots)} plots"
                          + (": " + "; ".join(bad) if bad else ", ok"), flush=True)
                    failures += [f"{name}: {b}" for b in bad]
                    if args.screenshots and name in SCREENSHOTS:
                        screenshot(driver, os.path.join(args.screenshots, SCREENSHOTS[name]), 2200)
            finally:
                driver.quit()
    for f in failures:
        print("FAIL:", f)
    print(f"{len(names) - len({f.split(':')[0] for f in failures})} passed, "
          f"{len({f.split(':')[0] for f in failures})} failed")
    sys.exit(1 if failures else 0)


# The pages docs/images/ shows as whole reports (scripts/screenshots.sh).
SCREENSHOTS = {"patch_rosetta_mars": "viewer-patch-report.png", "corridor_rosetta_mars": "viewer-corridor-scan.png",
               "montecarlo_mars_drag_tracking": "viewer-montecarlo-report.png",
               "sweep_window_earth_mars": "viewer-sweep-report.png", "tour_cassini1": "viewer-tour-report.png"}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--agad", required=True)
    ap.add_argument("--web-root")
    ap.add_argument("--examples")
    ap.add_argument("--screenshots")
    ap.add_argument("--not-built", action="store_true")
    ap.add_argument("--every-example", action="store_true")
    ap.add_argument("--kernels")
    ap.add_argument("--only", help="comma-separated example names (--every-example)")
    args = ap.parse_args()
    if args.not_built:
        not_built(args)
    elif args.every_example:
        every_example(args)
    else:
        browser(args)


if __name__ == "__main__":
    main()
