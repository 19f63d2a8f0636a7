"""Sheet thickness: accuracy of the neutral-surface blanks and what the offset costs.

    PYTHONPATH=. python benchmarks/thickness.py [--repeat 3]

Prints, for the bent plate of issue 21 (CAD solid and mesh, inner and outer side) and for the
cone sector of the mesh path at three resolutions, the error against the exact development
and the time with and without the thickness.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))


def _median_time(fn, repeat):
    out, times = None, []
    for _ in range(repeat):  # one per run
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, statistics.median(times)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3)
    a = p.parse_args(argv)
    from test_thickness import R_IN, T, developed, extrude, length_width, profile

    from rreo_core.blank import develop

    print("| case | K | length error mm | s with thickness | s without |")
    print("|---|---|---|---|---|")
    try:
        from test_cad_thickness import bent_plate, inner_faces, outer_faces

        from rreo_core.cad.cadquery import flatten_faces

        part = bent_plate()
        for name, faces in (("CAD inner faces, auto", inner_faces(part)), ("CAD outer faces, auto", outer_faces(part))):
            b, ts = _median_time(lambda: flatten_faces(part, faces, thickness="auto", k_factor=0.44), a.repeat)
            _, t0 = _median_time(lambda: flatten_faces(part, faces), a.repeat)
            print(f"| {name} | 0.44 | {length_width(b)[0] - developed(0.44):+.4f} | {ts:.2f} | {t0:.2f} |")
    except ImportError:
        print("| CAD | - | CadQuery not installed | | |")
    for side in ("inner", "outer"):
        mesh = extrude(profile(R_IN if side == "inner" else R_IN + T, 0.0 if side == "inner" else T))
        b, ts = _median_time(lambda: develop(mesh, thickness=T, k_factor=0.44, side=side), a.repeat)
        _, t0 = _median_time(lambda: develop(mesh), a.repeat)
        print(f"| mesh {side} side | 0.44 | {length_width(b)[0] - developed(0.44):+.4f} | {ts:.2f} | {t0:.2f} |")

    from surfaces import cone_patch

    print("\n| cone sector, mesh path, segments | area error mm^2 | perimeter error mm |")
    print("|---|---|---|")
    r1, r2, h, phi, k = 30.0, 70.0, 50.0, 2.5, 0.44
    alpha = math.atan2(r2 - r1, h)
    d = k * T
    s1, s2 = (r / math.sin(alpha) + d / math.tan(alpha) for r in (r1, r2))
    for n in (48, 96, 192):
        mesh, _ = cone_patch("quad", r1=r1, r2=r2, h=h, phi=phi, nu=n, nv=16)
        m = develop(mesh, thickness=T, k_factor=k, side="inner").metrics
        gamma = 2 * math.asin(math.sin(alpha) * math.sin(phi / n / 2))
        area = n * 0.5 * (s2 ** 2 - s1 ** 2) * math.sin(gamma)
        per = 2 * (s2 - s1) + n * 2 * math.sin(gamma / 2) * (s1 + s2)
        outer = [lp for lp in m["loops"] if lp["is_outer"]][0]
        print(f"| {n} | {m['blank_area'] - area:+.4f} | {outer['length_2d'] - per:+.4f} |")


if __name__ == "__main__":
    main()
