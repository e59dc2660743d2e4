"""Build the sparse MPC QP once, then update only its vectors.

OSQP form: ``min ½ zᵀ P z + qᵀ z`` subject to ``l ≤ A_c z ≤ u``, with ``z`` and the row blocks
laid out by :class:`mpc.indexing.QPLayout`. With ``P = 2·blkdiag(Q, …, Q, P_N, R, …, R, σ I)``
(plus the cross blocks ``−2MᵀR`` between ``x_k`` and ``u_k`` and ``Q + MᵀRM`` in place of
``Q`` when the input target moves with the state, :mod:`mpc.spec`) the QP objective plus
:meth:`QPVectors.constant` equals the MPC cost of :mod:`mpc.spec` exactly (no factor ½
anywhere in the reported cost).

Only ``q``, ``l`` and ``u`` depend on the measured state, the target, the previous input and
the affine term; the matrices depend only on the :class:`mpc.spec.MPCSpec`, and ``P`` keeps one
fixed sparsity pattern (dense upper triangles per block) so that new weights are a data-only
update (:func:`hessian_data`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from mpc.indexing import QPLayout
from mpc.spec import MPCSpec
from mpc.validation import FloatArray


def layout_for(spec: MPCSpec) -> QPLayout:
    """The QP layout of ``spec``."""
    return QPLayout(
        n_x=spec.n_x,
        n_u=spec.n_u,
        horizon=spec.horizon,
        n_bounded=int(spec.bounded_states.size),
        has_input_rows=spec.has_input_bounds,
        has_rate_rows=spec.has_rate_bounds,
        has_slacks=spec.uses_slacks,
    )


def _hessian_entries(spec: MPCSpec, layout: QPLayout) -> tuple[np.ndarray, np.ndarray, FloatArray]:
    """Rows, columns and values of the upper triangle of ``P``, in CSC order.

    The pattern is fixed by the spec's structure: a dense upper triangle per diagonal block
    (explicit zeros kept, so that later weight changes fit it) and, when the input target moves
    with the state (``M ≠ 0``, :mod:`mpc.spec`), the dense cross block ``2·(−MᵀR)`` between
    ``x_k`` (rows) and ``u_k`` (columns) for ``k < N``.
    """
    N = spec.horizon
    Q_w, S_w, R_w = spec.stage_weights
    blocks: list[tuple[int, int, FloatArray, bool]] = []  # (row, col, matrix, diagonal?)
    for k in range(N):
        blocks.append((layout.x(k).start, layout.x(k).start, 2.0 * Q_w, True))
    blocks.append((layout.x(N).start, layout.x(N).start, 2.0 * spec.P_N, True))
    for k in range(N):
        blocks.append((layout.u(k).start, layout.u(k).start, 2.0 * R_w, True))
    if spec.has_input_target_gain:  # x columns come first: these blocks are above the diagonal
        for k in range(N):
            blocks.append((layout.x(k).start, layout.u(k).start, 2.0 * S_w, False))
    if layout.has_slacks:
        sigma = 2.0 * spec.soft_quadratic * np.eye(layout.n_bounded)
        for k in range(1, N + 1):
            start = layout.s(k).start
            blocks.append((start, start, sigma, True))
    rows, cols, vals = [], [], []
    for r0, c0, M, diagonal in blocks:
        i, j = np.triu_indices(M.shape[0]) if diagonal else np.indices(M.shape).reshape(2, -1)
        rows.append(r0 + i)
        cols.append(c0 + j)
        vals.append(M[i, j])
    r, c, v = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
    order = np.lexsort((r, c))  # CSC order: by column, then row
    return r[order], c[order], v[order]


def hessian_data(spec: MPCSpec, layout: QPLayout) -> FloatArray:
    """The data array of ``P`` (upper triangle, CSC order) for the pattern of :func:`build_hessian`.

    Passing it as ``Px`` to OSQP changes the weights without a new setup.
    """
    return _hessian_entries(spec, layout)[2]


def build_hessian(spec: MPCSpec, layout: QPLayout) -> sp.csc_matrix:
    """``P`` as an upper-triangular CSC matrix with a dense pattern inside every block.

    Explicit zeros are kept in the pattern so that later weight changes fit it.
    """
    rows, cols, vals = _hessian_entries(spec, layout)
    n = layout.n_variables
    indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=n))])
    return sp.csc_matrix((vals, rows, indptr), shape=(n, n))


def build_constraints(spec: MPCSpec, layout: QPLayout) -> sp.csc_matrix:
    """The constraint matrix ``A_c`` (rows in the order of :class:`QPLayout`)."""
    N, n_x, n_u = spec.horizon, spec.n_x, spec.n_u
    n_z = layout.n_variables
    rows: list[sp.spmatrix] = []

    def place(n_rows: int, entries: list[tuple[slice, np.ndarray]]) -> sp.csr_matrix:
        block = sp.lil_matrix((n_rows, n_z))
        for cols, M in entries:
            block[:, cols] = M
        return block.tocsr()

    rows.append(place(n_x, [(layout.x(0), np.eye(n_x))]))
    for k in range(N):
        rows.append(
            place(
                n_x,
                [(layout.x(k), spec.A), (layout.u(k), spec.B), (layout.x(k + 1), -np.eye(n_x))],
            )
        )
    if layout.has_input_rows:
        rows.extend(place(n_u, [(layout.u(k), np.eye(n_u))]) for k in range(N))
    if layout.has_rate_rows:
        rows.append(place(n_u, [(layout.u(0), np.eye(n_u))]))
        for k in range(1, N):
            rows.append(place(n_u, [(layout.u(k), np.eye(n_u)), (layout.u(k - 1), -np.eye(n_u))]))
    J = spec.bounded_states
    if J.size:
        S = np.eye(n_x)[J]
        I_b = np.eye(J.size)
        for sign in (-1.0, 1.0):  # upper rows use −s_k, lower rows +s_k
            for k in range(1, N + 1):
                entries = [(layout.x(k), S)]
                if layout.has_slacks:
                    entries.append((layout.s(k), sign * I_b))
                rows.append(place(J.size, entries))
    if layout.has_slacks:
        rows.append(place(layout.n_slack_vars, [(layout.slacks, np.eye(layout.n_slack_vars))]))
    A_c = sp.vstack(rows, format="csc")
    A_c.eliminate_zeros()
    A_c.sort_indices()
    return A_c


@dataclass(frozen=True)
class SparseQP:
    """The matrices of the MPC QP (fixed for a given spec).

    Attributes
    ----------
    P : scipy.sparse.csc_matrix, shape (n_z, n_z)
        Upper-triangular Hessian.
    A : scipy.sparse.csc_matrix, shape (n_c, n_z)
        Constraint matrix.
    layout : QPLayout
    """

    P: sp.csc_matrix
    A: sp.csc_matrix
    layout: QPLayout


def build_qp(spec: MPCSpec) -> SparseQP:
    """Build the matrices of the QP of ``spec``."""
    layout = layout_for(spec)
    return SparseQP(P=build_hessian(spec, layout), A=build_constraints(spec, layout), layout=layout)


class QPVectors:
    """The vectors ``q, l, u`` of the QP, preallocated and updated in place.

    Parameters
    ----------
    spec : MPCSpec
    layout : QPLayout

    Notes
    -----
    The setters write only the entries they own, so a control loop with a constant target
    updates just the ``n_x`` initial-state rows (and the ``n_u`` first rate rows) each sample.
    """

    def __init__(self, spec: MPCSpec, layout: QPLayout) -> None:
        self.layout = layout
        self.q = np.zeros(layout.n_variables)
        self.l = np.zeros(layout.n_constraints)
        self.u = np.zeros(layout.n_constraints)
        self._spec = spec
        self._x_s = np.zeros(spec.n_x)
        self._u_s = np.zeros(spec.n_u)
        self._u_prev = np.zeros(spec.n_u)
        self.set_bounds(spec)
        self.set_target(self._x_s, self._u_s)

    def set_bounds(self, spec: MPCSpec) -> None:
        """Write the bound rows and the slack weights of ``spec`` (same layout required)."""
        lay, N = self.layout, spec.horizon
        self._spec = spec
        if lay.has_input_rows:
            self.l[lay.rows_input] = np.tile(spec.u_min, N)
            self.u[lay.rows_input] = np.tile(spec.u_max, N)
        if lay.has_rate_rows:
            self.l[lay.rows_rate] = np.tile(spec.du_min, N)
            self.u[lay.rows_rate] = np.tile(spec.du_max, N)
            self.set_u_prev(self._u_prev)
        J = spec.bounded_states
        if J.size:
            self.l[lay.rows_state_upper] = -np.inf
            self.u[lay.rows_state_upper] = np.tile(spec.x_max[J], N)
            self.l[lay.rows_state_lower] = np.tile(spec.x_min[J], N)
            self.u[lay.rows_state_lower] = np.inf
        if lay.has_slacks:
            self.l[lay.rows_slack] = 0.0
            self.u[lay.rows_slack] = np.inf
            self.q[lay.slacks] = np.tile(spec.soft_penalty[J], N)

    def set_state(self, x: FloatArray) -> None:
        """Initial-state rows: ``x_0 = x``."""
        rows = self.layout.rows_initial
        self.l[rows] = x
        self.u[rows] = x

    def set_affine(self, e: FloatArray) -> None:
        """Dynamics rows: ``x_{k+1} = A x_k + B u_k + e`` for every k."""
        rows = self.layout.rows_dynamics
        tiled = np.tile(-e, self.layout.horizon)
        self.l[rows] = tiled
        self.u[rows] = tiled

    def set_u_prev(self, u_prev: FloatArray) -> None:
        """First rate rows: ``du_min + u_prev ≤ u_0 ≤ du_max + u_prev``."""
        self._u_prev = np.array(u_prev, dtype=float)
        if self.layout.has_rate_rows:
            rows = self.layout.rows_rate_k(0)
            self.l[rows] = self._spec.du_min + u_prev
            self.u[rows] = self._spec.du_max + u_prev

    def set_target(self, x_s: FloatArray, u_s: FloatArray) -> None:
        """Linear cost terms of the tracking cost around ``(x_s, u_s)``."""
        spec, lay = self._spec, self.layout
        self._x_s = np.array(x_s, dtype=float)
        self._u_s = np.array(u_s, dtype=float)
        Q_w, S_w, R_w = spec.stage_weights  # q = −2 W (x_s, u_s) per stage
        qx = -2.0 * (Q_w @ x_s + S_w @ u_s)
        qu = -2.0 * (S_w.T @ x_s + R_w @ u_s)
        self.q[lay.x(0).start : lay.x(spec.horizon).start] = np.tile(qx, spec.horizon)
        self.q[lay.x(spec.horizon)] = -2.0 * spec.P_N @ x_s
        self.q[lay.inputs] = np.tile(qu, spec.horizon)

    def refresh_weights(self, spec: MPCSpec) -> None:
        """Recompute the target-dependent cost terms after a weight change."""
        self._spec = spec
        self.set_bounds(spec)
        self.set_target(self._x_s, self._u_s)

    def constant(self) -> float:
        """The cost constant dropped by the QP: ``N (x_s, u_s)ᵀ W (x_s, u_s) + x_sᵀP_N x_s``."""
        spec, x_s, u_s = self._spec, self._x_s, self._u_s
        Q_w, S_w, R_w = spec.stage_weights
        stage = x_s @ Q_w @ x_s + 2.0 * x_s @ S_w @ u_s + u_s @ R_w @ u_s
        return float(spec.horizon * stage + x_s @ spec.P_N @ x_s)
