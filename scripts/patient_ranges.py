#!/usr/bin/env python
"""Sweep the patient's body mass × height (and the ground friction μ) to find where the walker can be
built AND walks, at the design impedance under the default gait config (``prosthesis walk``'s
defaults, the constant controller).

Each grid cell is walked once from the nominal start and once from each of ``--seeds`` perturbed
starts with the env's reset noise (±0.01 rad on every angle, ±2 % speed; ProsthesisWalk-v1's
defaults); it holds when every walk lasts ``--seconds`` without a fall or a physics error.  Cell
codes: ``ok``; ``F`` a fall; ``E`` a physics error; ``B`` the model cannot be built (e.g. no room for
the prosthesis below a short stump).  Prints the grid and the largest mass × height rectangle of
it all of whose cells hold; then checks the documented ranges (``MASS_RANGE_KG``,
``HEIGHT_RANGE_M``, ``FRICTION_RANGE`` of :mod:`prosthesis_env.model.biped`, what the patient
config and the walk env's ``randomize`` accept): every grid cell inside them and ``--samples``
random patients (mass, height and μ uniform inside) must hold; and sweeps μ at the default patient
and the ranges' corners.  Exit status 1 if the documented ranges do not hold.
The table in docs/walking.md ("Patient ranges") comes from

    python scripts/patient_ranges.py --seconds 15 --seeds 2 --markdown
"""

from __future__ import annotations

import argparse
import itertools
import sys

import numpy as np

MASSES = (20.0, 30.0, 35.0, 40.0, 45.0, 50.0, 60.0, 75.0, 90.0, 100.0, 110.0, 120.0, 130.0, 140.0, 150.0,
          175.0, 200.0, 250.0)
HEIGHTS = (1.0, 1.1, 1.15, 1.2, 1.25, 1.3, 1.4, 1.5, 1.6, 1.75, 1.9, 2.0, 2.1, 2.2, 2.3, 2.4)
FRICTIONS = (0.1, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2, 1.5)


def walk_cell(mass: float, height: float, mu: float | None, seconds: float, seeds: int) -> str:
    """The cell's code: ok, F (fell), E (physics error) or B (cannot be built)."""
    from prosthesis_env.commands.walk import run_walk
    from prosthesis_env.errors import UsageError

    ov = {"biped.patient.mass_kg": mass, "biped.patient.height_m": height}
    if mu is not None:
        ov["biped.contact.mu"] = mu
    for seed in [None, *range(seeds)]:
        noise = (0.0, 0.0) if seed is None else (0.01, 0.02)
        try:
            out, *_ = run_walk(seconds, "constant", ov, seed=seed, angle_noise=noise[0], speed_noise=noise[1])
        except UsageError:
            return "B"
        if out["physics_error"]:
            return "E"
        if out["fell"] or out["seconds"] < seconds - 1e-6:
            return "F"
    return "ok"


def largest_rectangle(grid: dict, masses, heights) -> tuple[int, int, int, int] | None:
    """(i0, i1, j0, j1), inclusive index bounds into masses × heights, of the rectangle of most cells
    that all hold (ties: the one listed first)."""
    best, area = None, 0
    for i0, i1 in itertools.combinations_with_replacement(range(len(masses)), 2):
        for j0, j1 in itertools.combinations_with_replacement(range(len(heights)), 2):
            n = (i1 - i0 + 1) * (j1 - j0 + 1)
            if n <= area:
                continue
            if all(grid[masses[i], heights[j]] == "ok" for i in range(i0, i1 + 1) for j in range(j0, j1 + 1)):
                best, area = (i0, i1, j0, j1), n
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=15.0, help="simulated seconds per walk (default 15)")
    ap.add_argument("--seeds", type=int, default=2, help="perturbed starts per cell besides the nominal one")
    ap.add_argument("--samples", type=int, default=100,
                    help="random patients drawn inside the documented ranges, each walked like a cell")
    ap.add_argument("--markdown", action="store_true", help="Markdown tables (for docs/walking.md)")
    a = ap.parse_args(argv)
    from prosthesis_env.model import biped

    # the grid looks outside the documented ranges, which the patient config refuses: lifted for
    # the walks (a cell that cannot be built still reads B)
    with biped.ranges_lifted() as documented:
        return _report(a, documented)


def _report(a, documented) -> int:
    md = a.markdown

    def row(cells):
        text = " | ".join(f"{c:>4}" for c in cells) if md else " ".join(f"{c:>5}" for c in cells)
        print(f"| {text} |" if md else text)

    def header(cells):
        row(cells)
        if md:
            print("|" + "---|" * len(cells))

    grid = {(m, h): walk_cell(m, h, None, a.seconds, a.seeds) for m in MASSES for h in HEIGHTS}
    header(["mass kg \\ height m"] + [f"{h:.2f}" for h in HEIGHTS])
    for m in MASSES:
        row([f"{m:.0f}"] + [grid[m, h] for h in HEIGHTS])
    rect = largest_rectangle(grid, MASSES, HEIGHTS)
    if rect is not None:
        i0, i1, j0, j1 = rect
        print(f"\nlargest rectangle of grid cells that hold: mass [{MASSES[i0]:g}, {MASSES[i1]:g}] kg x "
              f"height [{HEIGHTS[j0]:g}, {HEIGHTS[j1]:g}] m")

    # the documented ranges (prosthesis_env.model.biped): every grid cell inside, random patients inside
    (m_lo, m_hi), (h_lo, h_hi), (mu_lo, mu_hi) = documented
    failures = [f"grid cell {m:g} kg, {h:g} m: {grid[m, h]}" for m in MASSES for h in HEIGHTS
                if m_lo <= m <= m_hi and h_lo <= h <= h_hi and grid[m, h] != "ok"]
    rng = np.random.default_rng(0)
    for _ in range(a.samples):
        m, h, mu = rng.uniform(m_lo, m_hi), rng.uniform(h_lo, h_hi), rng.uniform(mu_lo, mu_hi)
        code = walk_cell(m, h, mu, a.seconds, a.seeds)
        if code != "ok":
            failures.append(f"random patient {m:.1f} kg, {h:.3f} m, mu {mu:.2f}: {code}")
    print(f"\ndocumented ranges: mass [{m_lo:g}, {m_hi:g}] kg, height [{h_lo:g}, {h_hi:g}] m, "
          f"friction [{mu_lo:g}, {mu_hi:g}]: {a.samples} random patients inside and the grid cells inside: "
          + ("all hold" if not failures else f"{len(failures)} FAIL"))
    for f in failures:
        print("  " + f)

    patients = [(75.0, 1.75)] + [(m, h) for m in (m_lo, m_hi) for h in (h_lo, h_hi)]
    print("\nfriction mu at the default patient and the documented ranges' corners:")
    header(["mass kg, height m"] + [f"{mu:g}" for mu in FRICTIONS])
    lowest = 0.0
    for m, h in patients:
        cells = [walk_cell(m, h, mu, a.seconds, a.seeds) for mu in FRICTIONS]
        # the lowest μ from which every higher μ of the sweep holds
        ok_from = next((FRICTIONS[i] for i in range(len(FRICTIONS)) if all(c == "ok" for c in cells[i:])), None)
        lowest = max(lowest, ok_from if ok_from is not None else float("inf"))
        row([f"{m:g}, {h:g}"] + cells)
    print(f"\nfriction that holds at all of them: mu in [{lowest:g}, {FRICTIONS[-1]:g}]")
    return 0 if not failures and lowest <= mu_lo else 1


if __name__ == "__main__":
    sys.exit(main())
