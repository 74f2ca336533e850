"""``prosthesis drop``: simulate the paper's passive prosthesis drop (§3) and report or plot it.

Examples::

    prosthesis drop                          # the paper's case, a table of metrics
    prosthesis drop --json                   # the same as JSON
    prosthesis drop --set eps=0.5 --set xi=1.0 --plot fig5.png
    prosthesis drop --method lcp --h 0.0005 --json   # the same drop on the LCP time-stepper
"""

from __future__ import annotations

import argparse
import os
import sys

from prosthesis_env import strict_json
from prosthesis_env.config import parse_assignments
from prosthesis_env.model.drop_model import DropParams

__all__ = ["add_cli", "run", "plot_figure5"]


def add_cli(subparsers) -> None:
    """Register the ``drop`` sub-command on the top-level parser's ``subparsers``."""
    from . import args

    parser = subparsers.add_parser(
        "drop",
        help="simulate the paper's passive prosthesis drop (two bodies, spring-damper, ground impact)",
        description=(
            "Drop the paper's two-body prosthesis (base q0, stump q1, spring k and damper beta) "
            "from 0.1 m and report the impact metrics: stump deceleration, spring compression, "
            "energy. Defaults are the paper's numbers (Bravo & Rengifo 2014, section 3.5); k and "
            "beta default to the section 3.4 design formulas."
        ),
    )
    parser.add_argument(
        "--method",
        choices=("event", "lcp"),
        default="event",
        help="event: hybrid event-driven simulation with scipy solve_ivp (eqs. 1-7); "
        "lcp: velocity-impulse time stepping with a Lemke LCP per step on the in-house stepper "
        "(paper section 4.1; its peak_stump_decel_g is the stump acceleration low-passed at 30 Hz, "
        "like an accelerometer, the raw one-step figure is peak_stump_decel_raw_g); default: event",
    )
    parser.add_argument(
        "--h",
        dest="h",
        type=args.time_step(),
        default=None,
        metavar="SECONDS",
        help=f"time step of --method lcp in s, in (0, {args.MAX_STEP_S:g}] (default 0.001); not accepted "
        "with --method event",
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a drop parameter (repeatable); names: "
        + ", ".join(DropParams.field_names())
        + " (SI units; k=null / beta=null use the design formulas)",
    )
    parser.add_argument(
        "--plot",
        type=args.figure_file,
        metavar="FILE.png",
        default=None,
        help="write the paper's Figure 5 (a: positions q0, q1; b: velocities q0', q1' vs time) "
        "to this image file",
    )
    parser.add_argument(
        "--json",
        action="store_true",
        help="print the metrics as one JSON object instead of a table",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``prosthesis drop``; returns the exit code (2 for a method that is not available)."""
    from prosthesis_env import drop

    params = DropParams.from_overrides(parse_assignments(args.overrides))
    simulate = getattr(drop, drop.METHODS[args.method])
    options = {}
    h = getattr(args, "h", None)
    if h is not None:
        if args.method != "lcp":
            print(f"prosthesis drop: --h applies to --method lcp only (got --method {args.method})",
                  file=sys.stderr)
            return 2
        options["h"] = h
    try:
        result = simulate(params, **options)
    except NotImplementedError as exc:
        print(f"prosthesis drop: --method {args.method}: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:  # e.g. a step too coarse for the accelerometer filter
        print(f"prosthesis drop: --method {args.method}: {exc}", file=sys.stderr)
        return 2
    except RuntimeError as exc:  # PhysicsError or an integrator failure
        print(f"prosthesis drop: --method {args.method}: simulation failed: {exc}", file=sys.stderr)
        return 1
    metrics = result.metrics()
    if args.plot:
        try:
            plot_figure5(result, args.plot)
        except (OSError, ValueError) as exc:
            print(f"prosthesis drop: --plot {args.plot}: {exc}", file=sys.stderr)
            return 1
    if args.json:
        print(strict_json.dumps(metrics, indent=2))
    else:
        print(_table(metrics))
        if args.plot:
            print(f"figure written to {args.plot}")
    return 0


def _table(metrics: dict) -> str:
    width = max(len(k) for k in metrics)
    lines = []
    for key, value in metrics.items():
        if isinstance(value, float):
            text = f"{value:.6g}"
        elif value is None:
            text = "-"
        else:
            text = str(value)
        lines.append(f"{key:<{width}}  {text}")
    return "\n".join(lines)


def plot_figure5(result, path: str) -> None:
    """Draw the paper's Figure 5 from ``result`` and write it atomically to ``path``.

    (a) heights q0 (base) and q1 (stump) in m, with the ground contact height d1 and the
    0.40 m "rigid spring" limit the paper checks; (b) velocities q0', q1' in m/s.  Every impact
    is marked with a vertical line.  The image is written to a temporary file in the same folder
    and moved into place, so a reader never sees a half-written file.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    p = result.params
    fig = Figure(figsize=(7.0, 7.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax_q, ax_v = fig.subplots(2, 1, sharex=True)
    ax_q.plot(result.t, result.q0, label="q0 (base)")
    ax_q.plot(result.t, result.q1, label="q1 (stump)")
    ax_q.axhline(p.d1, color="0.5", lw=0.8, ls=":", label=f"ground contact, q0 = d1 = {p.d1:g} m")
    rigid = p.d1 + p.d2 + p.d4 + 0.6 * p.l0
    ax_q.axhline(rigid, color="tab:red", lw=0.8, ls="--", label=f"spring 40 % compressed, q1 = {rigid:.3g} m")
    ax_v.plot(result.t, result.v1, color="tab:orange", label="q1' (stump)")
    ax_v.plot(result.t, result.v0, color="tab:blue", ls="--", label="q0' (base)")
    ax_v.axhline(0.0, color="0.5", lw=0.8)
    for i, e in enumerate(result.impacts):
        for ax in (ax_q, ax_v):
            ax.axvline(e.t, color="k", lw=0.7, ls="--", alpha=0.6 if i else 0.9,
                       label=(f"impact, t = {e.t:.4f} s" if i == 0 and ax is ax_q else None))
    ax_q.set_ylabel("height (m)")
    ax_q.set_title(f"(a) positions ({result.method} method)")
    ax_v.set_ylabel("velocity (m/s)")
    ax_v.set_xlabel("time t (s)")
    ax_v.set_title("(b) velocities")
    ax_q.legend(loc="upper right", fontsize=8)
    ax_v.legend(loc="lower right", fontsize=8)
    for ax in (ax_q, ax_v):
        ax.grid(True, alpha=0.3)
    fig.suptitle(
        f"Passive prosthesis drop: k = {p.k_value:.0f} N/m, beta = {p.beta_value:.0f} N·s/m, "
        f"eps = {p.eps:g}",
        fontsize=10,
    )

    from ..atomic import atomic_path

    ext = os.path.splitext(os.fspath(path))[1].lstrip(".").lower() or "png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=ext, dpi=120)
