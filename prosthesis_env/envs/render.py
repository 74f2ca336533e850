"""Fast frames of the walking patient, drawn with numpy straight into an RGB array.

No matplotlib per frame: a :class:`Canvas` rasterises thick line segments, disks, filled
rectangles and a 3×5 pixel font by evaluating distances on each primitive's bounding box, which
takes well under a millisecond for the ~40 primitives of a frame at 400×300.
:func:`draw_walker_frame` draws the patient (sound leg blue, stump and prosthesis red, the
prosthesis spring–damper as an orange zig-zag), the ground with moving ticks, the contact forces
as green arrows and the damper state (β and k bars with their commands, numbers) as a head-up
display.  :class:`HumanViewer` shows frames in an interactive matplotlib window when a display
exists and otherwise warns once.

World to image: x forward, y up (m) → column = W/2 + (x − x_camera)·s, row = ground_row − y·s,
with ``s`` pixels per metre; the camera follows the pelvis.
"""

from __future__ import annotations

import math
import os
import sys
import warnings
from dataclasses import dataclass, field

import numpy as np
from numba import njit

__all__ = ["Canvas", "HudState", "draw_walker_frame", "draw_drop_frame", "HumanViewer"]

# ---- colours (RGB) ---------------------------------------------------------------------------
SKY = (244, 246, 250)
GROUND = (214, 204, 186)
GROUND_LINE = (110, 100, 90)
TRUNK = (70, 70, 80)
SOUND = (31, 119, 180)
PROSTHETIC = (214, 39, 40)
SPRING = (255, 140, 0)
FORCE = (44, 160, 44)
TEXT = (30, 30, 30)
BAR_BG = (220, 220, 225)
BAR_BETA = (148, 103, 189)
BAR_K = (255, 140, 0)
ALERT = (200, 0, 0)

PROSTHETIC_BODIES = frozenset({"stump", "prosthesis_link", "prosthetic_shank", "prosthetic_foot"})

# ---- a 3×5 pixel font ------------------------------------------------------------------------
_GLYPHS = {
    "0": ("###", "#.#", "#.#", "#.#", "###"), "1": (".#.", "##.", ".#.", ".#.", "###"),
    "2": ("###", "..#", "###", "#..", "###"), "3": ("###", "..#", ".##", "..#", "###"),
    "4": ("#.#", "#.#", "###", "..#", "..#"), "5": ("###", "#..", "###", "..#", "###"),
    "6": ("###", "#..", "###", "#.#", "###"), "7": ("###", "..#", ".#.", ".#.", ".#."),
    "8": ("###", "#.#", "###", "#.#", "###"), "9": ("###", "#.#", "###", "..#", "###"),
    "A": (".#.", "#.#", "###", "#.#", "#.#"), "B": ("##.", "#.#", "##.", "#.#", "##."),
    "C": (".##", "#..", "#..", "#..", ".##"), "D": ("##.", "#.#", "#.#", "#.#", "##."),
    "E": ("###", "#..", "##.", "#..", "###"), "F": ("###", "#..", "##.", "#..", "#.."),
    "G": (".##", "#..", "#.#", "#.#", ".##"), "H": ("#.#", "#.#", "###", "#.#", "#.#"),
    "I": ("###", ".#.", ".#.", ".#.", "###"), "J": ("..#", "..#", "..#", "#.#", ".#."),
    "K": ("#.#", "##.", "#..", "##.", "#.#"), "L": ("#..", "#..", "#..", "#..", "###"),
    "M": ("#.#", "###", "###", "#.#", "#.#"), "N": ("##.", "#.#", "#.#", "#.#", "#.#"),
    "O": (".#.", "#.#", "#.#", "#.#", ".#."), "P": ("##.", "#.#", "##.", "#..", "#.."),
    "Q": (".#.", "#.#", "#.#", "##.", ".##"), "R": ("##.", "#.#", "##.", "#.#", "#.#"),
    "S": (".##", "#..", ".#.", "..#", "##."), "T": ("###", ".#.", ".#.", ".#.", ".#."),
    "U": ("#.#", "#.#", "#.#", "#.#", "###"), "V": ("#.#", "#.#", "#.#", "#.#", ".#."),
    "W": ("#.#", "#.#", "###", "###", "#.#"), "X": ("#.#", "#.#", ".#.", "#.#", "#.#"),
    "Y": ("#.#", "#.#", ".#.", ".#.", ".#."), "Z": ("###", "..#", ".#.", "#..", "###"),
    ".": ("...", "...", "...", "...", ".#."), "-": ("...", "...", "###", "...", "..."),
    "+": ("...", ".#.", "###", ".#.", "..."), "=": ("...", "###", "...", "###", "..."),
    ":": ("...", ".#.", "...", ".#.", "..."), "/": ("..#", "..#", ".#.", "#..", "#.."),
    "%": ("#.#", "..#", ".#.", "#..", "#.#"), " ": ("...", "...", "...", "...", "..."),
    "(": (".#.", "#..", "#..", "#..", ".#."), ")": (".#.", "..#", "..#", "..#", ".#."),
}
_FONT = {ch: np.array([[c == "#" for c in row] for row in rows], dtype=bool) for ch, rows in _GLYPHS.items()}
_UNKNOWN = np.ones((5, 3), dtype=bool)


@njit(cache=True)
def _segment(img, x0, y0, x1, y1, r, cr, cg, cb):  # pragma: no cover - compiled
    """Set the pixels within distance r of the segment (x0, y0)-(x1, y1) (pixel centres)."""
    h, w = img.shape[0], img.shape[1]
    c0 = max(int(np.floor(min(x0, x1) - r)), 0)
    c1 = min(int(np.ceil(max(x0, x1) + r)) + 1, w)
    r0 = max(int(np.floor(min(y0, y1) - r)), 0)
    r1 = min(int(np.ceil(max(y0, y1) + r)) + 1, h)
    dx, dy = x1 - x0, y1 - y0
    L2 = dx * dx + dy * dy
    rr = r * r
    for row in range(r0, r1):
        py = row - y0
        for col in range(c0, c1):
            px = col - x0
            t = (px * dx + py * dy) / L2 if L2 > 0.0 else 0.0
            if t < 0.0:
                t = 0.0
            elif t > 1.0:
                t = 1.0
            ex, ey = px - t * dx, py - t * dy
            if ex * ex + ey * ey <= rr:
                img[row, col, 0] = cr
                img[row, col, 1] = cg
                img[row, col, 2] = cb


class Canvas:
    """An RGB image (``height`` × ``width`` × 3, uint8) with a few rasterising primitives.

    Coordinates are pixels: ``x`` column (right +), ``y`` row (down +), floats allowed.
    """

    def __init__(self, width: int = 400, height: int = 300):
        if int(width) < 16 or int(height) < 16:
            raise ValueError(f"Canvas: width and height must be >= 16 pixels, got {width}x{height}")
        self.width, self.height = int(width), int(height)
        self.image = np.zeros((self.height, self.width, 3), dtype=np.uint8)
        self._backgrounds: dict = {}
        self._glyphs: dict = {}

    def fill(self, color) -> None:
        self.image[:] = np.asarray(color, dtype=np.uint8)

    def background(self, key, draw) -> None:
        """Copy a cached background (``draw(canvas)`` fills it the first time ``key`` is seen)."""
        bg = self._backgrounds.get(key)
        if bg is None:
            draw(self)
            self._backgrounds[key] = self.image.copy()
        else:
            np.copyto(self.image, bg)

    def rect(self, x0, y0, x1, y1, color) -> None:
        """Filled axis-aligned rectangle [x0, x1) × [y0, y1) (clipped to the image)."""
        c0, c1 = max(int(round(min(x0, x1))), 0), min(int(round(max(x0, x1))), self.width)
        r0, r1 = max(int(round(min(y0, y1))), 0), min(int(round(max(y0, y1))), self.height)
        if c1 > c0 and r1 > r0:
            self.image[r0:r1, c0:c1] = color

    def line(self, x0, y0, x1, y1, color, width: float = 2.0) -> None:
        """A segment of ``width`` pixels with round caps."""
        x0, y0, x1, y1 = float(x0), float(y0), float(x1), float(y1)
        if not (math.isfinite(x0) and math.isfinite(y0) and math.isfinite(x1) and math.isfinite(y1)):
            return
        _segment(self.image, x0, y0, x1, y1, 0.5 * max(float(width), 1.0), color[0], color[1], color[2])

    def polyline(self, points, color, width: float = 2.0) -> None:
        pts = np.asarray(points, dtype=np.float64)
        for a, b in zip(pts[:-1], pts[1:]):
            self.line(a[0], a[1], b[0], b[1], color, width)

    def disk(self, x, y, radius, color) -> None:
        self.line(x, y, x, y, color, 2.0 * radius)

    def arrow(self, x0, y0, x1, y1, color, width: float = 2.0, head: float = 6.0) -> None:
        """A segment from (x0, y0) with an arrow head at (x1, y1)."""
        self.line(x0, y0, x1, y1, color, width)
        dx, dy = x1 - x0, y1 - y0
        L = float(np.hypot(dx, dy))
        if L < 1e-9:
            return
        ux, uy = dx / L, dy / L
        hl = min(head, 0.5 * L)
        for sgn in (1.0, -1.0):
            hx = x1 - hl * (ux - sgn * 0.5 * uy)
            hy = y1 - hl * (uy + sgn * 0.5 * ux)
            self.line(x1, y1, hx, hy, color, width)

    def text(self, x, y, s: str, color=TEXT, scale: int = 2) -> None:
        """Upper-case text in the 3×5 font, top-left at (x, y), ``scale`` pixels per font pixel."""
        scale = max(int(scale), 1)
        cx = int(round(x))
        y = int(round(y))
        for ch in s.upper():
            big = self._glyphs.get((ch, scale))
            if big is None:
                glyph = _FONT.get(ch, _UNKNOWN)
                big = self._glyphs[(ch, scale)] = np.repeat(np.repeat(glyph, scale, axis=0), scale, axis=1)
            r0, c0 = y, cx
            r1, c1 = r0 + big.shape[0], c0 + big.shape[1]
            rr0, cc0 = max(r0, 0), max(c0, 0)
            rr1, cc1 = min(r1, self.height), min(c1, self.width)
            if rr1 > rr0 and cc1 > cc0:
                sub = big[rr0 - r0:rr1 - r0, cc0 - c0:cc1 - c0]
                self.image[rr0:rr1, cc0:cc1][sub] = color
            cx += 4 * scale


@dataclass
class HudState:
    """What the head-up display shows (the env fills it; all SI units).

    beta, beta_command, k, k_command are normalised to the device range (−1 … 1); the raw values
    are printed beside the bars.
    """

    time_s: float = 0.0
    speed_m_s: float = 0.0
    beta: float = 0.0
    beta_command: float = 0.0
    beta_n_s_m: float = 0.0
    k: float = 0.0
    k_command: float = 0.0
    k_n_m: float = 0.0
    stump_accel_g: float = 0.0
    fell: bool = False
    message: str = ""
    extra: list = field(default_factory=list)


def _bar(canvas: Canvas, x, y, w, h, value, command, color, label: str, text: str) -> None:
    canvas.text(x, y + 1, label, TEXT, 2)
    bx = x + 12
    canvas.rect(bx, y, bx + w, y + h, BAR_BG)
    f = float(np.clip(0.5 * (value + 1.0), 0.0, 1.0)) if np.isfinite(value) else 0.0
    canvas.rect(bx, y, bx + f * w, y + h, color)
    c = float(np.clip(0.5 * (command + 1.0), 0.0, 1.0)) if np.isfinite(command) else 0.0
    canvas.line(bx + c * w, y - 2, bx + c * w, y + h + 1, TEXT, 2)
    canvas.text(bx + w + 6, y + 1, text, TEXT, 2)


def _spring_points(p0, p1, coils: int = 5, amplitude: float = 5.0):
    """A zig-zag from p0 to p1 (pixel coordinates), straight ends."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = p1 - p0
    L = float(np.hypot(*d))
    if L < 1e-6:
        return np.array([p0, p1])
    u = d / L
    nrm = np.array([-u[1], u[0]])
    pts = [p0, p0 + 0.15 * d]
    n = 2 * coils
    for i in range(n):
        t = 0.15 + 0.7 * (i + 0.5) / n
        pts.append(p0 + t * d + (amplitude if i % 2 == 0 else -amplitude) * nrm)
    pts += [p0 + 0.85 * d, p1]
    return np.array(pts)


def draw_walker_frame(canvas: Canvas, model, poses, vertices, contact_forces, hud: HudState,
                      pixels_per_m: float = 150.0, ground_row: float | None = None,
                      force_px_per_n: float = 0.08) -> np.ndarray:
    """Draw one frame of the patient on ``canvas`` and return its image (a view, not a copy).

    poses (n, 3): body frame x, y (m), angle (rad) (``LcpBackend.body_poses``); vertices (nv, 2):
    the contact vertices (m); contact_forces (nv, 2): the ground's force on each vertex,
    (tangential, normal) in N.  The prosthesis spring is the prismatic joint below the pelvis:
    it is drawn from its origin on the parent (the socket) to the child's frame origin.
    """
    W, H = canvas.width, canvas.height
    gr = 0.88 * H if ground_row is None else float(ground_row)
    s = float(pixels_per_m)
    poses = np.asarray(poses, float)
    pel = next((i for i, b in enumerate(model.bodies) if b.name == "pelvis"), 2)
    cam = float(poses[pel, 0]) if np.isfinite(poses[pel, 0]) else 0.0

    def px(x, y):
        return W / 2 + (x - cam) * s, gr - y * s

    P = poses.tolist()

    def world(b, local):
        x, y, a = P[b]
        c, sn = math.cos(a), math.sin(a)
        return x + c * local[0] - sn * local[1], y + sn * local[0] + c * local[1]

    def ground(c):
        c.fill(SKY)
        c.rect(0, gr, W, H, GROUND)
        c.rect(0, gr - 1, W, gr + 1, GROUND_LINE)

    canvas.background(("walk", gr), ground)
    tick = 0.25  # m; ticks move with the ground, a long one every metre
    first = math.floor((cam - W / (2 * s)) / tick)
    for i in range(int(W / (s * tick)) + 3):
        x = (first + i) * tick
        cx, _ = px(x, 0.0)
        canvas.rect(cx - 1, gr, cx + 1, gr + (10 if (first + i) % 4 == 0 else 5), GROUND_LINE)

    # bodies: the sound leg first, then the trunk, then the prosthetic side in front
    order = sorted(range(len(model.bodies)),
                   key=lambda b: (model.bodies[b].name in PROSTHETIC_BODIES, model.bodies[b].name == "pelvis"))
    for b in order:
        body = model.bodies[b]
        (x0, y0), (x1, y1) = body.segment
        if (x0, y0) == (x1, y1):
            continue
        color = PROSTHETIC if body.name in PROSTHETIC_BODIES else (TRUNK if body.name == "pelvis" else SOUND)
        a, c = px(*world(b, (x0, y0))), px(*world(b, (x1, y1)))
        width = 7.0 if body.name == "pelvis" else 4.0
        canvas.line(a[0], a[1], c[0], c[1], color, width)
        if "foot" in body.name:  # the foot as a triangle from the ankle
            o = px(P[b][0], P[b][1])
            canvas.line(o[0], o[1], a[0], a[1], color, 3.0)
            canvas.line(o[0], o[1], c[0], c[1], color, 3.0)
        if body.name == "pelvis":  # head above the trunk
            top = world(b, (x1, y1 + 0.11))
            hx, hy = px(*top)
            canvas.disk(hx, hy, 0.1 * s, TRUNK)
    # joints as dots
    for b in range(len(model.bodies)):
        if b > pel and model.joints[b].kind == "revolute":
            o = px(P[b][0], P[b][1])
            canvas.disk(o[0], o[1], 2.5, TEXT)
    # the prosthesis spring–damper: a prismatic joint below the pelvis
    for j, joint in enumerate(model.joints):
        if joint.kind == "prismatic" and joint.parent > pel - 1 and joint.parent >= 0 and j > pel:
            a = px(*world(joint.parent, joint.origin))
            c = px(P[j][0], P[j][1])
            canvas.polyline(_spring_points(a, c, coils=3, amplitude=max(3.0, 0.03 * s)), SPRING, 2.0)
    # contact forces
    vertices = np.asarray(vertices, float)
    forces = np.asarray(contact_forces, float)
    for (vx, vy), (ft, fn) in zip(vertices, forces):
        if not (np.isfinite(fn) and np.isfinite(ft)) or fn <= 0.0:
            continue
        a = px(vx, max(vy, 0.0))
        canvas.arrow(a[0], a[1], a[0] + force_px_per_n * ft, a[1] - force_px_per_n * fn, FORCE, 2.0)
    for vx, vy in vertices:
        a = px(vx, vy)
        canvas.disk(a[0], a[1], 2.0, TEXT)

    # head-up display
    canvas.text(6, 6, f"T {hud.time_s:5.2f} S   V {hud.speed_m_s:+.2f} M/S   A {hud.stump_accel_g:+.1f} G", TEXT, 2)
    _bar(canvas, 6, 22, 90, 9, hud.beta, hud.beta_command, BAR_BETA, "B", f"{hud.beta_n_s_m:5.0f} NS/M")
    _bar(canvas, 6, 36, 90, 9, hud.k, hud.k_command, BAR_K, "K", f"{hud.k_n_m / 1000.0:5.1f} KN/M")
    y = 50
    for line in hud.extra:
        canvas.text(6, y, str(line), TEXT, 2)
        y += 14
    if hud.fell:
        canvas.text(W - 60, 6, "FELL", ALERT, 3)
    if hud.message:
        canvas.text(6, H - 14, hud.message[:W // 8], ALERT, 2)
    return canvas.image


def draw_drop_frame(canvas: Canvas, params, q0: float, q1: float, contact: bool, time_s: float,
                    beta_n_s_m: float, k_n_m: float, compression: float, stump_decel_g: float) -> None:
    """One frame of the paper's drop (§3): the base (foot and pylon, centre ``q0``, bottom ``d1``
    below it) and the stump (centre ``q1``) on one vertical line joined by the spring–damper (an
    orange zig-zag from ``q0 + d2`` to ``q1 - d4``), the ground, and a head-up display.

    ``params``: the episode's :class:`~prosthesis_env.model.drop_model.DropParams` (m; the view
    spans 0 … ``q1_start + d3`` + 10 %).
    """
    W, H = canvas.width, canvas.height
    ground_row = H - 24
    top = max(float(params.q1) + float(params.d3), float(params.d1) + float(params.d_m) + float(params.d3)) * 1.1
    s = (ground_row - 40) / top  # pixels per metre
    cx = 0.5 * W

    def row(y):
        return ground_row - y * s

    canvas.fill(SKY)
    canvas.rect(0, ground_row, W, H, GROUND)
    canvas.line(0, ground_row, W, ground_row, GROUND_LINE, 2.0)
    half = max(0.06 * s, 6.0)
    # the base: foot and pylon
    canvas.rect(cx - half, row(q0 + params.d2), cx + half, row(q0 - params.d1), TRUNK)
    canvas.rect(cx - 1.6 * half, row(q0 - params.d1 + 0.02), cx + 1.6 * half, row(q0 - params.d1), TRUNK)
    # the spring-damper and the stump (socket)
    a, b = (cx, row(q0 + params.d2)), (cx, row(q1 - params.d4))
    canvas.polyline(_spring_points(np.array(a), np.array(b), coils=4, amplitude=max(4.0, 0.04 * s)), SPRING, 2.0)
    canvas.rect(cx - 1.4 * half, row(q1 + params.d3), cx + 1.4 * half, row(q1 - params.d4), PROSTHETIC)
    if contact:
        canvas.disk(cx, ground_row, 4.0, FORCE)
    # head-up display
    canvas.text(6, 6, f"T {time_s:5.3f} S", TEXT, 2)
    canvas.text(6, 20, f"B {beta_n_s_m:5.0f} NS/M", BAR_BETA, 2)
    canvas.text(6, 34, f"K {k_n_m / 1000.0:5.1f} KN/M", TEXT, 2)
    canvas.text(6, 48, f"C {100.0 * compression:4.1f} %", ALERT if compression > 0.4 else TEXT, 2)
    canvas.text(6, 62, f"A {stump_decel_g:+.2f} G", TEXT, 2)


def _display_available() -> bool:
    if sys.platform.startswith(("win", "darwin")):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class HumanViewer:
    """Shows frames in an interactive matplotlib window; without a display it warns once and
    does nothing (so ``render_mode="human"`` never breaks a headless run)."""

    def __init__(self, fps: float = 100.0, title: str = "ProsthesisWalk"):
        self.fps = float(fps)
        self.title = title
        self._fig = self._im = None
        self._plt = None
        self._disabled = False

    def show(self, frame: np.ndarray) -> None:
        if self._disabled:
            return
        if self._fig is None:
            if not _display_available():
                self._disable("no display found (DISPLAY/WAYLAND_DISPLAY unset)")
                return
            try:
                import matplotlib

                if matplotlib.get_backend().lower() in ("agg", "pdf", "ps", "svg", "cairo", "template"):
                    try:
                        matplotlib.use("TkAgg", force=True)
                    except Exception:  # noqa: BLE001 - any backend failure means no window
                        pass
                import matplotlib.pyplot as plt

                if matplotlib.get_backend().lower() in ("agg", "pdf", "ps", "svg", "cairo", "template"):
                    self._disable(f"matplotlib has no interactive backend ({matplotlib.get_backend()})")
                    return
                plt.ion()
                self._plt = plt
                self._fig, ax = plt.subplots(num=self.title)
                ax.set_axis_off()
                self._im = ax.imshow(frame)
                self._fig.tight_layout()
            except Exception as exc:  # noqa: BLE001
                self._disable(f"cannot open a matplotlib window: {exc}")
                return
        self._im.set_data(frame)
        self._fig.canvas.draw_idle()
        self._plt.pause(max(1e-3, 1.0 / self.fps))

    def _disable(self, why: str) -> None:
        self._disabled = True
        warnings.warn(f"render_mode='human': {why}; nothing is shown (use render_mode='rgb_array')",
                      RuntimeWarning, stacklevel=3)

    def close(self) -> None:
        if self._fig is not None and self._plt is not None:
            self._plt.close(self._fig)
        self._fig = self._im = None
