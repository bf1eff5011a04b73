// The dashboard in a real browser: headless Chromium (Debian `chromium`) driven by
// playwright-core, against `mealassist run --ui` on the synthetic meal in real time with the
// simulated servo board.
//
//   node tests/web/dashboard.spec.mjs path/to/mealassist [OUT_DIR]
//
// Checks: the page loads (and fits 1280x800 with touch-sized controls); both views update;
// the state shown goes waiting -> approaching when the synthetic mouth opens; the emergency
// stop clicked while the arm moves is taken by the loop within 100 ms and no servo move
// follows it (the run's events.jsonl, the simulated board's record) until the release; a
// control request without the token gets 401; paths outside the assets get 404.
// Exit 0: passed; 77: skipped (no Chromium / playwright-core), said why; 1: failed.
import { spawn } from "node:child_process";
import fs from "node:fs";
import http from "node:http";
import os from "node:os";
import path from "node:path";
import { fileURLToPath } from "node:url";

const SKIP = 77;
const here = path.dirname(fileURLToPath(import.meta.url));
const binary = process.argv[2];
const outDir = process.argv[3] || fs.mkdtempSync(path.join(os.tmpdir(), "mealassist-web-"));
const TOKEN = "browser-test-token";

function log(...a) { console.log("[dashboard.spec]", ...a); }
function fail(msg) { throw new Error(msg); }
function check(cond, msg) { if (!cond) fail(msg); log("ok:", msg); }
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

function findChromium() {
  const candidates = [process.env.CHROMIUM, "/usr/bin/chromium", "/usr/bin/chromium-browser", "/usr/bin/google-chrome"];
  return candidates.find((c) => c && fs.existsSync(c));
}

async function loadPlaywright() {
  try {
    return await import("playwright-core");
  } catch (e) {
    return null;
  }
}

// A raw request: the path goes on the wire as written (a browser or fetch would fold "..").
function rawRequest(port, method, target, headers = {}, body = "") {
  return new Promise((resolve, reject) => {
    const req = http.request({ host: "127.0.0.1", port, method, path: target, headers }, (res) => {
      let data = "";
      res.on("data", (d) => { data += d; });
      res.on("end", () => resolve({ status: res.statusCode, body: data }));
    });
    req.on("error", reject);
    req.setTimeout(5000, () => req.destroy(new Error("timeout " + target)));
    req.end(body);
  });
}

function startRun() {
  if (!binary || !fs.existsSync(binary)) fail("usage: dashboard.spec.mjs MEALASSIST_BINARY [OUT_DIR] (got " + binary + ")");
  const args = ["run", "--ui", "127.0.0.1:0", "--ui-token", TOKEN, "--no-video", "--out", outDir, "--duration", "40"];
  log("starting", binary, args.join(" "));
  const child = spawn(binary, args, { stdio: ["ignore", "pipe", "pipe"] });
  let stdout = "", stderr = "";
  child.stderr.on("data", (d) => { stderr += d; });
  const url = new Promise((resolve, reject) => {
    child.stdout.on("data", (d) => {
      stdout += d;
      const m = stdout.match(/dashboard: (http:\/\/127\.0\.0\.1:(\d+)\/)\?token=(\S+)/);
      if (m) resolve({ url: m[1], port: Number(m[2]), token: m[3] });
    });
    child.on("exit", (code) => reject(new Error("mealassist run exited early (" + code + "): " + stderr)));
    setTimeout(() => reject(new Error("no dashboard URL printed within 20 s: " + stdout + stderr)), 20000);
  });
  const exited = new Promise((resolve) => child.on("exit", (code, signal) => resolve({ code, signal })));
  return { child, url, exited, stderr: () => stderr };
}

async function main() {
  const chromium = findChromium();
  if (!chromium) {
    console.log("SKIP: no Chromium found (install the Debian package `chromium`, or set CHROMIUM=/path/to/chrome)");
    return SKIP;
  }
  const pw = await loadPlaywright();
  if (!pw) {
    console.log("SKIP: playwright-core is not installed (scripts/setup.sh runs npm ci in the project root)");
    return SKIP;
  }
  // The browser first (its start is the slow part), so that the page is up before the
  // synthetic mouth first opens (4 s into the run).
  let browser = await pw.chromium.launch({ executablePath: chromium, headless: true, args: ["--no-sandbox", "--disable-gpu"] });
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 }, hasTouch: true });
  const page = await context.newPage();
  const pageErrors = [];
  page.on("pageerror", (e) => pageErrors.push(String(e)));
  // every state the page shows, in order (sampled every 10 ms)
  await page.addInitScript(() => {
    window.__states = [];
    setInterval(() => {
      const el = document.getElementById("state");
      const s = el && el.dataset.state;
      if (s && window.__states[window.__states.length - 1] !== s) window.__states.push(s);
    }, 10);
  });
  const run = startRun();
  try {
    const { url, port, token } = await run.url;
    check(token === TOKEN, "the run printed the URL and the token given with --ui-token");

    // ---- the page loads, with the token from the URL (then out of the address bar)
    const resp = await page.goto(url + "?token=" + token);
    check(resp.status() === 200, "GET / answers 200");
    await page.waitForSelector("#estop");
    check((await page.title()).includes("mealassist"), "the page has its title");
    await page.waitForFunction(() => !window.location.search.includes("token"));
    check(true, "the token was taken out of the address bar");
    await page.waitForFunction(() => document.getElementById("link").dataset.ok === "1", null, { timeout: 10000 });
    check(true, "the page reads the live state");

    // fits the tablet: the emergency stop and every control visible without scrolling, >= 44 px
    for (const sel of ["#estop", "#release", "#btn-start", "#btn-pause", "#btn-bite", "#btn-home", "#settings-apply"]) {
      const b = await page.locator(sel).boundingBox();
      check(b && b.height >= 44 && b.width >= 44, sel + " is at least 44 x 44 px (" + (b && Math.round(b.width)) + " x " + (b && Math.round(b.height)) + ")");
      check(b.y >= 0 && b.y + b.height <= 800 && b.x >= 0 && b.x + b.width <= 1280, sel + " is inside the 1280 x 800 screen");
    }
    const es = await page.locator("#estop").boundingBox();
    check(es.width >= 150 && es.height >= 60, "the emergency stop is large (" + Math.round(es.width) + " x " + Math.round(es.height) + ")");

    // ---- both views update
    const frameOf = (side) => page.$eval("#view-" + side, (img) => Number(img.dataset.frame));
    await page.waitForFunction(() => Number(document.getElementById("view-left").dataset.frame) >= 0 &&
                                     Number(document.getElementById("view-right").dataset.frame) >= 0, null, { timeout: 10000 });
    const first = { left: await frameOf("left"), right: await frameOf("right") };
    const shot1 = { left: await page.locator("#view-left").screenshot(), right: await page.locator("#view-right").screenshot() };
    await sleep(1200);
    const second = { left: await frameOf("left"), right: await frameOf("right") };
    const shot2 = { left: await page.locator("#view-left").screenshot(), right: await page.locator("#view-right").screenshot() };
    for (const side of ["left", "right"]) {
      check(second[side] > first[side] + 5, "the " + side + " view updates (frame " + first[side] + " -> " + second[side] + ")");
      check(!shot1[side].equals(shot2[side]), "the " + side + " view's image changes");
    }

    // ---- the state follows the synthetic mouth: waiting -> approaching
    const stateOf = () => page.$eval("#state", (e) => e.dataset.state);
    await page.waitForFunction(() => window.__states.includes("approaching"), null, { timeout: 20000, polling: 20 });
    const shown = await page.evaluate(() => window.__states.slice());
    log("states shown:", shown.join(" -> "));
    const iw = shown.indexOf("waiting");
    check(iw >= 0 && shown.indexOf("approaching", iw) === iw + 1,
          "the state shown goes waiting -> approaching when the mouth opens");
    check(!shown.includes("stopped"), "no stop before the test's own");
    await page.waitForSelector("#events li", { timeout: 5000 });
    const timeline = await page.$eval("#events", (e) => e.textContent);
    check(timeline.includes("waiting \u2192 approaching") && timeline.includes("mouth open confirmed"),
          "the timeline shows the transition with its reason");

    // ---- the emergency stop while the arm approaches
    await sleep(150);  // well inside the approach (it lasts about a second)
    // in the page: when the pointer went down on the button, when the answer (sent once the
    // loop took the command) arrived
    await page.evaluate(() => {
      document.getElementById("estop").addEventListener("pointerdown", () => { window.__estopDown = performance.now(); }, { capture: true });
    });
    const estopResponse = page.waitForResponse((r) => r.url().endsWith("/api/command") && r.request().method() === "POST");
    await page.click("#estop");
    const er = await estopResponse;
    const ej = await er.json();
    check(er.status() === 200 && ej.taken === true, "the emergency stop was accepted and taken by the loop");
    const clickToTaken = await page.evaluate(() => {
      const r = performance.getEntriesByType("resource").filter((e) => e.name.endsWith("/api/command")).pop();
      return r.responseEnd - window.__estopDown;
    });
    log("click -> the loop took the stop (answer in the page):", clickToTaken.toFixed(1), "ms; request -> taken in the server:", ej.wait_ms.toFixed(1), "ms");
    check(ej.wait_ms <= 100, "the loop took the emergency stop within 100 ms of the request (" + ej.wait_ms.toFixed(1) + " ms)");
    check(clickToTaken <= 100, "the loop took the emergency stop within 100 ms of the click (" + clickToTaken.toFixed(1) + " ms)");
    await page.waitForFunction(() => document.getElementById("state").dataset.state === "stopped", null, { timeout: 2000, polling: 20 });
    check(true, "the state shown is stopped");
    await sleep(1500);  // the board must stay still all this time
    check((await stateOf()) === "stopped", "still stopped 1.5 s later");

    // ---- control without the token: refused; with the wrong one too
    const noToken = await page.evaluate(async () => (await fetch("/api/command", { method: "POST", headers: { "Content-Type": "application/json" }, body: '{"command":"release"}' })).status);
    check(noToken === 401, "a command without the token gets 401");
    const wrong = await rawRequest(port, "POST", "/api/command", { "Content-Type": "application/json", Authorization: "Bearer not-the-token" }, '{"command":"release"}');
    check(wrong.status === 401, "a command with a wrong token gets 401");
    const settingsNoToken = await rawRequest(port, "POST", "/api/settings", { "Content-Type": "application/json" }, '{"pause_s":2}');
    check(settingsNoToken.status === 401, "a settings change without the token gets 401");
    check((await stateOf()) === "stopped", "the refused requests changed nothing");

    // ---- release
    const releaseResponse = page.waitForResponse((r) => r.url().endsWith("/api/command") && r.request().method() === "POST");
    await page.click("#release");
    const rr = await releaseResponse;
    check(rr.status() === 200, "the release was accepted");
    await page.waitForFunction(() => document.getElementById("state").dataset.state !== "stopped", null, { timeout: 3000 });
    check(true, "the state leaves stopped after the release (" + (await stateOf()) + ")");
    await sleep(1000);

    // ---- nothing outside the assets
    for (const target of ["/../../etc/passwd", "/assets/../CMakeLists.txt", "/assets/%2e%2e/CMakeLists.txt", "/etc/passwd", "/CMakeLists.txt"]) {
      const r = await rawRequest(port, "GET", target);
      check(r.status === 404 && !r.body.includes("root:") && !r.body.includes("cmake_minimum_required"), "GET " + target + " gets 404");
    }
    const js = await rawRequest(port, "GET", "/assets/app.js");
    check(js.status === 200 && js.body.includes("EMERGENCY STOP"), "GET /assets/app.js serves the embedded script");
    check(pageErrors.length === 0, "no script errors on the page" + (pageErrors.length ? ": " + pageErrors.join("; ") : ""));

    await browser.close();
    browser = null;
    run.child.kill("SIGINT");  // retract home, then end
    const ex = await Promise.race([run.exited, sleep(30000).then(() => null)]);
    check(ex && ex.code === 0, "the run ended cleanly (" + JSON.stringify(ex) + ")");

    // ---- the simulated board: no move from the stop (+0.1 s) until the release
    const events = fs.readFileSync(path.join(outDir, "events.jsonl"), "utf8").trim().split("\n").map((l) => JSON.parse(l));
    const estop = events.find((e) => e.type === "command" && e.command === "estop" && e.from === "view");
    check(estop !== undefined, "the run logged {type: command, command: estop, from: view} (t = " + (estop && estop.t.toFixed(3)) + " s)");
    const release = events.find((e) => e.type === "command" && e.command === "release" && e.from === "view" && e.t > estop.t);
    check(release !== undefined, "the run logged the release from the view (t = " + (release && release.t.toFixed(3)) + " s)");
    const moves = events.filter((e) => e.type === "servo" && e.op === "move");
    const before = moves.filter((e) => e.t <= estop.t && e.t > estop.t - 1.0);
    check(before.length > 0, "the arm was moving before the stop (" + before.length + " moves in the second before it)");
    const during = moves.filter((e) => e.t > estop.t + 0.1 && e.t < release.t);
    check(during.length === 0, "no servo move from 0.1 s after the stop until the release (" + during.length + " found)");
    const lastBefore = moves.filter((e) => e.t >= estop.t).map((e) => e.t).filter((t) => t < release.t);
    log("moves at or after the stop, before the release:", JSON.stringify(lastBefore));
    const after = moves.filter((e) => e.t >= release.t);
    check(after.length > 0, "the arm moves again after the release (" + after.length + " moves)");
    const stoppedTransition = events.find((e) => e.type === "controller" && e.to === "stopped" && e.t >= estop.t - 1e-9);
    check(stoppedTransition && stoppedTransition.t - estop.t < 0.1, "the controller went to stopped at the tick that took the stop");
    log("PASS");
    return 0;
  } catch (e) {
    try {
      const tl = await page.$eval("#events", (el) => el.innerText);
      console.error("[dashboard.spec] the page's timeline:\n" + tl);
    } catch (err) { /* the page is gone */ }
    console.error("[dashboard.spec] the run said:\n" + run.stderr().slice(-2000));
    throw e;
  } finally {
    if (browser) await browser.close().catch(() => {});
    if (run.child.exitCode === null && run.child.signalCode === null) {
      run.child.kill("SIGKILL");
    }
  }
}

main().then((code) => process.exit(code), (e) => {
  console.error("[dashboard.spec] FAIL:", e && e.stack ? e.stack : e);
  process.exit(1);
});
