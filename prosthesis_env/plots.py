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


def plot_walk(walker, frames, path, t_start=0.0):
    """The paper's Figure 7–8 analogues; both sides' hip, knee and ankle over the normalised cycle
    (mean ± SD over strides) against the normative ±1 SD bands; each side's vGRF over stance
    against the normative shape; the stump's deceleration after the prosthetic heel strike; a
    stick-figure strip of one stride.  Strides from ``t_start`` (s) on."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .gait.cycle import gait_cycle
    from .gait.metrics import STUMP_WINDOW_S, clean_events
    from .gait.normative import band, grf_shape

    s = walker.signals()
    t = s["time"]
    cfg = walker.config
    limits = {j: float(getattr(cfg.gait, f"{j}_torque_limit")) for j in ("hip", "knee", "ankle")}
    cycle = gait_cycle(s, walker.model.total_mass * 9.81, h=walker.h, t_start=t_start,
                       mass_kg=cfg.biped.patient.mass_kg, torque_limits=limits)
    F = cycle.figures
    fig = plt.figure(figsize=(14, 19))
    gs = fig.add_gridspec(6, 3, height_ratios=[1, 1, 1, 1, 1.15, 1.1])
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
    ax.plot(t, 1e2 * s["q_pylon"], color="tab:red", label="prosthesis spring length q2 (cm)")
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

    # joint angles over the normalised cycle, both sides, against the normative band
    pct = cycle.percent
    colors = {"r": "tab:red", "l": "tab:blue"}
    names = {"r": "prosthetic", "l": "sound"}
    for i, j in enumerate(("hip", "knee", "ankle")):
        ax = fig.add_subplot(gs[i, 2])
        m, sd = band(j, pct)
        ax.fill_between(pct, m - sd, m + sd, color="0.85", label="adult normative ±1 SD")
        ax.plot(pct, m, "k--", lw=1, label="adult normative mean")
        for side in ("r", "l"):
            if f"{j}_{side}" in cycle.curves:
                cm, cs = cycle.curves[f"{j}_{side}"]
                ax.fill_between(pct, cm - cs, cm + cs, color=colors[side], alpha=0.2, lw=0)
                r = cycle.figures.get(f"corr_{j}_{side}")
                extra = ""
                if j == "knee":  # the loading response: flexion after contact, and the angle at contact
                    extra = (f"; IC {F[f'knee_at_contact_deg_{side}']:.0f}°, "
                             f"LR +{F[f'knee_loading_flexion_deg_{side}']:.1f}°")
                ax.plot(pct, cm, color=colors[side], label=f"{names[side]} (r = {r:.2f}{extra})")
        unit = {"hip": "flexion +", "knee": "flexion +", "ankle": "dorsiflexion +"}[j]
        ax.set_title(f"{j} angle over the gait cycle (deg, {unit})", fontsize=9)
        ax.set_xlim(0, 100)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    ax.set_xlabel("% gait cycle (from that side's heel strike)")

    # vGRF over stance against the normative shape
    for col, side in enumerate(("r", "l")):
        ax = fig.add_subplot(gs[3, col])
        ax.plot(pct, grf_shape(pct), "k--", lw=1, label="normative")
        if side in cycle.grf:
            gm, gsd = cycle.grf[side]
            ax.fill_between(pct, gm - gsd, gm + gsd, color=colors[side], alpha=0.2, lw=0)
            raw = cycle.figures.get(f"raw_grf_peak_bw_{side}")
            ax.plot(pct, gm, color=colors[side], label=f"{names[side]} (50 Hz; raw peak {raw:.1f} BW)")
        ax.fill_between([0, 60], 0, 0.5, color="tab:purple", alpha=0.12, lw=0,
                        label=f"once loaded, no dip below 0.5 BW before 60 %: broken in "
                              f"{F[f'early_unloading_pct_{side}']:.0f} % of stances")
        ax.set_title(f"{names[side]} vertical GRF over stance (BW); {F[f'relandings_per_stance_{side}']:.2f} "
                     "relandings / stance", fontsize=9)
        ax.set_xlabel("% stance")
        ax.set_xlim(0, 100)
        ax.set_ylim(0, 1.55 * ax.get_ylim()[1])  # head-room: the legend above the curves
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6.5, loc="upper center")

    # the stump's axial deceleration over the prosthetic stride, the loading window shaded
    ax = fig.add_subplot(gs[3, 2])
    hr = hs_r[hs_r >= t_start]
    for a, b in zip(hr[:-1], hr[1:]):
        k = (t >= a) & (t < b)
        ax.plot(1e3 * (t[k] - a), s["acc_axial"][k] / 9.81, color="tab:red", lw=0.6, alpha=0.5)
    ax.axvspan(0, 1e3 * STUMP_WINDOW_S, color="tab:orange", alpha=0.15, label="loading window")
    ax.set_title("stump deceleration along the pylon (g) per prosthetic stride", fontsize=9)
    ax.set_xlabel("ms after prosthetic heel strike")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)

    # no hop: the total vGRF over the analysed strides
    ax = fig.add_subplot(gs[4, 0])
    tt, tot = cycle.total_vgrf
    if len(tt):
        k = tt <= tt[0] + 4.0  # the first 4 s of the span, readable strides
        ax.plot(tt[k], tot[k], color="k", lw=0.8, label="both feet (50 Hz)")
        ax.axhline(0.6, color="tab:green", lw=0.8, ls="--", label="0.6 BW (people's valley ≥ 0.6)")
        i = int(np.argmin(tot))
        if k[i]:
            ax.plot(tt[i], tot[i], "o", color="tab:red", ms=5, label="minimum")
        ax.set_title(f"total vGRF (BW); min over the span {F['min_total_vgrf_bw']:.2f} BW at "
                     f"t = {tt[i]:.2f} s", fontsize=9)
        ax.legend(fontsize=7, loc="upper right")
    ax.set_xlabel("t (s)")
    ax.grid(alpha=0.3)

    # toe clearance over swing, mid-swing shaded
    ax = fig.add_subplot(gs[4, 1])
    sp = np.linspace(0.0, 100.0, 101)
    ax.axvspan(100 / 3, 200 / 3, color="tab:orange", alpha=0.12, label="mid-swing")
    for side in ("r", "l"):
        if side in cycle.clearance:
            cm, cs = cycle.clearance[side]
            ax.fill_between(sp, 1e2 * (cm - cs), 1e2 * (cm + cs), color=colors[side], alpha=0.2, lw=0)
            ax.plot(sp, 1e2 * cm, color=colors[side],
                    label=f"{names[side]}: min {1e2 * F[f'min_toe_clearance_m_{side}']:.1f} cm, touches in "
                          f"{F[f'swing_ground_contact_pct_{side}']:.0f} % of swings")
    ax.axhline(1.0, color="tab:green", lw=0.8, ls="--", label="1 cm")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_title("lowest foot point above the ground over swing (cm)", fontsize=9)
    ax.set_xlabel("% swing (toe off to heel strike)")
    ax.set_xlim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")

    # the effort and timing figures, as a table
    ax = fig.add_subplot(gs[4, 2])
    ax.axis("off")

    def f(key, fmt="{:.2f}"):
        v = F.get(key)
        return "—" if v is None or not np.isfinite(v) else fmt.format(v)

    def row(label, key, fmt="{:.2f}"):
        return f"{label:16s}" + "".join(f"{f(key.format(side=sd), fmt):>10s}" for sd in ("r", "l"))

    def knee_ic_lr(sd):
        return f"{f(f'knee_at_contact_deg_{sd}', '{:.0f}')} / {f(f'knee_loading_flexion_deg_{sd}', '{:.1f}')}"

    lines = [f"{'':16s}{'prosth. r':>10s}{'sound l':>10s}",
             row("stance %", "stance_pct_{side}", "{:.1f}"),
             row("stride CV %", "stride_time_cv_pct_{side}"),
             f"{'knee IC / LR °':16s}{knee_ic_lr('r'):>10s}{knee_ic_lr('l'):>10s}",
             row("knee peak °", "knee_peak_flexion_deg_{side}", "{:.0f}"),
             "", f"{'N·m/kg':16s}{'peak':>7s}{'Δ5ms':>7s}{'@lim %':>7s}{'J/str':>6s}"]
    for side in ("r", "l"):
        for j in ("hip", "knee", "ankle"):
            lines.append(f"{j + '_' + side:16s}{f(f'peak_torque_{j}_nm_per_kg_{side}'):>7s}"
                         f"{f(f'max_torque_change_5ms_{j}_nm_per_kg_{side}'):>7s}"
                         f"{f(f'at_torque_limit_{j}_pct_{side}', '{:.1f}'):>7s}"
                         f"{f(f'positive_work_{j}_j_per_stride_{side}', '{:.0f}'):>6s}")
    lines += ["", f"mechanical CoT: patient {f('mech_cot_patient', '{:.3f}')}, prosthesis "
                  f"{f('mech_cot_prosthesis', '{:.3f}')}",
              "(patient: sound hip/knee/ankle + residual hip)"]
    ax.text(0.0, 1.0, "\n".join(lines), family="monospace", fontsize=7.5, va="top", transform=ax.transAxes)
    ax.set_title("cycle figures (docs/walking.md)", fontsize=9)

    ax = fig.add_subplot(gs[5, :])
    if len(hs_r) >= 2 and len(q):
        a, b = hs_r[-2], hs_r[-1]
        idx = np.where((tf >= a) & (tf <= b))[0]
        sel = idx[:: max(1, len(idx) // 10)]
        for n, i in enumerate(sel):
            poses = walker.sim.body_poses(q[i])
            poses = poses.copy()
            poses[:, 0] += 0.45 * n - q[i, 0] + q[sel[0], 0]
            shift = [0.45 * n - q[i, 0] + q[sel[0], 0], 0]
            draw_patient(ax, walker.model, poses, walker.sim.vertex_positions(q[i]) + shift)
        ax.axhline(0, color="k", lw=0.8)
        ax.set_aspect("equal")
        ax.set_title("One prosthetic stride (heel strike to heel strike), frames spread out; prosthesis in red")
        ax.set_yticks([])
        ax.set_xticks([])
    fig.tight_layout()
    _savefig(fig, path)
    plt.close(fig)
