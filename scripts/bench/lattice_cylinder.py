#!/usr/bin/env python3
"""Write jittered simple-cubic lattice cylinders for the scaling bench.

Spacing 1.5 mm, radii uniform in 0.71-0.75 mm, centres jittered by up to 0.01 mm, height twice
the diameter; the bench's bonding rule d < 1.2 (R1 + R2) then bonds the six face neighbours
(about 3 bonds per particle). Usage:

    scripts/bench/lattice_cylinder.py OUT_DIR
    rockdem bench --specimen OUT_DIR/lattice-1e6.csv --bonded --threads 1 --repeats 1 --steps 100 --warmup 20

Writes lattice-1e4.csv, lattice-1e5.csv and lattice-1e6.csv (about 10^4, 10^5, 10^6 spheres;
header x,y,z,radius in metres), seeded so the files are the same on every run.
"""
import math
import os
import random
import sys

SPACING_M = 1.5e-3


def write(path, target_count, rng):
    diameter = (2.0 * target_count / math.pi) ** (1.0 / 3.0)  # in spacings; height = 2 diameters
    radius, height = diameter / 2.0, int(2.0 * diameter)
    reach = int(math.ceil(radius))
    rows = []
    for k in range(height):
        for j in range(-reach, reach + 1):
            for i in range(-reach, reach + 1):
                if i * i + j * j <= radius * radius:
                    x, y, z = (c * SPACING_M + rng.uniform(-1e-5, 1e-5) for c in (i, j, k))
                    rows.append("%.9e,%.9e,%.9e,%.9e" % (x, y, z, rng.uniform(0.71e-3, 0.75e-3)))
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write("x,y,z,radius\n" + "\n".join(rows) + "\n")
    os.replace(tmp, path)
    return len(rows)


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: lattice_cylinder.py OUT_DIR")
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    rng = random.Random(3)
    for name, count in (("1e4", 1e4), ("1e5", 1e5), ("1e6", 1e6)):
        n = write(os.path.join(out, "lattice-%s.csv" % name), count, rng)
        print("lattice-%s.csv: %d spheres" % (name, n))


if __name__ == "__main__":
    main()
