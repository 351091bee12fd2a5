#!/usr/bin/env python3
"""The corpus table: every fixture of tests/fixtures/corpus through `analyze` and `verify`
with one formcage binary, one row per part (vertices, analyze and surface time, report
size, verify ok / miss / fault, endings, worst penetration and |plates - G| as fractions
of the part's diameter D).

    scripts/corpus_table.py [--bin target/release/formcage] [--starts 4] [--basins 10]
                            [--only NAME,...] [--json OUT.json]

The gripper is the corpus rule (tests/it/corpus.rs): point fingers at -w/4, w/4 on both
plates, w the part's extent along x, about its area centroid. Prints a Markdown table.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CORPUS = os.path.join(ROOT, "tests", "fixtures", "corpus")


def manifest():
    with open(os.path.join(CORPUS, "manifest.tsv")) as f:
        rows = [line.rstrip("\n").split("\t") for line in f if line.strip()]
    return [r[0] for r in rows[1:]]


def run(cmd):
    t0 = time.monotonic()
    p = subprocess.run(cmd, capture_output=True, text=True)
    return p, time.monotonic() - t0


def diameter(v):
    # The hull would do; parts here have at most a few thousand vertices.
    hull = convex_hull(v)
    return max(math.dist(a, b) for a in hull for b in hull)


def convex_hull(pts):
    pts = sorted(map(tuple, pts))
    if len(pts) < 3:
        return pts

    def half(points):
        out = []
        for p in points:
            while len(out) >= 2:
                (ax, ay), (bx, by) = out[-2], out[-1]
                if (bx - ax) * (p[1] - ay) - (by - ay) * (p[0] - ax) <= 0:
                    out.pop()
                else:
                    break
            out.append(p)
        return out

    lower, upper = half(pts), half(reversed(pts))
    return lower[:-1] + upper[:-1]


def row(binary, name, starts, basins, tmp):
    path = os.path.join(CORPUS, name)
    part_json = os.path.join(tmp, "part.json")
    p, _ = run([binary, "import", path, "--out", part_json] if not name.endswith(".json")
               else ["cp", path, part_json])
    if p.returncode != 0:
        return {"part": name, "error": p.stderr.strip().splitlines()[-1]}
    with open(part_json) as f:
        verts = json.load(f)["vertices"]
    xs = [v[0] for v in verts]
    w = max(xs) - min(xs)
    fingers = f"{-w / 4},{w / 4},{-w / 4},{w / 4}"
    out = os.path.join(tmp, "analysis")
    p, t_analyze = run([binary, "analyze", "--object", part_json, f"--fingers={fingers}",
                        "--out", out])
    if p.returncode != 0:
        return {"part": name, "error": p.stderr.strip().splitlines()[-1]}
    with open(os.path.join(out, "surface.json")) as f:
        surface = json.load(f)
    report_bytes = os.path.getsize(os.path.join(out, "report.json"))
    with open(os.path.join(out, "report.json")) as f:
        report = json.load(f)
    vout = os.path.join(tmp, "verify")
    p, t_verify = run([binary, "verify", "--report", out, "--starts", str(starts),
                       "--basins", str(basins), "--out", vout])
    if p.returncode != 0:
        return {"part": name, "error": p.stderr.strip().splitlines()[-1]}
    with open(os.path.join(vout, "verify.json")) as f:
        ver = json.load(f)
    d = diameter(report["part"]["vertices"])
    s = ver["summary"]
    sq = ver["squeezes"]
    funnel = [q for q in sq if q["start_kind"] == "funnel"]
    return {
        "part": name,
        "vertices": len(report["part"]["vertices"]),
        "basins": len(report["basins"]),
        "analyze_s": round(t_analyze, 2),
        "surface_s": surface.get("timing", {}).get("evaluate_s"),
        "report_kib": round(report_bytes / 1024),
        "squeezes": len(sq),
        "ok": sum(1 for q in sq if q["ok"]),
        "funnel_ok": sum(1 for q in funnel if q["ok"]),
        "funnel": len(funnel),
        "faults": s.get("engine_faults", "-"),
        "endings": s.get("endings", {}),
        "worst_pen_D": (s["worst_penetration"] / d) if "worst_penetration" in s else None,
        "worst_plates_g_D": (s["worst_plate_minus_g"] / d)
        if "worst_plate_minus_g" in s else None,
        "verify_s": round(t_verify, 2),
    }


def fmt(x):
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.1e}"
    return str(x)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=os.path.join(ROOT, "target", "release", "formcage"))
    ap.add_argument("--starts", type=int, default=4)
    ap.add_argument("--basins", type=int, default=10)
    ap.add_argument("--only", default="")
    ap.add_argument("--json", default="")
    a = ap.parse_args()
    names = manifest()
    if a.only:
        keep = a.only.split(",")
        names = [n for n in names if any(k in n for k in keep)]
    rows = []
    print("| part | vertices | basins | analyze s | report KiB | squeezes | ok | funnel ok "
          "| faults | endings | worst pen / D | worst plates-G / D | verify s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name in names:
        with tempfile.TemporaryDirectory() as tmp:
            r = row(a.bin, name, a.starts, a.basins, tmp)
        rows.append(r)
        if "error" in r:
            print(f"| {name} | error: {r['error']} |")
        else:
            endings = " ".join(f"{k} {v}" for k, v in sorted(r["endings"].items()))
            print(f"| {name} | {r['vertices']} | {r['basins']} | {r['analyze_s']} "
                  f"| {r['report_kib']} | {r['squeezes']} | {r['ok']} "
                  f"| {r['funnel_ok']}/{r['funnel']} | {r['faults']} | {endings} "
                  f"| {fmt(r['worst_pen_D'])} | {fmt(r['worst_plates_g_D'])} | {r['verify_s']} |")
        sys.stdout.flush()
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
