// The dashboard's own cost on the feeding loop: the synthetic meal (44 s) in real time,
// with the dashboard and no browser, and with two headless Chromium browsers showing the page
// the whole time, twice each in turn; each run's summary.json gives the loop's
// frame-to-command latency (both detections to the controller's answer). The browsers stand
// for two tablets: they run at nice 19 so that their own page rendering, which a tablet does
// on its own processor, does not take this machine's CPU from the loop; the server's work
// (requests, drawing, JPEG encoding) is all measured.
//
//   node bench/dashboard_latency.mjs build/mealassist [OUT_DIR] [--clients]
//
// With --clients, instead of browsers: two HTTP clients that stream the views as the page
// does (each view every 100 ms after the previous one arrived, the state 5 times a second),
// for the whole run, against no dashboard and the dashboard with no client, twice each.
// Prints a markdown table (docs/dashboard.md holds the measured one). About 3 to 5 minutes.
import { spawn } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";

const clientsMode = process.argv.includes("--clients");
const positional = process.argv.slice(2).filter((a) => !a.startsWith("--"));
const binary = positional[0];
const out = positional[1] || fs.mkdtempSync(path.join(os.tmpdir(), "mealassist-dash-bench-"));
const chromiumPath = [process.env.CHROMIUM, "/usr/bin/chromium", "/usr/bin/chromium-browser"].find((c) => c && fs.existsSync(c));
if (!binary || !fs.existsSync(binary)) {
  console.error("usage: node bench/dashboard_latency.mjs MEALASSIST_BINARY [OUT_DIR]");
  process.exit(2);
}

// chromium at nice 19 (a wrapper the launcher runs instead of the browser)
function nicedChromium() {
  const w = path.join(out, "chromium-nice19");
  fs.writeFileSync(w, "#!/bin/sh\n# the launcher starts the browser in its own session, hence its own scheduling group: lower both\necho 19 > /proc/$$/autogroup 2>/dev/null\nexec nice -n 19 " + chromiumPath + " \"$@\"\n", { mode: 0o755 });
  return w;
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// One HTTP client streaming as the page does, until stop.done; counts what it got.
async function httpClient(base, stop, counts) {
  const every = async (what, periodMs) => {
    while (!stop.done) {
      const t0 = Date.now();
      try {
        const r = await fetch(base + what);
        const b = await r.arrayBuffer();
        if (r.ok) { counts.requests++; counts.bytes += b.byteLength; }
      } catch { counts.errors++; }
      await sleep(Math.max(0, periodMs - (Date.now() - t0)));
    }
  };
  await Promise.all([every("/api/frame/left.jpg", 100), every("/api/frame/right.jpg", 100), every("/api/state", 200)]);
}

async function run(name, ui, browsers, clients = 0) {
  const dir = path.join(out, name);
  const args = ["run", "--no-video", "--out", dir];
  if (ui) args.push("--ui", "127.0.0.1:0");
  const child = spawn(binary, args, { stdio: ["ignore", "pipe", "inherit"] });
  let stdout = "";
  const opened = [];
  const url = new Promise((resolve) => {
    child.stdout.on("data", (d) => {
      stdout += d;
      const m = stdout.match(/dashboard: (http:\S+)/);
      if (m) resolve(m[1]);
    });
  });
  const exited = new Promise((resolve) => child.on("exit", (code) => resolve(code)));
  const stop = { done: false };
  const counts = { requests: 0, bytes: 0, errors: 0 };
  const streaming = [];
  if (clients > 0) {
    const base = new URL(await url).origin;
    for (let i = 0; i < clients; ++i) streaming.push(httpClient(base, stop, counts));
  }
  if (browsers > 0) {
    const { chromium } = await import("playwright-core");
    const u = await url;
    for (let i = 0; i < browsers; ++i) {  // separate browser processes, as two tablets would be
      const b = await chromium.launch({ executablePath: nicedChromium(), headless: true, args: ["--no-sandbox", "--disable-gpu"] });
      const p = await (await b.newContext({ viewport: { width: 1280, height: 800 } })).newPage();
      await p.goto(u);
      opened.push(b);
    }
  }
  const code = await exited;
  stop.done = true;
  await Promise.all(streaming);
  for (const b of opened) await b.close();
  if (code !== 0) throw new Error(name + ": mealassist run exited " + code);
  const s = JSON.parse(fs.readFileSync(path.join(dir, "summary.json"), "utf8"));
  const f = s.stage_times.frame_to_command_ms;
  return { name, p50: f.p50, p90: f.p90, frames: s.frames, bites: s.bites_completed, requests: counts.requests };
}

const rows = [];
const mean = (a) => a.reduce((x, y) => x + y, 0) / a.length;
if (clientsMode) {
  for (const k of [1, 2]) {
    rows.push(await run("no dashboard (" + k + ")", false, 0));
    rows.push(await run("dashboard, no client (" + k + ")", true, 0));
    rows.push(await run("dashboard, two HTTP clients streaming (" + k + ")", true, 0, 2));
  }
} else {
  for (const k of [1, 2]) {
    rows.push(await run("dashboard, no browser (" + k + ")", true, 0));
    rows.push(await run("dashboard, two browsers (" + k + ")", true, 2));
  }
}
console.log("| run | frame-to-command p50 (ms) | p90 (ms) | pairs dropped | bites | requests answered |");
console.log("|---|---|---|---|---|---|");
for (const r of rows)
  console.log(`| ${r.name} | ${r.p50.toFixed(2)} | ${r.p90.toFixed(2)} | ${r.frames.dropped_busy} | ${r.bites} | ${r.requests} |`);
const pick = (re) => mean(rows.filter((r) => re.test(r.name)).map((r) => r.p50));
const none = clientsMode ? pick(/^no dashboard/) : pick(/no browser/);
const two = clientsMode ? pick(/two HTTP clients/) : pick(/two browsers/);
const d = (two / none - 1) * 100;
console.log(`\nmedian, mean of the two runs: without ${none.toFixed(2)} ms, with two ${clientsMode ? "clients" : "browsers"} ${two.toFixed(2)} ms: ${d >= 0 ? "+" : ""}${d.toFixed(1)} %`);
if (clientsMode) {
  const idle = pick(/no client/);
  console.log(`dashboard with no client ${idle.toFixed(2)} ms: ${((idle / none - 1) * 100).toFixed(1)} % against no dashboard`);
}

