"""The in-house backend: the compiled velocity–impulse LCP stepper (``physics.stepper``)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import dynamics as dyn
from .backend import PhysicsError, StepInfo, checked_state, joint_vector, step_failure_message
from .stepper import NCOUNTS, STATUS_NAMES, add_counts, make_workspace, pack_model, step_n_kernel

POSITION_UPDATES = ("semi-implicit", "explicit")


class KernelArrays(NamedTuple):
    """The arrays a compiled stepping loop takes from an :class:`LcpBackend` (no copies).

    ``model_f``, ``model_i``: the packed model description (``stepper.pack_model``: float and int
    parts; ``stepper.model_views`` unpacks them); ``work_f``, ``work_i``: the LCP solver's
    workspace (``stepper.make_workspace``), which also carries its warm start from one step to the
    next, so a run continues bit for bit only with the same workspace.
    """

    model_f: np.ndarray
    model_i: np.ndarray
    work_f: np.ndarray
    work_i: np.ndarray


def stack_row(stacks: dict, n: int, i: int, name: str, val: np.ndarray, who: str) -> np.ndarray:
    """Row ``i`` of ``stacks[name]``, an (n, ...) stack made at its first row (a batch of backends'
    arrays, then bound with :meth:`LcpBackend.bind_kernel_arrays` and the like), filled with
    ``val``; ``who`` names the row's owner in the error when ``val``'s shape or dtype is not the
    stack's."""
    stack = stacks.get(name)
    if stack is None:
        stack = stacks[name] = np.zeros((n, *val.shape), val.dtype)
    if stack.shape[1:] != val.shape or stack.dtype != val.dtype:
        raise ValueError(f"{who}'s {name} is {val.dtype}{val.shape}, the batch's rows {stack.dtype}{stack.shape[1:]}")
    stack[i] = val
    return stack[i]


class LcpBackend:
    """Velocity–impulse time-stepping of a :class:`MultibodyModel` with a Lemke LCP per step.

    Arguments: ``h`` step (s, default 1 ms); ``position_update`` "semi-implicit" (q⁺ = q + h v⁺,
    default) or "explicit" (the paper's q⁺ = q + h v); ``gap_tol`` (m) how close a vertex or joint
    limit must be (or come within the step) to enter the LCP; ``erp`` fraction of a penetration
    corrected per step (1 = the full φ/h of docs/model.md §3); ``raise_on_failure``: raise
    :class:`PhysicsError` on a failed step (else only report it in :class:`StepInfo`).
    """

    name = "lcp"

    def __init__(self, model, h: float = 1e-3, position_update: str = "semi-implicit",
                 gap_tol: float = 1e-3, erp: float = 1.0, lcp_tol: float = 1e-9,
                 max_pivots: int | None = None, raise_on_failure: bool = True):
        if not (np.isfinite(h) and h > 0):
            raise ValueError(f"h: time step must be finite and > 0, got {h!r}")
        if position_update not in POSITION_UPDATES:
            raise ValueError(f"position_update: choose one of {POSITION_UPDATES}, got {position_update!r}")
        self.model = model
        self.arrays = model.arrays()
        a = self.arrays
        self.n, self.nv = model.ndof, len(model.vertices)
        self.h = float(h)
        self.explicit = position_update == "explicit"
        self.gap_tol, self.erp, self.lcp_tol = float(gap_tol), float(erp), float(lcp_tol)
        lmax = self.nv + 2 * self.n + 3 * self.nv
        self.max_pivots = int(max_pivots) if max_pivots else 10 * lmax + 20
        self.raise_on_failure = raise_on_failure
        self._mf, self._mi = pack_model(a)
        self._wsf, self._wsi = make_workspace(self.n, self.nv)
        self.q = np.zeros(self.n)
        self.v = np.zeros(self.n)
        self.time = 0.0
        # the model's passive elements (prosthesis spring–damper) as a base impedance
        self.passive_K = np.zeros(self.n)
        self.passive_B = np.zeros(self.n)
        self.passive_ref = np.zeros(self.n)
        for j, k, beta, rest in model.passive:
            self.passive_K[j], self.passive_B[j], self.passive_ref[j] = k, beta, rest
        self._passive_idx = [j for j, *_ in model.passive]
        self._zeros = np.zeros(self.n)
        self._pn = np.zeros(self.nv)
        self._pt = np.zeros(self.nv)
        self._plim = np.zeros(self.n)
        self._pn_sum = np.zeros(self.nv)
        self._pt_sum = np.zeros(self.nv)
        self._counts = np.zeros(NCOUNTS, np.int64)
        self.stats = np.zeros(4)  # running max: LCP residual, penetration (m), cone violation
        self.total_counts = np.zeros(NCOUNTS, np.int64)

    # ---- state ---------------------------------------------------------------------------
    def reset(self, q, v=None, time: float = 0.0):
        q, v = checked_state(q, v, self.n)
        self.q[:] = q
        self.v[:] = v
        self.time = float(time)
        self.total_counts[:] = 0
        self.stats[:] = 0.0
        self._pn[:] = 0.0
        self._pt[:] = 0.0

    def get_state(self):
        return self.q.copy(), self.v.copy()

    def kernel_arrays(self) -> KernelArrays:
        """The packed model and the solver workspace, for compiled loops that step this backend's
        state in place (``gait.walk_kernel.walk_kernel``, ``gait.walk_batch``): :class:`KernelArrays`,
        the backend's own arrays (no copies)."""
        return KernelArrays(self._mf, self._mi, self._wsf, self._wsi)

    def bind_kernel_arrays(self, arrays: KernelArrays) -> None:
        """Take ``arrays`` (same shapes and dtypes, e.g. views of one row of a batch's stacked
        arrays, ``gait.walk_batch.WalkerBatch``) as this backend's :meth:`kernel_arrays` from now
        on; their contents are the caller's to fill."""
        arrays = KernelArrays(*arrays)
        for name, new, cur in zip(KernelArrays._fields, arrays, self.kernel_arrays()):
            if not isinstance(new, np.ndarray) or new.shape != cur.shape or new.dtype != cur.dtype:
                raise ValueError(f"bind_kernel_arrays: {name} must be {cur.dtype}{cur.shape}, got "
                                 f"{getattr(new, 'dtype', type(new).__name__)}{getattr(new, 'shape', '')}")
        self._mf, self._mi, self._wsf, self._wsi = arrays

    # ---- stepping ------------------------------------------------------------------------
    def step(self, tau=None, stiffness=None, damping=None, q_ref=None, v_ref=None, nsteps: int = 1,
             include_passive: bool = True) -> StepInfo:
        """Advance ``nsteps`` sub-steps of h under these inputs (each (n,) or None for zeros).

        ``include_passive`` adds the model's passive elements (the prosthesis spring–damper) to
        the given impedance; pass False when the caller sets that coordinate's K, B, q_ref itself.
        """
        z = self._zeros
        tau = z if tau is None else joint_vector(tau, self.n, "tau")
        K = z if stiffness is None else joint_vector(stiffness, self.n, "stiffness")
        B = z if damping is None else joint_vector(damping, self.n, "damping")
        qr = z if q_ref is None else joint_vector(q_ref, self.n, "q_ref")
        vr = z if v_ref is None else joint_vector(v_ref, self.n, "v_ref")
        if include_passive:
            K, B, qr = self.combine_passive(K, B, qr)
        self._counts[:] = 0
        st = step_n_kernel(self._mf, self._mi, self._wsf, self._wsi, self.q, self.v, tau, K, B, qr, vr, self.h,
                           self.gap_tol, self.erp, self.explicit, self.max_pivots, self.lcp_tol,
                           int(nsteps), self._pn, self._pt, self._plim, self._pn_sum, self._pt_sum,
                           self._counts, self.stats)
        c = self._counts
        add_counts(self.total_counts, c)
        done = int(c[0])
        self.time += done * self.h
        status = STATUS_NAMES[int(st)]
        denom = max(done, 1) * self.h
        info = StepInfo(status, done, int(c[1]), int(c[2]), int(c[3]),
                        self._pn_sum / denom, self._pt_sum / denom)
        if not info.ok and self.raise_on_failure:
            raise PhysicsError(step_failure_message(status, self.time), status, self.time)
        return info

    def combine_passive(self, K, B, qr):
        """Add the passive elements to an impedance (K, B, q_ref), keeping the combined equilibrium."""
        Kt = K + self.passive_K
        Bt = B + self.passive_B
        ref = np.array(qr, dtype=float)
        for j in self._passive_idx:
            if Kt[j] > 0:
                ref[j] = (K[j] * qr[j] + self.passive_K[j] * self.passive_ref[j]) / Kt[j]
        return Kt, Bt, ref

    # ---- named quantities ----------------------------------------------------------------
    def _fk(self, q=None):
        a = self.arrays
        q = self.q if q is None else np.asarray(q, float)
        pos, ang = np.zeros((self.n, 2)), np.zeros(self.n)
        dyn.forward_kinematics(a.parent, a.jtype, a.origin, a.axis, q, pos, ang)
        return pos, ang

    def body_poses(self, q=None):
        """(n, 3): x, y (m) of each body frame origin and its angle (rad)."""
        pos, ang = self._fk(q)
        return np.column_stack([pos, ang])

    def vertex_positions(self, q=None):
        return self.vertex_jacobians(q)[0]

    def vertex_jacobians(self, q=None):
        """Vertex positions (nv, 2), Jn (nv, n) = d height/dq, Jt (nv, n) = d x/dq."""
        a = self.arrays
        pos, ang = self._fk(q)
        vxy, Jn, Jt = np.zeros((self.nv, 2)), np.zeros((self.nv, self.n)), np.zeros((self.nv, self.n))
        dyn.vertex_state(a.parent, a.jtype, a.axis, pos, ang, a.vbody, a.vpos, vxy, Jn, Jt)
        return vxy, Jn, Jt

    def mass_matrix_and_bias(self, q=None, v=None):
        """A(q) (n, n) and H(q, v) (n,) such that A v̇ + H = τ + Jᵀ f."""
        a = self.arrays
        q = self.q if q is None else np.asarray(q, float)
        v = self.v if v is None else np.asarray(v, float)
        pos, ang = self._fk(q)
        A, H = np.zeros((self.n, self.n)), np.zeros(self.n)
        s = np.zeros(self.n)
        dyn.mass_matrix_and_bias(a.parent, a.jtype, a.origin, a.axis, a.mass, a.com, a.inertia, a.gravity,
                                 q, v, pos, ang, A, H, s.copy(), s.copy(), s.copy(),
                                 np.zeros((self.n, 2)), np.zeros((self.n, 2)))
        return A, H

    def gravity_vector(self, q=None):
        return self.mass_matrix_and_bias(q, np.zeros(self.n))[1]

    def center_of_mass(self, q=None):
        a = self.arrays
        pos, ang = self._fk(q)
        x, y, _ = dyn.com_position(a.jtype, a.mass, a.com, pos, ang)
        return np.array([x, y])

    def energy(self, q=None, v=None):
        """(kinetic, potential) mechanical energy in J (passive springs not included)."""
        a = self.arrays
        q = self.q if q is None else np.asarray(q, float)
        v = self.v if v is None else np.asarray(v, float)
        A, _ = self.mass_matrix_and_bias(q, v)
        pos, ang = self._fk(q)
        return 0.5 * float(v @ A @ v), float(dyn.potential_energy(a.mass, a.com, a.gravity, pos, ang))

    @property
    def last_impulses(self):
        """Normal and tangential impulse (N·s) of each vertex in the last sub-step."""
        return self._pn.copy(), self._pt.copy()

    @property
    def joint_limit_impulses(self):
        return self._plim.copy()
