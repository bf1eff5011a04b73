// The caregiver's view of mealassist: polls /api/state (5 Hz) and both annotated views
// (10 Hz, the next request only after the previous image arrived), draws the rolling plots
// and the arm, and sends the controls with the token (Authorization: Bearer).
"use strict";

const $ = (id) => document.getElementById(id);
const TOKEN_KEY = "mealassist.token";
const STATE_PERIOD_MS = 200;
const FRAME_PERIOD_MS = 100;

// ---- the token: from ?token= once (then taken out of the address bar), kept in this browser
let token = "";
try { token = localStorage.getItem(TOKEN_KEY) || ""; } catch (e) { /* private mode */ }
{
  const url = new URL(window.location.href);
  const t = url.searchParams.get("token");
  if (t) {
    token = t;
    try { localStorage.setItem(TOKEN_KEY, t); } catch (e) { /* kept for this page only */ }
    url.searchParams.delete("token");
    history.replaceState(null, "", url.pathname + url.search + url.hash);
  }
}

function showToken(message, good) {
  const el = $("token-state");
  el.textContent = message || (token ? "controls unlocked in this browser" : "enter the token printed at start to use the controls");
  el.className = "result" + (good === true ? " good" : good === false ? " bad" : "");
  document.body.classList.toggle("locked", !token);
  $("token-panel").classList.toggle("hidden", !!token && good !== false);
}

$("token-change").addEventListener("click", () => {
  $("token-panel").classList.remove("hidden");
  $("token").focus();
});

$("token-form").addEventListener("submit", (e) => {
  e.preventDefault();
  token = $("token").value.trim();
  $("token").value = "";
  try { token ? localStorage.setItem(TOKEN_KEY, token) : localStorage.removeItem(TOKEN_KEY); } catch (err) { /* ignore */ }
  showToken();
});

async function fetchTimeout(url, options, ms) {
  const ctl = new AbortController();
  const timer = setTimeout(() => ctl.abort(), ms);
  try {
    return await fetch(url, Object.assign({ cache: "no-store", signal: ctl.signal }, options || {}));
  } finally {
    clearTimeout(timer);
  }
}

async function post(path, body) {
  const res = await fetchTimeout(path, {
    method: "POST",
    headers: { "Content-Type": "application/json", "Authorization": "Bearer " + token },
    body: JSON.stringify(body),
  }, 4000);
  let data = {};
  try { data = await res.json(); } catch (e) { /* not JSON */ }
  if (res.status === 401) showToken("the token was refused: enter the one printed at start", false);
  return { status: res.status, data };
}

// ---- commands
const COMMAND_WORDS = { start: "start", pause: "pause", bite_now: "one bite now", go_home: "home", estop: "EMERGENCY STOP", release: "release" };

async function command(name) {
  const out = $("command-result");
  if (!token) {
    out.textContent = "no control token: enter it below";
    out.className = "result bad";
    showToken(undefined, false);
    return;
  }
  try {
    const t0 = performance.now();
    const r = await post("/api/command", { command: name });
    const ms = Math.round(performance.now() - t0);
    if (r.status === 200) {
      out.textContent = COMMAND_WORDS[name] + ": taken by the loop (" + ms + " ms)";
      out.className = "result good";
    } else {
      out.textContent = COMMAND_WORDS[name] + ": " + (r.data.error || (r.data.taken === false ? "not taken yet" : "HTTP " + r.status));
      out.className = "result bad";
    }
  } catch (e) {
    out.textContent = COMMAND_WORDS[name] + ": no answer from the program";
    out.className = "result bad";
  }
}

for (const b of document.querySelectorAll("button[data-command]"))
  b.addEventListener("click", () => command(b.dataset.command));

// The emergency stop acts on the first touch (pointerdown), and on Enter / Space / Escape.
$("estop").addEventListener("pointerdown", (e) => { e.preventDefault(); command("estop"); });
$("estop").addEventListener("click", (e) => { if (e.detail === 0) command("estop"); });
$("release").addEventListener("click", () => command("release"));
document.addEventListener("keydown", (e) => { if (e.key === "Escape") command("estop"); });

// ---- settings
const SETTINGS = ["approach_speed_mm_s", "entry_speed_mm_s", "standoff_mm", "pause_s"];
const form = $("settings");
let settingsEdited = false;
form.addEventListener("input", () => { settingsEdited = true; });
$("settings-reset").addEventListener("click", () => { settingsEdited = false; fillSettings(lastSettings, true); });
let lastSettings = null;

function fillSettings(s, force) {
  if (!s || (settingsEdited && !force)) return;
  for (const k of SETTINGS) if (document.activeElement !== form.elements[k] || force) form.elements[k].value = s[k];
}

form.addEventListener("submit", async (e) => {
  e.preventDefault();
  const out = $("settings-result");
  const change = {};
  for (const k of SETTINGS) {
    const v = form.elements[k].value.trim();
    if (v === "") continue;
    const n = Number(v);
    if (!Number.isFinite(n)) { out.textContent = k + ": not a number"; out.className = "result bad"; return; }
    if (!lastSettings || n !== lastSettings[k]) change[k] = n;
  }
  if (Object.keys(change).length === 0) { out.textContent = "nothing changed"; out.className = "result"; return; }
  if (!token) { out.textContent = "no control token: enter it below"; out.className = "result bad"; return; }
  try {
    const r = await post("/api/settings", change);
    if (r.status === 200) {
      out.textContent = "applied";
      out.className = "result good";
      settingsEdited = false;
      lastSettings = r.data.settings;
      fillSettings(lastSettings, true);
    } else {
      out.textContent = r.data.message || r.data.error || ("HTTP " + r.status);
      out.className = "result bad";
    }
  } catch (err) {
    out.textContent = "no answer from the program";
    out.className = "result bad";
  }
});

// ---- the views: the next image only after the previous one arrived (a slow link never piles up)
function pollView(side) {
  const img = $("view-" + side);
  let url = null;
  const next = async () => {
    let wait = FRAME_PERIOD_MS;
    try {
      const res = await fetchTimeout("/api/frame/" + side + ".jpg", {}, 3000);
      if (res.ok) {
        const blob = await res.blob();
        const fresh = URL.createObjectURL(blob);
        img.src = fresh;
        if (url) URL.revokeObjectURL(url);
        url = fresh;
        img.dataset.frame = res.headers.get("X-Frame") || img.dataset.frame;
      } else {
        wait = 500;
      }
    } catch (e) {
      wait = 1000;
    }
    setTimeout(next, document.hidden ? 1000 : wait);
  };
  next();
}
pollView("left");
pollView("right");

// ---- plots
function setupCanvas(c) {
  const r = c.getBoundingClientRect();
  const dpr = window.devicePixelRatio || 1;
  const w = Math.max(50, Math.round(r.width * dpr)), h = Math.max(50, Math.round(r.height * dpr));
  if (c.width !== w || c.height !== h) { c.width = w; c.height = h; }
  const g = c.getContext("2d");
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  g.clearRect(0, 0, r.width, r.height);
  return { g, w: r.width, h: r.height };
}

function plot(canvas, t, series, opts) {
  const { g, w, h } = setupCanvas(canvas);
  const L = opts.stacked ? 8 : 44, R = 8, T = 8, B = 18;
  const n = t.length;
  g.font = "11px system-ui, sans-serif";
  g.strokeStyle = "#2a3543";
  g.strokeRect(L, T, w - L - R, h - T - B);
  if (n < 2) { g.fillStyle = "#8796a8"; g.fillText("waiting for frames", L + 8, T + 18); return; }
  const t1 = t[n - 1], t0 = Math.min(t[0], t1 - 1);
  const x = (tt) => L + (w - L - R) * (tt - t0) / (t1 - t0);
  g.fillStyle = "#8796a8";
  g.fillText((t0).toFixed(0) + " s", L, h - 4);
  g.fillText((t1).toFixed(1) + " s", w - R - 40, h - 4);
  const rows = opts.stacked ? series.length : 1;
  const rowH = (h - T - B) / rows;
  series.forEach((s, i) => {
    const vals = s.v.filter((v) => v !== null && Number.isFinite(v));
    let lo = opts.lo !== undefined ? opts.lo : Math.min(...vals), hi = opts.hi !== undefined ? opts.hi : Math.max(...vals);
    if (!vals.length) { lo = 0; hi = 1; }
    if (hi - lo < (opts.minSpan || 1e-6)) { const m = (hi + lo) / 2; lo = m - (opts.minSpan || 1) / 2; hi = m + (opts.minSpan || 1) / 2; }
    const top = T + (opts.stacked ? i : 0) * rowH;
    const y = (v) => top + rowH - 3 - (rowH - 6) * (v - lo) / (hi - lo);
    if (!opts.stacked && i === 0) {
      g.fillStyle = "#8796a8";
      g.fillText(hi.toFixed(opts.digits || 0), 2, top + 10);
      g.fillText(lo.toFixed(opts.digits || 0), 2, top + rowH - 2);
    }
    (opts.marks || []).forEach((m) => {
      if (m.v < lo || m.v > hi) return;
      g.strokeStyle = m.colour; g.setLineDash([4, 4]); g.beginPath(); g.moveTo(L, y(m.v)); g.lineTo(w - R, y(m.v)); g.stroke(); g.setLineDash([]);
    });
    g.strokeStyle = s.colour; g.lineWidth = 1.6; g.beginPath();
    let pen = false;
    for (let k = 0; k < n; ++k) {
      const v = s.v[k];
      if (v === null || !Number.isFinite(v)) { pen = false; continue; }
      if (pen) g.lineTo(x(t[k]), y(v)); else g.moveTo(x(t[k]), y(v));
      pen = true;
    }
    g.stroke(); g.lineWidth = 1;
    g.fillStyle = s.colour;
    const last = s.v[n - 1];
    const now = last !== null && Number.isFinite(last) ? last.toFixed(opts.digits || 0) : "-";
    const range = opts.stacked ? "  (" + lo.toFixed(opts.digits || 0) + " .. " + hi.toFixed(opts.digits || 0) + ")" : "";
    g.fillText(s.name + " " + now + range, L + 6 + (opts.stacked ? 0 : i * 120), top + 12);
    if (opts.stacked && i > 0) { g.strokeStyle = "#222b36"; g.beginPath(); g.moveTo(L, top); g.lineTo(w - R, top); g.stroke(); }
  });
}

// ---- the arm, from its joint angles (planar 3 links; arm frame: base at 0, +y toward the person)
function drawArm(a, mouth) {
  const { g, w, h } = setupCanvas($("arm"));
  if (!a) return;
  const [l1, l2, l3] = a.links_mm;
  const th = a.theta_deg.map((d) => d * Math.PI / 180);
  const pts = [[0, 0]];
  let ang = 0, px = 0, py = 0;
  [l1, l2, l3].forEach((l, i) => { ang += th[i]; px += l * Math.cos(ang); py += l * Math.sin(ang); pts.push([px, py]); });
  const reach = l1 + l2 + l3;
  const s = Math.min(w / (2 * reach + 40), h / (reach + 60));
  const X = (x) => w / 2 + x * s, Y = (y) => h - 24 - y * s;
  g.strokeStyle = "#263140"; g.beginPath(); g.moveTo(0, Y(0)); g.lineTo(w, Y(0)); g.stroke();
  g.fillStyle = "#8796a8"; g.font = "11px system-ui, sans-serif";
  g.fillText("person (+y)", w / 2 + 4, 12); g.fillText("cameras", w / 2 + 4, h - 4);
  if (a.home_tip_mm) {
    g.strokeStyle = "#4a5a6c"; g.strokeRect(X(a.home_tip_mm[0]) - 4, Y(a.home_tip_mm[1]) - 4, 8, 8);
    g.fillStyle = "#6a7a8c"; g.fillText("home", X(a.home_tip_mm[0]) - 34, Y(a.home_tip_mm[1]) + 4);
  }
  if (mouth && mouth.valid) {
    g.strokeStyle = "#ffd24d"; g.lineWidth = 2; g.beginPath(); g.arc(X(mouth.arm_mm[0]), Y(mouth.arm_mm[1]), 9, 0, 2 * Math.PI); g.stroke(); g.lineWidth = 1;
    g.fillStyle = "#ffd24d"; g.fillText("mouth", X(mouth.arm_mm[0]) + 12, Y(mouth.arm_mm[1]) + 4);
  }
  const colours = ["#ff9f40", "#ff9f40", "#40e0ff"];
  for (let i = 0; i < 3; ++i) {
    g.strokeStyle = colours[i]; g.lineWidth = i === 2 ? 3 : 6; g.lineCap = "round";
    g.beginPath(); g.moveTo(X(pts[i][0]), Y(pts[i][1])); g.lineTo(X(pts[i + 1][0]), Y(pts[i + 1][1])); g.stroke();
  }
  g.lineWidth = 1;
  g.fillStyle = "#e6e9ee";
  for (let i = 0; i < 3; ++i) { g.beginPath(); g.arc(X(pts[i][0]), Y(pts[i][1]), 4, 0, 2 * Math.PI); g.fill(); }
  g.fillStyle = "#40e0ff"; g.beginPath(); g.ellipse(X(pts[3][0]), Y(pts[3][1]), 5, 8, -ang + Math.PI / 2, 0, 2 * Math.PI); g.fill();
  for (let i = 0; i < 3; ++i) {
    $("theta" + i).textContent = a.theta_deg[i].toFixed(1) + "\u00b0";
    $("count" + i).textContent = a.counts[i];
  }
}

// ---- the timeline
let lastSeq = -1;
let baseline = null;
const SAFETY = new Set(["face_lost", "head_down", "head_moved", "camera_stale", "servo_fault", "out_of_plane", "target_refused"]);

function describe(e) {
  if (e.type === "command") return { text: "command: " + (COMMAND_WORDS[e.command] || e.command) + " (from the dashboard)", cls: "command" };
  if (e.type === "settings") return { text: "settings " + (e.applied ? "applied" : "refused: " + (e.why || "")), cls: "command" };
  if (e.event === "transition") {
    const cls = e.to === "stopped" ? "stop" : SAFETY.has(e.trigger) ? "safety" : "";
    return { text: e.from + " \u2192 " + e.to + "  (" + String(e.trigger).replace(/_/g, " ") + ")", cls };
  }
  if (e.event === "baseline_ready") return { text: "mouth baseline learned: closed " + Number(e.closed).toFixed(2) + ", open " + Number(e.open).toFixed(2), cls: "" };
  if (e.event === "target_refused") return { text: "target refused: " + String(e.refusal || "").replace(/_/g, " ") + " (" + e.from + ")", cls: "safety" };
  if (e.event === "bite_done") return { text: "bite done", cls: "" };
  return { text: JSON.stringify(e), cls: "" };
}

function addEvents(list) {
  const ol = $("events");
  for (const e of list) {
    if (e.seq <= lastSeq) continue;
    lastSeq = e.seq;
    if (e.event === "baseline_ready") baseline = { closed: e.closed, open: e.open };
    const d = describe(e);
    const li = document.createElement("li");
    li.className = d.cls;
    const t = document.createElement("span");
    t.className = "t";
    t.textContent = Number(e.t).toFixed(2) + " s";
    li.append(t, document.createTextNode(d.text));
    ol.prepend(li);
  }
  while (ol.children.length > 300) ol.lastChild.remove();
}

// ---- the configuration, once
let configShown = false;
function showConfig(cfg) {
  if (configShown || !cfg) return;
  configShown = true;
  const table = $("config");
  for (const k of cfg) {
    const tr = document.createElement("tr");
    for (const v of [k.key, k.value + (k.unit ? " " + k.unit : ""), k.doc]) {
      const td = document.createElement("td");
      td.textContent = v;
      tr.append(td);
    }
    table.append(tr);
  }
}

// ---- the state
function fmt(v, d) { return v === null || v === undefined || !Number.isFinite(v) ? "-" : v.toFixed(d); }

function render(s) {
  const st = $("state");
  st.textContent = s.running ? s.state.replace(/_/g, " ") : s.state.replace(/_/g, " ") + " (run ended)";
  st.dataset.state = s.state;
  $("bites").textContent = s.bites;
  $("time").textContent = fmt(s.t_s, 1) + " s";
  $("fps").textContent = fmt(s.fps, 1);
  $("dropped").textContent = s.dropped;
  $("latency").textContent = fmt(s.latency_ms, 1) + " ms";
  $("verdict").textContent = s.verdict.replace(/_/g, " ");
  const m = s.mouth;
  $("mouth-readout").textContent = m.valid
    ? "mouth X " + fmt(m.x_mm, 0) + "  Y " + fmt(m.y_mm, 0) + "  Z " + fmt(m.z_mm, 0) + " mm, opening " + fmt(s.opening, 2)
    : "no mouth measured (" + s.verdict.replace(/_/g, " ") + ")";
  const hst = s.history;
  plot($("plot-position"), hst.t_s, [
    { name: "X", v: hst.x_mm, colour: "#ff7b7b" },
    { name: "Y", v: hst.y_mm, colour: "#7be07b" },
    { name: "Z", v: hst.z_mm, colour: "#7bb6ff" },
  ], { stacked: true, minSpan: 10 });
  const marks = baseline ? [{ v: baseline.closed, colour: "#5a6b7d" }, { v: baseline.open, colour: "#a08a3a" }] : [];
  plot($("plot-opening"), hst.t_s, [{ name: "opening", v: hst.opening, colour: "#ffd24d" }], { lo: 0, hi: 0.6, digits: 2, marks });
  drawArm(s.arm, s.mouth);
  lastSettings = s.settings;
  fillSettings(s.settings, false);
  showConfig(s.config);
  addEvents(s.events);
}

async function pollState() {
  const link = $("link");
  try {
    const res = await fetchTimeout("/api/state?since=" + lastSeq, {}, 3000);
    const s = await res.json();
    render(s);
    link.dataset.ok = s.running ? "1" : "0";
    link.textContent = s.running ? "live" : "the run has ended";
  } catch (e) {
    link.dataset.ok = "0";
    link.textContent = "no connection to the program";
  }
  setTimeout(pollState, document.hidden ? 1000 : STATE_PERIOD_MS);
}

showToken();
pollState();
window.addEventListener("resize", () => { /* the next state redraws at the new size */ });
