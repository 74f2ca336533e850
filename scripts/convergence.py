"""Do a walk's gait figures converge as the time step halves?  (docs/walking.md: "A figure must
converge as h halves.")

Walks each patient at h and h/2 on a package gait and prints the figures side by side with their
relative change; a figure that moves by more than ``--tol`` (5 %) is marked.  The walk is chaotic
(docs/walking.md), so a moved figure says the walk's timing depends on the step, not that the
integrator is wrong.

    python scripts/convergence.py --gait wbc --patients 55:1.50,80:2.00,120:1.75 --seconds 20
"""

from __future__ import annotations

import argparse
import sys

# each figure with the absolute change below which it has not moved whatever the relative one (an SI
# near 0 changes by 100 % from 0.2 to 0.4 %)
FIGURES = {"min_total_vgrf_bw": 0.02, "min_loaded_vgrf_bw_l": 0.02, "grf_first_peak_bw_l": 0.02,
           "knee_loading_flexion_deg_l": 1.0, "knee_peak_flexion_deg_l": 1.0, "double_support_pct": 1.0,
           "step_length_si": 0.01, "step_time_si": 0.01,
           "at_torque_limit_max_pct": 0.5}  # the patient joint longest at its torque limit (gait/targets.py)


def _patients(spec: str) -> list[tuple[float, float]]:
    from prosthesis_env.errors import UsageError

    out = []
    for item in spec.split(","):
        try:
            m, h = item.split(":")
            out.append((float(m), float(h)))
        except ValueError:
            raise UsageError(f"--patients: {item!r} is not MASS_KG:HEIGHT_M") from None
    return out


def main(argv=None) -> int:
    from prosthesis_env.envs.walk_run import run_walk
    from prosthesis_env.gait.targets import Target
    from prosthesis_env.model import biped
    from prosthesis_env.resources import GAITS, gait_config_path

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--gait", default="wbc", choices=GAITS)
    ap.add_argument("--prosthesis", default="ideal", choices=("ideal", "powered", "semi_active"))
    ap.add_argument("--patients", default="55:1.50,80:2.00,120:1.75", help="MASS_KG:HEIGHT_M,...")
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--h", type=float, default=1e-3, help="the coarse step (s); the fine one is half")
    ap.add_argument("--tol", type=float, default=0.05)
    a = ap.parse_args(argv)
    from prosthesis_env.errors import UsageError

    try:
        patients = _patients(a.patients)
    except UsageError as exc:
        ap.error(str(exc))
    print(f"gait {a.gait} on {a.prosthesis}, {a.seconds:g} s, h = {a.h * 1e3:g} / {a.h * 5e2:g} ms")
    print("| patient | figure | h | h/2 | change |\n|---|---|---|---|---|")
    moved = 0
    with biped.ranges_lifted():  # the population is wider than the validated ranges
        for mass, height in patients:
            runs = []
            for h in (a.h, a.h / 2):
                ov = {"biped.patient.mass_kg": mass, "biped.patient.height_m": height, "h": h}
                m, *_ = run_walk(a.seconds, prosthesis=a.prosthesis, config=gait_config_path(a.gait), overrides=ov)
                runs.append(m)
            print(f"| {mass:g} kg / {height:.2f} m | fell | {runs[0]['fell']} | {runs[1]['fell']} | |")
            for name, atol in FIGURES.items():
                x, y = (Target(name, name).value(r) for r in runs)  # a walk's figure, or one the targets derive
                if x is None or y is None:
                    print(f"| {mass:g} kg / {height:.2f} m | {name} | {x} | {y} | |")
                    continue
                rel = abs(y - x) / max(abs(x), abs(y), 1e-9)
                out = rel > a.tol and abs(y - x) > atol
                moved += out
                print(f"| {mass:g} kg / {height:.2f} m | {name} | {x:.3g} | {y:.3g} | {100 * rel:.0f} %"
                      f"{' **moved**' if out else ''} |")
    print(f"\n{moved} figure(s) moved by more than {100 * a.tol:g} % (and their absolute tolerance) at h/2")
    return 0


if __name__ == "__main__":
    sys.exit(main())
