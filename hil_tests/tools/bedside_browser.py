#!/usr/bin/env python3
"""Drives the bedside view of `sonotrack-host live --web` in a real headless browser (Debian's
chromium through chromedriver, with Selenium) while a scan streams, and prints what it saw as one
JSON object (after a line "page connected", when the page first has a status). Exits non-zero
when a check fails.

    bedside_browser.py URL --shots DIR [--record-s S] [--second-tab]
    bedside_browser.py URL --hold     (the benchmark: only keep the page open until the host ends)

Checks, in order:
- the page loads with the network to the outside blocked (no name resolves, every other address
  goes to a dead proxy) and every request the page makes is to the host itself;
- the tracking status of the stream shows (valid, each camera's tag count, the uncertainty);
- the slices change as frames arrive, at least 5 times a second, and their pixels change;
- Record starts a recording (its frame count grows) and Stop ends it;
- Snapshot writes the volume and names the file;
- a second tab may come (and is sent the path so far) and be closed while the first goes on
  (--second-tab);
- the browser's console holds no error, and nothing was asked of another address;
- to the end of the scan, the sweep warning shows exactly when the host says the sweep is too
  fast (and does show, with --expect-too-fast).
Screenshots go to DIR (kept as test artefacts).
"""

import argparse
import hashlib
import json
import sys
import time
from urllib.parse import urlparse

from selenium import webdriver
from selenium.webdriver.chrome.options import Options
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By


def fail(what, saw=None):
    print(json.dumps({"ok": False, "failed": what, "saw": saw}))
    sys.exit(1)


def wait(cond, what, timeout_s):
    end = time.time() + timeout_s
    while time.time() < end:
        v = cond()
        if v:
            return v
        time.sleep(0.05)
    fail("timed out: " + what)


def browser(window):
    o = Options()
    o.binary_location = "/usr/bin/chromium"
    for a in [
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--window-size=" + window,
        # The unit has no internet: no name resolves, and any address but loopback goes to a
        # proxy that is not there.
        "--host-resolver-rules=MAP * ~NOTFOUND , EXCLUDE 127.0.0.1",
        "--proxy-server=http://127.0.0.1:9",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
    ]:
        o.add_argument(a)
    o.set_capability("goog:loggingPrefs", {"browser": "ALL", "performance": "ALL"})
    return webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=o)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("url")
    ap.add_argument("--shots")
    ap.add_argument("--hold", action="store_true", help="keep the page open, drawing, until the host closes; check nothing")
    ap.add_argument("--record-s", type=float, default=2.0)
    ap.add_argument("--second-tab", action="store_true")
    ap.add_argument("--expect-too-fast", action="store_true", help="fail if the too-fast warning never shows")
    args = ap.parse_args()
    host = urlparse(args.url).netloc
    d = browser("1280,800")
    out = {"ok": True}
    try:
        d.get(args.url)
        hook = lambda: d.execute_script("return window.sonotrack")
        if args.hold:
            wait(lambda: hook() and hook()["connected"], "the page connected", 20)
            # The host closes the page's WebSocket when its stream ends.
            wait(lambda: not hook()["connected"], "the host to end", 3600)
            out["slices_drawn"] = hook()["slicesDrawn"]
            print(json.dumps(out))
            return
        if not args.shots:
            fail("--shots DIR is needed for the checks")
        text = lambda i: d.find_element(By.ID, i).text
        wait(lambda: hook() and hook()["connected"] and hook()["statusCount"] > 0, "the page connected and got a status", 20)
        # A test may hold the stream back until the page is there.
        print("page connected", flush=True)
        # Every change of the sweep warning, with the host's verdict in the status that made it.
        d.execute_script(
            """window.__warnings = [];
            const el = document.getElementById('sweep-warning');
            new MutationObserver(() => window.__warnings.push(
                [el.classList.contains('warn'), !!window.sonotrack.status.sweep.too_fast])).observe(el, {attributes: true});"""
        )
        # The tracking of the replayed session.
        wait(lambda: text("tracking-valid") == "valid" and text("tags-0").isdigit(), "tracking shown valid with tag counts", 30)
        status = hook()["status"]
        out["coverage_first"] = status["coverage"]
        out["tracking"] = {
            "valid": text("tracking-valid"),
            "tags": [text("tags-0"), text("tags-1")],
            "sigma": text("sigma"),
            "status": status["tracking"],
        }
        out["frame_rate"] = text("frame-rate")
        d.save_screenshot(f"{args.shots}/bedside-tracking.png")

        # The slices change as frames arrive.
        plane = lambda: hashlib.sha1(d.execute_script("return document.getElementById('plane-xz').toDataURL()").encode()).hexdigest()
        drawn0, pixels0, t0 = hook()["slicesDrawn"], plane(), time.time()
        time.sleep(2.0)
        drawn1, pixels1, t1 = hook()["slicesDrawn"], plane(), time.time()
        out["slices_per_s"] = (drawn1 - drawn0) / (t1 - t0)
        if out["slices_per_s"] < 5:
            fail("slices drawn fewer than 5 times a second", out)
        if pixels0 == pixels1:
            fail("the xz slice's pixels did not change in 2 s of frames", out)

        if args.second_tab:
            first = d.current_window_handle
            d.switch_to.new_window("tab")
            d.get(args.url)
            wait(lambda: hook() and hook()["slicesDrawn"] > 2, "a second tab drawing slices", 20)
            # Opened mid-scan, it was sent the path so far.
            h = hook()
            if h["pathMessages"] != 1 or h["pathPoints"] == 0:
                fail("a tab opened mid-scan was not sent the path so far", {"histories": h["pathMessages"], "points": h["pathPoints"]})
            out["second_tab_path"] = h["pathPoints"]
            d.close()
            d.switch_to.window(first)
            before = hook()["slicesDrawn"]
            wait(lambda: hook()["slicesDrawn"] > before + 3, "the first tab going on after the second closed", 10)
            out["second_tab"] = "opened, drew slices, closed"

        # Record, then Stop.
        d.find_element(By.ID, "record").click()
        wait(lambda: (hook()["status"]["recording"]["frames"] or 0) > 5, "the recording's frame count growing", 10)
        d.save_screenshot(f"{args.shots}/bedside-recording.png")
        time.sleep(args.record_s)
        if text("record") != "Stop":
            fail("the record button does not say Stop while recording", text("record"))
        rec = hook()["status"]["recording"]
        d.find_element(By.ID, "record").click()
        wait(lambda: not hook()["status"]["recording"]["on"], "the recording stopped", 10)
        out["recording"] = {"path": rec["path"], "frames_seen": rec["frames"], "button": text("record")}

        # Snapshot.
        d.find_element(By.ID, "snapshot").click()
        snaps = wait(lambda: hook()["snapshots"], "a snapshot's path", 10)
        out["snapshot"] = snaps[-1]
        out["latency"] = hook()["status"]["latency_ms"]
        d.save_screenshot(f"{args.shots}/bedside-end.png")

        # Nothing went elsewhere than the host, and the console is clean.
        urls = set()
        for entry in d.get_log("performance"):
            m = json.loads(entry["message"])["message"]
            if m["method"] in ("Network.requestWillBeSent", "Network.webSocketCreated"):
                urls.add(m["params"].get("request", {}).get("url") or m["params"].get("url"))
        out["requests"] = sorted(urls)
        foreign = [u for u in urls if not (u.startswith("data:") or urlparse(u).netloc == host)]
        if foreign:
            fail("the page asked for something off the unit", foreign)
        errors = [e["message"] for e in d.get_log("browser") if e["level"] == "SEVERE"]
        if errors:
            fail("errors in the browser's console", errors)
        if hook()["errors"]:
            fail("the host reported errors to the page", hook()["errors"])

        # The rest of the scan, to its end (the host closes the page's WebSocket), for the sweep.
        wait(lambda: not hook()["connected"], "the host to end", 120)
        out["coverage"] = hook()["status"]["coverage"]
        # The warning showed exactly when the host said the sweep was too fast.
        changes = d.execute_script("return window.__warnings")
        out["sweep_warnings"] = sum(1 for shown, _ in changes if shown)
        if any(shown != too_fast for shown, too_fast in changes):
            fail("the sweep warning disagrees with the host's too_fast", changes)
        if args.expect_too_fast and not out["sweep_warnings"]:
            fail("the sweep was too fast and the page never warned", hook()["status"]["sweep"])

    finally:
        d.quit()
    print(json.dumps(out))


if __name__ == "__main__":
    main()
