"""Figures (matplotlib, Agg backend; files written atomically)."""

from __future__ import annotations

import numpy as np


def _savefig(fig, path):
    from .atomic import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)


def draw_patient(ax, model, poses, vertices=None, alpha=1.0, lw=2.0):
    """Stick figure of the model at body poses (n, 3); prosthetic segments in red."""
    prosthetic = {"stump", "prosthesis_link", "prosthetic_shank", "prosthetic_foot"}
    for b, body in enumerate(model.bodies):
        (x0, y0), (x1, y1) = body.segment
        if (x0, y0) == (x1, y1):
            continue
        c, s = np.cos(poses[b, 2]), np.sin(poses[b, 2])
        X = [poses[b, 0] + c * x0 - s * y0, poses[b, 0] + c * x1 - s * y1]
        Y = [poses[b, 1] + s * x0 + c * y0, poses[b, 1] + s * x1 + c * y1]
        ax.plot(X, Y, "-", color="tab:red" if body.name in prosthetic else "tab:blue", lw=lw, alpha=alpha)
    if vertices is not None:
        ax.plot(vertices[:, 0], vertices[:, 1], "k.", ms=3, alpha=alpha)


def plot_walk(walker, frames, path):
    """The paper's Figure 7–8 analogues, joint angles over a stride beside normative curves, and a
    stick-figure strip of one stride."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .gait.metrics import clean_events
    from .gait.normative import curve

    s = walker.signals()
    t = s["time"]
    fig = plt.figure(figsize=(13, 11))
    gs = fig.add_gridspec(4, 3, height_ratios=[1, 1, 1, 1.2])
    q = np.array([f[1] for f in frames]) if frames else np.zeros((0, 10))
    tf = np.array([f[0] for f in frames]) if frames else np.zeros(0)
    ev = clean_events(walker.events())
    hs_r = ev.heel_strikes[ev.heel_strikes[:, 1] == 0][:, 0]
    to_r = ev.toe_offs[ev.toe_offs[:, 1] == 0][:, 0]

    ax = fig.add_subplot(gs[0, :2])
    ax.plot(t, s["pelvis_y"], label="pelvis height y0 (m)")
    ax.set_ylabel("m")
    ax2 = ax.twinx()
    ax2.plot(t, s["com_vx"], color="tab:green", lw=0.8, label="forward speed (m/s)")
    ax2.set_ylabel("m/s")
    ax.set_title("Pelvis (body 0): height and forward speed (cf. paper Fig. 7)")
    ax.legend(loc="upper left", fontsize=8)
    ax2.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)

    ax = fig.add_subplot(gs[1, :2])
    ax.plot(t, 1e2 * s["pylon"], color="tab:red", label="prosthesis spring length q2 (cm)")
    for a in hs_r:
        ax.axvline(a, color="k", lw=0.5, ls="--")
    for a in to_r:
        ax.axvline(a, color="0.6", lw=0.5, ls=":")
    ax.set_ylabel("cm")
    ax.set_title("Spring length through stance (after - - prosthetic heel strike) and swing (after ·· toe off)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)

    ax = fig.add_subplot(gs[2, :2])
    if len(q):
        ax.plot(tf, np.degrees(q[:, 2] + q[:, 3]), color="tab:red", label="prosthetic thigh (world, deg)")
        ax.plot(tf, np.degrees(q[:, 2] + q[:, 3] + q[:, 5]), color="tab:orange", label="prosthetic shank (world, deg)")
    ax.set_xlabel("t (s)")
    ax.set_title("Orientation of the prosthetic leg (cf. paper Fig. 8)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)

    # joint angles over the last complete prosthetic stride, beside normative curves
    axes = [fig.add_subplot(gs[i, 2]) for i in range(3)]
    if len(hs_r) >= 2 and len(q):
        a, b = hs_r[-2], hs_r[-1]
        k = (tf >= a) & (tf <= b)
        pct = 100 * (tf[k] - a) / (b - a)
        joints = {"hip": (3, 7, 1.0), "knee": (5, 8, -1.0), "ankle": (6, 9, 1.0)}
        for ax, (name, (jr, jl, sign)) in zip(axes, joints.items()):
            ax.plot(pct, sign * np.degrees(q[k, jr]), color="tab:red", label="prosthetic")
            # the sound side's stride starts half a cycle later: shift by its own heel strike
            hs_l = ev.heel_strikes[ev.heel_strikes[:, 1] == 1][:, 0]
            if len(hs_l) >= 2:
                a2, b2 = hs_l[-2], hs_l[-1]
                k2 = (tf >= a2) & (tf <= b2)
                ax.plot(100 * (tf[k2] - a2) / (b2 - a2), sign * np.degrees(q[k2, jl]), color="tab:blue", label="sound")
            x = np.linspace(0, 100, 101)
            ax.plot(x, curve(name, x), "k--", lw=1, label="normative (approx.)")
            ax.set_title(f"{name} angle over a stride (deg)", fontsize=9)
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=7)
        axes[-1].set_xlabel("% gait cycle")

    ax = fig.add_subplot(gs[3, :])
    if len(hs_r) >= 2 and len(q):
        a, b = hs_r[-2], hs_r[-1]
        idx = np.where((tf >= a) & (tf <= b))[0]
        sel = idx[:: max(1, len(idx) // 10)]
        for n, i in enumerate(sel):
            poses = walker.sim.body_poses(q[i])
            poses = poses.copy()
            poses[:, 0] += 0.45 * n - q[i, 0] + q[sel[0], 0]
            draw_patient(ax, walker.model, poses, walker.sim.vertex_positions(q[i]) + [0.45 * n - q[i, 0] + q[sel[0], 0], 0])
        ax.axhline(0, color="k", lw=0.8)
        ax.set_aspect("equal")
        ax.set_title("One prosthetic stride (heel strike to heel strike), frames spread out; prosthesis in red")
        ax.set_yticks([])
        ax.set_xticks([])
    fig.tight_layout()
    _savefig(fig, path)
    plt.close(fig)
