#!/usr/bin/env python3
"""Regenerates config/mealassist.toml and the key tables of docs/configuration.md from
`build/mealassist run --print-config` (the program's own key table). Run after adding a key."""
import re
import subprocess
import sys
from pathlib import Path

root = Path(__file__).resolve().parent.parent
binary = sys.argv[1] if len(sys.argv) > 1 else str(root / "build" / "mealassist")
toml = subprocess.run([binary, "run", "--print-config"], check=True, capture_output=True, text=True).stdout
(root / "config" / "mealassist.toml").write_text(toml)

rows, section, doc = [], None, ""
for line in toml.split("\n"):
    if line.startswith("["):
        section = line.strip("[]")
    elif line.startswith("# ") and section:
        doc = line[2:]
    elif section and (m := re.match(r"(\w+) = (.*)", line)):
        d = re.match(r"(.*) \(([^()]*)\)$", doc)
        text, unit_range = (d.group(1), d.group(2)) if d else (doc, "")
        unit, rng = unit_range.split(", ", 1) if ", " in unit_range else ("", unit_range)
        rows.append((section, f"{section}.{m.group(1)}", m.group(2), unit, rng, text))

doc_path = root / "docs" / "configuration.md"
head = doc_path.read_text().split("\n## [", 1)[0].rstrip() if doc_path.exists() else "# Configuration"
out, current = [head, ""], None
for section, key, value, unit, rng, text in rows:
    if section != current:
        out += ["", f"## [{section}]", "", "| key | default | unit | range | meaning |", "|---|---|---|---|---|"]
        current = section
    out.append(f"| `{key}` | `{value}` | {unit} | {rng} | {text} |")
out += ["", "Limits on files (configuration 256 kB, scene scripts 1 MB, images, models) are in",
        "[reliability.md](reliability.md).", ""]
doc_path.write_text("\n".join(out))
