// The dashboard's own cost on the feeding loop: the synthetic meal (44 s) in real time,
// with the dashboard and no browser, and with two headless Chromium browsers showing the page
// the whole time, twice each in turn; each run's summary.json gives the loop's
// frame-to-command latency (both detections to the controller's answer). The browsers stand
// for two tablets: they run at nice 19 so that their own page rendering, which a tablet does
// on its own processor, does not take this machine's CPU from the loop; the server's work
// (requests, drawing, JPEG encoding) is all measured.
//
//   node bench/dashboard_latency.mjs build/mealassist [OUT_DIR]
//
// Prints a markdown table (docs/dashboard.md holds the measured one). About 3 minutes.
import { spawn } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";

const binary = process.argv[2];
const out = process.argv[3] || fs.mkdtempSync(path.join(os.tmpdir(), "mealassist-dash-bench-"));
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

async function run(name, ui, browsers) {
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
  for (const b of opened) await b.close();
  if (code !== 0) throw new Error(name + ": mealassist run exited " + code);
  const s = JSON.parse(fs.readFileSync(path.join(dir, "summary.json"), "utf8"));
  const f = s.stage_times.frame_to_command_ms;
  return { name, p50: f.p50, p90: f.p90, frames: s.frames, bites: s.bites_completed };
}

const rows = [];
for (const k of [1, 2]) {
  rows.push(await run("dashboard, no browser (" + k + ")", true, 0));
  rows.push(await run("dashboard, two browsers (" + k + ")", true, 2));
}
console.log("| run | frame-to-command p50 (ms) | p90 (ms) | pairs dropped | bites |");
console.log("|---|---|---|---|---|");
for (const r of rows)
  console.log(`| ${r.name} | ${r.p50.toFixed(2)} | ${r.p90.toFixed(2)} | ${r.frames.dropped_busy} | ${r.bites} |`);
const mean = (a) => a.reduce((x, y) => x + y, 0) / a.length;
const none = mean(rows.filter((r, i) => i % 2 === 0).map((r) => r.p50));
const two = mean(rows.filter((r, i) => i % 2 === 1).map((r) => r.p50));
const d = (two / none - 1) * 100;
console.log(`\nmedian, mean of the two runs: none ${none.toFixed(2)} ms, two browsers ${two.toFixed(2)} ms: ${d >= 0 ? "+" : ""}${d.toFixed(1)} %`);

