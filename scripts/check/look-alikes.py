#!/usr/bin/env python3
"""Counts a pack's episodes whose goal names an object that has a look-alike in its scene: an object of another
category, of the same colour, drawn the same way (the same arm of `object_parts` in envs/house/src/render/model.rs,
whose parts MuJoCo's MJCF mirrors) and within TOL of its size in every dimension (sorted, from the catalogue).
With labels off (`--labels off`) such a target cannot be told apart by sight. The drawing groups below are
model.rs's; change them with it.

usage: look-alikes.py PACK.jsonl [--tol 0.3]
"""

import argparse
import collections
import json
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[2]
# Categories that share one drawing in model.rs (the others each have their own).
SAME_DRAWING = [
    ("fridge", "cabinet"),  # a door with an upright handle (a drawer has fronts and bars)
    ("microwave", "oven"),  # a window and an indicator
    ("lamp", "desk_lamp"),  # a pole and a shade
    ("book", "bread", "counter", "shelf", "knife", "lettuce", "plate", "potato", "remote", "tomato"),  # a box
]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("pack", type=pathlib.Path)
    parser.add_argument("--tol", type=float, default=0.3, help="largest relative size difference per dimension")
    args = parser.parse_args()
    drawing = {c: group[0] for group in SAME_DRAWING for c in group}
    source = (ROOT / "envs/house/src/catalogue.rs").read_text()
    sizes = {m[0]: sorted(map(float, m[1:4])) for m in re.findall(r'"([a-z_]+)", \[([0-9.]+), ([0-9.]+), ([0-9.]+)\]', source)}

    def alike(a, b):
        same = drawing.get(a, a) == drawing.get(b, b)
        return same and all(abs(x - y) / max(x, y) < args.tol for x, y in zip(sizes[a], sizes[b]))

    def ids(value, out):
        if isinstance(value, dict):
            for v in value.values():
                ids(v, out)
        elif isinstance(value, list):
            for v in value:
                ids(v, out)
        elif isinstance(value, str) and re.fullmatch(r"[a-z_]+_\d+", value):
            out.append(value)

    found, total, pairs = collections.Counter(), collections.Counter(), collections.Counter()
    for line in args.pack.read_text().splitlines():
        e = json.loads(line)
        objects = {o["id"]: o for o in e["scene"]["objects"]}
        targets = []
        ids(e.get("goal"), targets)
        targets = [t for t in dict.fromkeys(targets) if t in objects]
        if not targets:
            continue
        total[e["family"]] += 1
        hit = False
        for t in targets:
            o = objects[t]
            for p in objects.values():
                if p["category"] != o["category"] and p["colour"] == o["colour"] and alike(o["category"], p["category"]):
                    hit = True
                    pairs[tuple(sorted((o["category"], p["category"])))] += 1
        found[e["family"]] += hit
    print(f"{sum(found.values())} of {sum(total.values())} episodes with object targets have a look-alike (tol {args.tol})")
    for family in sorted(total):
        print(f"  {family}: {found[family]} of {total[family]}")
    for pair, n in pairs.most_common():
        print(f"  {pair[0]} / {pair[1]}: {n}")


if __name__ == "__main__":
    main()
