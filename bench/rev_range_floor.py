"""The rev err that a reader who knows every revolute joint's angle exactly would still make, because θ' is
measured against each object's own declared range, which a cloud does not show.

θ' = (q − lower) / (upper − lower), and rev err is |θ'_predicted − θ'| · (upper − lower) in degrees, as
`eval::metrics` computes it. The reader here knows q (the angle from the mesh's modelled pose) and, for the
range, takes the one pair (lower, upper) per category, on a 10° grid, that does best on the category's other
objects (each object left out in turn). q is uniform within the range, as the captures draw it. The reader is
optimistic: a real one must also read q from the cloud.

    python3 bench/rev_range_floor.py [FOLDER]        # default ../shared/partnet-mobility

Plain Python, no packages. The category is each object's `meta.json` `model_cat`.
"""

import json
import math
import os
import sys
import xml.etree.ElementTree as ET
from collections import defaultdict

GRID = range(-240, 281, 10)


def revolute_ranges(urdf):
    """(lower, upper) in degrees of every revolute joint with a finite, non-empty range."""
    ranges = []
    for joint in ET.parse(urdf).getroot().iter("joint"):
        limit = joint.find("limit")
        if joint.get("type") != "revolute" or limit is None:
            continue
        try:
            lower, upper = float(limit.get("lower")), float(limit.get("upper"))
        except (TypeError, ValueError):
            continue
        if math.isfinite(lower) and math.isfinite(upper) and upper > lower:
            ranges.append((math.degrees(lower), math.degrees(upper)))
    return ranges


def mean_error(lower, upper, guess_lower, guess_upper, steps):
    """Mean |θ'_guess − θ'| · span (degrees) over q uniform in [lower, upper]."""
    total = 0.0
    for k in range(steps):
        q = lower + (upper - lower) * (k + 0.5) / steps
        truth = (q - lower) / (upper - lower)
        guess = min(1.0, max(0.0, (q - guess_lower) / (guess_upper - guess_lower)))
        total += abs(guess - truth) * (upper - lower)
    return total / steps


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.join("..", "shared", "partnet-mobility")
    objects = defaultdict(list)
    for name in sorted(os.listdir(root)):
        folder = os.path.join(root, name)
        if not os.path.isdir(folder):
            continue
        try:
            with open(os.path.join(folder, "meta.json")) as f:
                category = json.load(f)["model_cat"]
            ranges = revolute_ranges(os.path.join(folder, "mobility.urdf"))
        except (OSError, KeyError, ValueError, ET.ParseError) as e:
            print(f"skipped {folder}: {e}", file=sys.stderr)
            continue
        if ranges:
            objects[category].append(ranges)
    print("| category | objects | revolute joints | rev err with q known, range guessed (°) |")
    print("|---|---|---|---|")
    total, count = 0.0, 0
    for category in sorted(objects):
        members = objects[category]
        errors = []
        for i, ranges in enumerate(members):
            others = [r for k, rs in enumerate(members) if k != i for r in rs]
            if not others:
                continue
            _, lower, upper = min(
                (sum(mean_error(lo, hi, a, b, 16) for lo, hi in others) / len(others), a, b)
                for a in GRID
                for b in GRID
                if b > a + 5
            )
            errors += [mean_error(lo, hi, lower, upper, 64) for lo, hi in ranges]
        if errors:
            total, count = total + sum(errors), count + len(errors)
            print(f"| {category} | {len(members)} | {len(errors)} | {sum(errors) / len(errors):.1f} |")
    if count:
        print(f"| all | | {count} | {total / count:.1f} |")


if __name__ == "__main__":
    main()
