"""Markdown table of explore_material rounds: H/D 2 (with k, f_t) joined to H/D 1."""
import json, sys
from pathlib import Path

HERE = Path(__file__).parent
print("| variant | f_c H/D 2 [MPa] | E [GPa] | gauge peak strain | nu | k (P 4 MPa) | f_t [MPa] | f_c / f_t | f_c H/D 1 | f(1) / f(2) |")
print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
for rnd in sys.argv[1:]:
    hd2 = {json.loads(l)["name"]: json.loads(l) for l in open(HERE / f"{rnd}_hd2.jsonl")}
    try:
        hd1 = {json.loads(l)["name"]: json.loads(l) for l in open(HERE / f"{rnd}_hd1.jsonl")}
    except FileNotFoundError:
        hd1 = {}
    for name, a in hd2.items():
        b = hd1.get(name)
        f1 = f"{b['f']:.2f}" if b else ""
        q = f"{b['f'] / a['f']:.3f}" if b else ""
        ft = a.get("ft"); ratio = a.get("ratio")
        print(f"| {name} | {a['f']:.2f} | {a['E']:.2f} | {a['eps_gauge']:.5f} | {a['nu']:.3f} | "
              f"{a.get('k', '')} | {ft if ft else ''} | {ratio if ratio else ''} | {f1} | {q} |")
