#!/usr/bin/env python3
"""Scores open/closed decision rules on `mealassist evaluate`'s per-face CSVs.

  scripts/opening_rules.py out/helen_unseen_0/faces_helen_unseen.csv \
      out/helen_unseen_1/faces_helen_unseen.csv [--dark DARK_0.csv DARK_1.csv]

The truth is the folder's 68 points (truth_opening > 0.15 is open); a face the method did not
find counts as closed. Prints, summed over the files, the opening's median / p90 error per file
and one Markdown row per rule: open/closed accuracy at 0.15, closed called open, clearly closed
(truth <= 0.10) called open, open called open, clearly open (truth >= 0.20) called open.
--dark: the same faces evaluated with `--set align_open_gap=0 --set align_open_rule=1` (the
thesis's dark mouth as the answer), matched by face id.
"""
import argparse
import csv
import os
import sys


def rows_of(path):
    """id -> (truth opening, method opening or None, open score or None, open answer)."""
    out = {}
    with open(path, newline="") as f:
        for raw in csv.DictReader(f):
            r = {k.replace("default+set", "default"): v for k, v in raw.items()}
            if not r.get("truth_opening"):
                continue
            found = r.get("default_found") == "1"
            o, s = r.get("default_opening", ""), r.get("default_open_score", "")
            out[r["id"]] = (float(r["truth_opening"]), float(o) if found and o else None,
                            float(s) if found and s else None, r.get("default_open") == "1")
    return out


def share(xs):
    return f"{100.0 * sum(xs) / len(xs):.1f} % ({sum(xs)}/{len(xs)})" if xs else "-"


def rule_row(name, faces, said_open):
    """The Markdown row of one rule (said_open: face id -> the rule's answer)."""
    def of(keep):
        return [said_open[k] for k, (t, *_) in faces.items() if keep(t)]
    right = [said_open[k] == (t > 0.15) for k, (t, *_) in faces.items()]
    return (f"| {name} | {100.0 * sum(right) / len(right):.1f} % | "
            f"{share(of(lambda t: t <= 0.15))} | {share(of(lambda t: t <= 0.10))} | "
            f"{share(of(lambda t: t > 0.15))} | {share(of(lambda t: t >= 0.20))} |")


def row(name, faces, said_open):
    print(rule_row(name, faces, said_open))


def self_test():
    """Six made-up faces, the last one not found: the 0.18 cut's row, counted by hand."""
    import io
    import tempfile
    text = io.StringIO()
    w = csv.writer(text)
    w.writerow(["id", "default_found", "default_opening", "default_open_score", "default_open",
                "truth_opening"])
    for i, (t, o) in enumerate([(0.0, 0.02), (0.05, 0.19), (0.12, 0.10), (0.17, 0.16),
                                (0.22, 0.21), (0.30, None)]):
        w.writerow([f"f{i}", 0 if o is None else 1, "" if o is None else o, 0.5, 0, t])
    with tempfile.NamedTemporaryFile("w", suffix=".csv", delete=False) as f:
        f.write(text.getvalue())
    faces = rows_of(f.name)
    os.unlink(f.name)
    got = rule_row("cut", faces, {k: (o or -1.0) > 0.18 for k, (t, o, s, _) in faces.items()})
    want = "| cut | 50.0 % | 33.3 % (1/3) | 50.0 % (1/2) | 33.3 % (1/3) | 50.0 % (1/2) |"
    if got != want:
        sys.exit(f"opening_rules self-test: got\n{got}\nwant\n{want}")
    print("opening_rules self-test: ok")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv", nargs="*")
    ap.add_argument("--dark", nargs="*", default=[])
    ap.add_argument("--self-test", action="store_true", help="check the counting, then exit")
    a = ap.parse_args()
    if a.self_test:
        return self_test()
    if not a.csv:
        ap.error("give the faces CSVs")
    faces = {}
    for p in a.csv:
        part = rows_of(p)
        errs = sorted(abs(o - t) for t, o, _, _ in part.values() if o is not None)
        if errs:
            print(f"{p}: {len(part)} faces, opening error median {errs[len(errs) // 2]:.3f} "
                  f"p90 {errs[int(0.9 * len(errs))]:.3f}")
        faces.update(part)
    if not faces:
        sys.exit("opening_rules: no face with a truth opening in " + " ".join(a.csv))
    dark = {}
    for p in a.dark:
        dark.update({k: v[3] for k, v in rows_of(p).items()})
    op = {k: (o if o is not None else -1.0) for k, (t, o, s, _) in faces.items()}
    sc = {k: (s if s is not None else float("-inf")) for k, (t, o, s, _) in faces.items()}
    print("\n| rule | open/closed at 0.15 | closed called open | clearly closed called open | "
          "open called open | clearly open called open |\n|---|---:|---:|---:|---:|---:|")
    for cut in (0.15, 0.18, 0.19, 0.20, 0.22, 0.25):
        row(f"opening > {cut:.2f}", faces, {k: op[k] > cut for k in faces})
    for cut in (0.15, 0.19):
        row(f"opening > {cut:.2f} and open score > 0", faces,
            {k: op[k] > cut and sc[k] > 0 for k in faces})
    row("open score > 0 alone", faces, {k: sc[k] > 0 for k in faces})
    if dark:
        missing = [k for k in faces if k not in dark]
        if missing:
            sys.exit(f"opening_rules: {len(missing)} faces missing from --dark, e.g. {missing[0]}")
        row("the dark mouth alone", faces, dark)
        row("opening > 0.19 and the dark mouth", faces, {k: op[k] > 0.19 and dark[k] for k in faces})


if __name__ == "__main__":
    main()
