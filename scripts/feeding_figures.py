#!/usr/bin/env python3
"""Runs every built-in scene with `build/mealassist run --fast` and prints the tables of
docs/feeding.md (bites, tip errors against the scene's true mouth, reaction times, safety
outcomes, the measured opening against the drawn one, how each view's face was found,
per-stage times, memory). Usage: scripts/feeding_figures.py [OUT_DIR]"""
import json
import os
import subprocess
import sys
from pathlib import Path

root = Path(__file__).resolve().parent.parent
binary = root / "build" / "mealassist"
if len(sys.argv) > 2 or (len(sys.argv) == 2 and sys.argv[1].startswith("-")):
    # -h / --help, or anything else that is not one folder: the usage, and no run.
    print(__doc__.strip(), file=sys.stdout if sys.argv[1] in ("-h", "--help") else sys.stderr)
    sys.exit(0 if sys.argv[1] in ("-h", "--help") else 2)
out = Path(sys.argv[1] if len(sys.argv) > 1 else "/tmp/mealassist_figures")
names = [l.split()[0] for l in subprocess.run([binary, "run", "--list-scenes"], check=True, capture_output=True,
                                               text=True).stdout.splitlines() if l.strip()]
names = [n for n in names if not n.startswith("soak")]


def fmt(v, digits=1):
    return "-" if v is None else f"{v:.{digits}f}"


# A binary just linked has its pages dirty in the page cache until they are written back, and
# they would count as the run's private dirty memory.
os.sync()
summaries = {}
for n in names:
    d = out / n
    subprocess.run([binary, "run", "--scene", n, "--fast", "--no-video", "--out", str(d)], check=True,
                   capture_output=True)
    summaries[n] = json.loads((d / "summary.json").read_text())

print("| scene | bites | stand-off error mm (max) | entry error mm (max) | open -> approach ms | close -> withdraw ms | first safety event: trigger -> outcome, reaction ms | final state |")
print("|---|---|---|---|---|---|---|---|")
for n, s in summaries.items():
    done = [b for b in s["bites"] if b["completed"]]
    so = max((b["standoff_error_mm"] for b in done), default=None)
    en = max((b["entry_error_mm"] for b in done), default=None)
    op = [b["open_reaction_ms"] for b in done if b["open_reaction_ms"] is not None]
    cl = [b["close_reaction_ms"] for b in done if b["close_reaction_ms"] is not None]
    ev = s["safety_events"]
    first = f'{ev[0]["trigger"]} -> {ev[0]["outcome"]}, {ev[0]["reaction_ms"]:.0f}' if ev else "none"
    rng = lambda v: "-" if not v else f"{min(v):.0f}..{max(v):.0f}"
    print(f"| {n} | {s['bites_completed']} | {fmt(so)} | {fmt(en)} | {rng(op)} | {rng(cl)} | {first} | {s['final_state']} |")

# Each scene's frame records where the truth shows the face (read once for the tables below).
shown = {}
for n in names:
    shown[n] = []
    for line in (out / n / "events.jsonl").read_text().splitlines():
        e = json.loads(line)
        if e.get("type") == "frame" and e.get("truth", {}).get("visible"):
            shown[n].append(e)

# The opening the controller reads against the drawn mouth's, over the pairs with a measured
# opening while the truth shows the face.
print()
print("| scene | pairs | opening error median | p90 | mean (measured - drawn) |")
print("|---|---|---|---|---|")
for n in names:
    errs = [e["opening"] - e["truth"]["opening"] for e in shown[n] if e.get("opening", -1) >= 0]
    if not errs:
        continue
    a = sorted(abs(x) for x in errs)
    print(f"| {n} | {len(errs)} | {a[len(a) // 2]:.3f} | {a[int(0.9 * len(a))]:.3f} | {sum(errs) / len(errs):+.3f} |")

# How each view's face was found: tracked from the previous frame (kept on the looser tracking
# bar among them) or searched afresh, over the pairs the truth shows the face in.
print()
print("| scene | pairs | left: face found / tracked / kept on the tracking bar | right: the same |")
print("|---|---|---|---|")
for n in names:
    pairs, counts = 0, [[0, 0, 0], [0, 0, 0]]
    for e in shown[n]:
        if "views" not in e:
            continue
        pairs += 1
        for v, d in enumerate(e["views"]):
            counts[v][0] += d["face"]
            counts[v][1] += d["tracked"]
            counts[v][2] += d["kept_weak"]
    if pairs:
        cells = [" / ".join(str(c) for c in counts[v]) for v in (0, 1)]
        print(f"| {n} | {pairs} | {cells[0]} | {cells[1]} |")

m = summaries["meal"]
st = m["stage_times"]
print()
print("| stage (meal, wall time per pair) | p50 ms | p90 ms | p99 ms |")
print("|---|---|---|---|")
for k in ["detect_left_ms", "detect_right_ms", "observe_ms", "control_ms", "frame_to_command_ms"]:
    print(f"| {k[:-3]} | {st[k]['p50']:.3f} | {st[k]['p90']:.3f} | {st[k]['p99']:.3f} |")
mem = m["memory"]
print()
print(f"memory (meal): private dirty {mem[0]['private_dirty_kb']/1024:.1f} MB at start, "
      f"{max(x['private_dirty_kb'] for x in mem)/1024:.1f} MB at most, {mem[-1]['private_dirty_kb']/1024:.1f} MB at the end; "
      f"resident {mem[0]['rss_kb']/1024:.1f} / {max(x['rss_kb'] for x in mem)/1024:.1f} / {mem[-1]['rss_kb']/1024:.1f} MB")
print(f"servo: {m['servo']['commands']} commands, {m['servo']['board_frames_received']} frames received by the board, "
      f"{sum(s['servo']['board_positions_outside_limits'] for s in summaries.values())} outside the limits over all scenes")
