"""Pinocchio algorithms at many points in one call, through a small C++ library (ctypes).

What it gives, each batched over points and split over two threads:

- exact second derivatives of τ_full = rnea(q, v, a) − Σ_i J_i(q)ᵀ f_i (below), and their contraction
  with weights Σ_k w_k ∇²τ_k, which is what a Lagrangian Hessian needs;
- τ_full with its analytical Jacobian in one pass (`values_and_jacobians`);
- rnea with the feet's frame Jacobians (`BatchDynamics.inverse`) and the constrained forward dynamics with
  pinned feet (`BatchDynamics.contact_forward`), for the analysis and the forward simulation.

Second derivatives, two parts:

- RNEA: Pinocchio's `ComputeRNEASecondOrderDerivatives` (the recursion of Singh,
  Russell & Wensing, "Analytical second-order partial derivatives of rigid-body
  inverse dynamics", IROS 2022, arXiv:2203.01497), which pin 4.1's Python bindings lack. It is
  reached through a small C++ library, `_rnea2.so` beside this file, built by
  `make ext` from `csrc/rnea2.cpp` and called with ctypes. The model is handed
  over as Pinocchio's own serialisation (`pin.Model.saveToString`), so C++ sees
  exactly the model Python built. The library also returns the feet's frame
  Jacobians, from the same forward pass.
- Contact term Σ_i J_iᵀ f_i: closed form in NumPy from those frame Jacobians
  (`contact_second_derivatives`).

Without the library (not built, or not loadable), `SecondOrderInverseDynamics`
says why (`unavailable_reason`) and falls back to the Python routes of `point_dynamics` (finite
differences for second derivatives), and `batch_dynamics` returns None: the callers keep their Python loops.
"""

from __future__ import annotations

import ctypes
import functools
import os
from pathlib import Path

import numpy as np
import pinocchio as pin

from tripod_opt.model.point_dynamics import InverseDynamics, _cross, split_planar_base

LIBRARY_PATH = Path(__file__).with_name("_rnea2.so")
THREADS = max(1, min(2, os.cpu_count() or 1))  # points are independent: the library splits them over threads
_ERROR_SIZE = 1024
_DOUBLES = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")


@functools.cache
def _load(path: Path) -> ctypes.CDLL | str:
    """The library with its C signatures declared, or the reason it cannot be used."""
    if not path.is_file():
        return f"{path.name} not built (run `make ext`): no file {path}"
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as error:
        return f"{path.name} not loadable: {error}"
    try:
        lib.rnea2_pinocchio_version.restype = ctypes.c_char_p
        built_for = lib.rnea2_pinocchio_version().decode()
    except AttributeError:
        return f"{path.name} is from an older build (no version stamp): run `make ext` again"
    if built_for != pin.__version__:
        return (f"{path.name} was built against Pinocchio {built_for}, this Python has {pin.__version__}: "
                "run `make ext` again in this environment")
    try:
        lib.rnea2_create.restype = ctypes.c_void_p
        lib.rnea2_create.argtypes = [
            ctypes.c_char_p,
            ctypes.POINTER(ctypes.c_int),
            ctypes.c_int,
            ctypes.c_char_p,
            ctypes.c_int,
        ]
        lib.rnea2_destroy.restype = None
        lib.rnea2_destroy.argtypes = [ctypes.c_void_p]
        lib.rnea2_dims.restype = None
        lib.rnea2_dims.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_int)]
        lib.rnea2_evaluate.restype = ctypes.c_int
        lib.rnea2_evaluate.argtypes = [ctypes.c_void_p, ctypes.c_int, *[_DOUBLES] * 8, ctypes.c_char_p, ctypes.c_int]
        for name, n_arrays in (("rnea2_first_order", 8), ("rnea2_weighted", 9), ("rnea2_weighted_contact", 5),
                               ("rnea2_inverse", 5), ("rnea2_contact_forward", 8)):
            fn = getattr(lib, name)
            fn.restype = ctypes.c_int
            fn.argtypes = [ctypes.c_void_p, ctypes.c_int, *[_DOUBLES] * n_arrays, ctypes.c_int, ctypes.c_char_p,
                           ctypes.c_int]
    except AttributeError as error:  # an old or foreign library under that name
        return f"{path.name} lacks a symbol: {error}"
    try:  # newer than the rest: a library built before it still serves everything else
        lib.rnea2_contact_forward_models.restype = ctypes.c_int
        # raw addresses: `ModelBatch` passes buffers it owns (four calls per RK4 step, ndpointer's checks would
        # cost more than a one-robot batch's work)
        lib.rnea2_contact_forward_models.argtypes = [ctypes.c_void_p, ctypes.c_int, *[ctypes.c_void_p] * 8,
                                                     ctypes.c_char_p, ctypes.c_int]
    except AttributeError:
        pass
    return lib


@functools.cache
def _sorted_indices(n: int) -> tuple[np.ndarray, ...]:
    """Sorted indices: (n, n, n) arrays s1 ≤ s2 ≤ s3 of every (a, b, c); (n, n) arrays min, max of every (a, b)."""
    triples = np.sort(np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), axis=-1), axis=-1)
    pairs = np.arange(n)
    return (
        triples[..., 0],
        triples[..., 1],
        triples[..., 2],
        np.minimum.outer(pairs, pairs),
        np.maximum.outer(pairs, pairs),
    )


def contact_second_derivatives(jac6: np.ndarray, forces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Second derivatives of c(q, f) = Σ_i J_i(q)ᵀ f_i from the feet's frame Jacobians.

    `jac6` (M, F, 6, nv): `getFrameJacobian(LOCAL_WORLD_ALIGNED)` of the F feet
    (rows 0–2 linear, 3–5 angular); `forces` (M, F, 2): world (x, y) force on each foot.
    Returns (∂²c/∂q², (M, nv, nv, nv), [m, k, a, b] = ∂²c_k/∂q_a∂q_b) and
    (∂²c/∂q∂f, (M, nv, nv, 2F), [m, k, a, (i, c)] = ∂²c_k/∂q_a∂f_ic = ∂²p_ic/∂q_k∂q_a).

    Where the formula comes from: for a chain whose joint indices increase
    outwards, with Euclidean coordinates (v = q̇; here PX, PY, RZ and revolute
    joints), ∂J_b/∂q_a = ω_min(a,b) × J_max(a,b) (`bridge._point_hessians`;
    J_b the point's linear Jacobian column, ω_b the angular one). Differentiating
    once more, with ∂ω_i/∂q_c = ω_c × ω_i for c < i and 0 otherwise (an
    ancestor's rotation turns the axis), and the Jacobi identity
    (ω_c × ω_i) × J + ω_i × (ω_c × J) = ω_c × (ω_i × J), every ordering of
    (a, b, c) collapses to one symmetric expression:
        ∂³p/∂q_a∂q_b∂q_c = ω_s1 × (ω_s2 × J_s3),  (s1 ≤ s2 ≤ s3) = sorted(a, b, c).
    Columns of joints not supporting the foot are zero, so they drop out. As c_k = Σ_i f_i·J_i,k,
    ∂²c_k/∂q_a∂q_b = Σ_i f_i·(ω_s1 × (ω_s2 × J_s3)) = Σ_i (f_i × ω_s1)·(ω_s2 × J_s3), s = sorted(k, a, b).
    """
    m_count, n_feet, _, nv = jac6.shape
    s1, s2, s3, low, high = _sorted_indices(nv)
    force3 = np.zeros((m_count, n_feet, 3, 1))
    force3[:, :, :2, 0] = forces
    turned = _cross(force3, jac6[:, :, 3:, :])  # [m, i, :, x] = f_i × ω_x
    inner = _cross(jac6[:, :, 3:, :, None], jac6[:, :, :3, None, :])  # [m, i, :, y, z] = ω_y × J_z
    unsorted = np.matmul(
        turned.reshape(m_count, 3 * n_feet, nv).transpose(0, 2, 1), inner.reshape(m_count, 3 * n_feet, nv * nv)
    ).reshape(m_count, nv, nv, nv)  # [m, x, y, z] = Σ_i (f_i × ω_x)·(ω_y × J_z)
    d_qq = unsorted[:, s1, s2, s3]
    # the point Hessians ∂²p_ic/∂q_k∂q_a = (ω_min × J_max)_c, gathered straight into the [m, k, a, (i, c)] layout
    planar = inner[:, :, :2].reshape(m_count, 2 * n_feet, nv, nv).transpose(0, 2, 3, 1)
    d_qf = planar[:, low, high]
    return d_qq, d_qf


class SecondOrderInverseDynamics(InverseDynamics):
    """`bridge.InverseDynamics` whose `second_derivatives` are exact, from the C++ library when it is available.

    Same blocks, keys and (M, n_out, n_x, n_y) layout as `PointModel.second_derivatives`
    (inputs 0 q, 1 v, 2 a, 3 f; block (x, y)[m, k, c, d] = ∂²τ_k/∂x_c∂y_d), so it
    can replace `InverseDynamics` in the bridge. Without the library it is
    `InverseDynamics`, finite differences included; `exact` says which route is in use.
    """

    def __init__(self, model: pin.Model, foot_frame_ids: tuple[int, ...], library_path: Path = LIBRARY_PATH):
        super().__init__(model, foot_frame_ids)
        self._handle: int | None = None
        self.reason = ""  # why the exact route is unavailable ("" when it is used)
        loaded = _load(library_path)
        if isinstance(loaded, str):
            self.reason = loaded
            return
        self._lib = loaded
        error = ctypes.create_string_buffer(_ERROR_SIZE)
        frames = (ctypes.c_int * len(foot_frame_ids))(*foot_frame_ids)
        handle = loaded.rnea2_create(model.saveToString().encode(), frames, len(foot_frame_ids), error, _ERROR_SIZE)
        if not handle:
            self.reason = f"{library_path.name} could not load the model: {error.value.decode(errors='replace')}"
            return
        self._handle = handle
        dims = (ctypes.c_int * 4)()
        loaded.rnea2_dims(handle, dims)
        expected = [model.nq, model.nv, model.njoints, model.nframes]
        if list(dims) != expected:
            self.reason = f"{library_path.name} loaded a different model: (nq, nv, njoints, nframes) {list(dims)}"
            self.reason += f" instead of {expected}"
            self._release()

    @staticmethod
    def available(library_path: Path = LIBRARY_PATH) -> bool:
        """True if the library is built and loadable (a model could still be refused: see `exact`)."""
        return not isinstance(_load(library_path), str)

    @staticmethod
    def unavailable_reason(library_path: Path = LIBRARY_PATH) -> str:
        """Why the library cannot be used, or "" if it can."""
        loaded = _load(library_path)
        return loaded if isinstance(loaded, str) else ""

    @property
    def exact(self) -> bool:
        return self._handle is not None

    def _release(self) -> None:
        if self._handle is not None:
            self._lib.rnea2_destroy(self._handle)
            self._handle = None

    def __del__(self) -> None:
        self._release()

    def rnea_second_order(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> dict[str, np.ndarray]:
        """Pinocchio's tensors at M points, (M, nv, nv, nv) each, [m, i, j, k] = Pinocchio's T(i, j, k).

        Keys: "dqdq" ∂²τ_i/∂q_j∂q_k, "dvdv" ∂²τ_i/∂v_j∂v_k, "dqdv" ∂²τ_i/∂q_j∂v_k,
        "dadq" ∂M_ij/∂q_k = ∂²τ_i/∂a_j∂q_k (index meanings checked against finite
        differences in tests/test_second_order.py); "frame_jacobians" (M, F, 6, nv),
        LOCAL_WORLD_ALIGNED, of the feet.
        """
        if self._handle is None:
            raise RuntimeError(f"exact second derivatives unavailable: {self.reason}")
        q, v, a = (np.ascontiguousarray(x, dtype=np.float64) for x in (q, v, a))
        m_count, nv = q.shape[0], self.model.nv
        if q.shape != (m_count, self.model.nq) or v.shape != (m_count, nv) or a.shape != (m_count, nv):
            raise ValueError(f"q, v, a must be (M, {self.model.nq}), (M, {nv}), (M, {nv})")
        out = {key: np.empty((m_count, nv, nv, nv)) for key in ("dqdq", "dvdv", "dqdv", "dadq")}
        out["frame_jacobians"] = np.empty((m_count, len(self.feet), 6, nv))
        error = ctypes.create_string_buffer(_ERROR_SIZE)
        status = self._lib.rnea2_evaluate(self._handle, m_count, q, v, a, *out.values(), error, _ERROR_SIZE)
        if status != 0:
            raise RuntimeError(f"rnea2_evaluate failed: {error.value.decode(errors='replace')}")
        return out

    def exact_second_derivatives(self, x: list[np.ndarray]) -> dict[tuple[int, int], np.ndarray]:
        """All nonzero blocks ∂²τ_full/∂x∂y at M points, exactly (raises without the library)."""
        q, v, a, f = x
        rnea = self.rnea_second_order(q, v, a)
        contact_qq, contact_qf = contact_second_derivatives(
            rnea["frame_jacobians"], np.asarray(f).reshape(q.shape[0], len(self.feet), 2)
        )
        d_qv = rnea["dqdv"]
        d_aq = rnea["dadq"]
        d_qf = -contact_qf  # τ_full = rnea − c
        return {
            (0, 0): rnea["dqdq"] - contact_qq,
            (1, 1): rnea["dvdv"],
            (0, 1): d_qv,
            (1, 0): np.swapaxes(d_qv, 2, 3),
            (2, 0): d_aq,
            (0, 2): np.swapaxes(d_aq, 2, 3),
            (0, 3): d_qf,
            (3, 0): np.swapaxes(d_qf, 2, 3),
        }

    def _call(self, name: str, *arrays: np.ndarray) -> None:
        error = ctypes.create_string_buffer(_ERROR_SIZE)
        status = getattr(self._lib, name)(self._handle, arrays[0].shape[0], *arrays, THREADS, error, _ERROR_SIZE)
        if status != 0:
            raise RuntimeError(f"{name} failed: {error.value.decode(errors='replace')}")

    def values_and_jacobians(self, x: list[np.ndarray]) -> tuple[np.ndarray, list[np.ndarray]]:
        """τ_full and its Jacobian blocks from one pass of the library per point (Python's loop without it)."""
        if self._handle is None:
            return super().values_and_jacobians(x)
        q, v, a, f = (np.ascontiguousarray(xi, dtype=np.float64) for xi in x)
        m_count, nv = q.shape[0], self.model.nv
        tau = np.empty((m_count, nv))
        d_q, d_v, mass = (np.empty((m_count, nv, nv)) for _ in range(3))
        jac = np.empty((m_count, len(self.feet), 6, nv))
        self._call("rnea2_first_order", q, v, a, tau, d_q, d_v, mass, jac)
        tau_full = tau - np.einsum("mick,mic->mk", jac[:, :, :2], f.reshape(m_count, len(self.feet), 2))
        return tau_full, self._with_contact(d_q, d_v, mass, jac, f)

    def weighted_second_derivatives(self, x: list[np.ndarray], w: np.ndarray) -> np.ndarray:
        """Σ_k w_k ∇²τ_full,k (M, 33, 33): RNEA's part contracted inside the library, the contact part here."""
        n = int(sum(self.in_dims))
        return self.add_weighted_second_derivatives(x, w, np.zeros((x[0].shape[0], n, n)))

    def add_weighted_second_derivatives(self, x: list[np.ndarray], w: np.ndarray, out: np.ndarray) -> np.ndarray:
        """`out` += Σ_k w_k ∇²τ_full,k, in place: the blocks are added where they belong, so no (M, 33, 33)
        array of zeros is built and summed per call (a third of this call's time)."""
        if self._handle is None:
            return super().add_weighted_second_derivatives(x, w, out)
        q, v, a, f = (np.ascontiguousarray(xi, dtype=np.float64) for xi in x)
        w = np.ascontiguousarray(w, dtype=np.float64)
        m_count, nv = q.shape[0], self.model.nv
        w_qq, w_vv, w_qv, w_aq = (np.empty((m_count, nv, nv)) for _ in range(4))
        jac = np.empty((m_count, len(self.feet), 6, nv))
        self._call("rnea2_weighted", q, v, a, w, w_qq, w_vv, w_qv, w_aq, jac)
        n_f = 2 * len(self.feet)
        c_qq, c_qf = np.empty((m_count, nv, nv)), np.empty((m_count, nv, n_f))
        self._call("rnea2_weighted_contact", jac, f, w, c_qq, c_qf)
        q_, v_, a_, f_ = slice(0, nv), slice(nv, 2 * nv), slice(2 * nv, 3 * nv), slice(3 * nv, 3 * nv + n_f)
        w_qq -= c_qq
        out[:, q_, q_] += w_qq
        out[:, v_, v_] += w_vv
        out[:, q_, v_] += w_qv
        out[:, v_, q_] += w_qv.transpose(0, 2, 1)
        out[:, a_, q_] += w_aq
        out[:, q_, a_] += w_aq.transpose(0, 2, 1)
        out[:, q_, f_] -= c_qf  # τ_full = rnea − Σ Jᵀf
        out[:, f_, q_] -= c_qf.transpose(0, 2, 1)
        return out

    def second_derivatives(self, x: list[np.ndarray]) -> dict[tuple[int, int], np.ndarray]:
        """Exact blocks with the library, else the bridge's finite differences (`InverseDynamics`)."""
        if self._handle is None:
            return super().second_derivatives(x)
        return self.exact_second_derivatives(x)


class BatchDynamics:
    """The library on the robot's own model for the analysis and the simulation (rnea, frames, contacts)."""

    def __init__(self, point_model: SecondOrderInverseDynamics):
        self._pm = point_model
        self.n_feet = len(point_model.feet)

    def inverse(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """rnea(q, v, a) (K, nv) and the feet's LOCAL_WORLD_ALIGNED frame Jacobians (K, F, 6, nv)."""
        q, v, a = (np.ascontiguousarray(x, dtype=np.float64) for x in (q, v, a))
        nv = self._pm.model.nv
        tau, jac = np.empty((q.shape[0], nv)), np.empty((q.shape[0], self.n_feet, 6, nv))
        self._pm._call("rnea2_inverse", q, v, a, tau, jac)
        return tau, jac

    def contact_forward(self, q: np.ndarray, v: np.ndarray, u: np.ndarray, stance: np.ndarray,
                        targets: np.ndarray, omega: float, zeta: float) -> tuple[np.ndarray, np.ndarray]:
        """Accelerations (K, nv) and wall forces (K, F, 2) with the feet of `stance` (K, F) pinned on
        `targets` (K, F, 2), under generalised forces u (K, nv), Baumgarte gains ω, ζ (`checks.simulate`)."""
        q, v, u = (np.ascontiguousarray(x, dtype=np.float64) for x in (q, v, u))
        stance = np.ascontiguousarray(stance, dtype=np.float64)
        targets = np.ascontiguousarray(targets, dtype=np.float64)
        acc, forces = np.empty_like(v), np.empty((q.shape[0], self.n_feet, 2))
        self._pm._call("rnea2_contact_forward", q, v, u, stance, targets, np.array([omega, zeta]), acc, forces)
        return acc, forces


class ModelBatch:
    """`BatchDynamics.contact_forward` for a batch of robots that differ (one state each, in order): one library
    call per evaluation instead of one per robot (`rnea2_contact_forward_models`); a library built before that
    entry point gives the same numbers robot by robot. The arrays cross into the library through buffers of
    this object (copied in, addresses taken once)."""

    def __init__(self, batches: list[BatchDynamics]):
        self._batches = batches  # keeps the handles alive
        self._pm = batches[0]._pm
        self.n_feet = batches[0].n_feet
        self._handles = (ctypes.c_void_p * len(batches))(*[b._pm._handle for b in batches])
        self.one_call = hasattr(self._pm._lib, "rnea2_contact_forward_models")
        m, nq, nv = len(batches), self._pm.model.nq, self._pm.model.nv
        self._in = [np.zeros((m, nq)), np.zeros((m, nv)), np.zeros((m, nv)), np.zeros((m, self.n_feet)),
                    np.zeros((m, self.n_feet, 2)), np.zeros(2)]
        self._out = [np.zeros((m, nv)), np.zeros((m, self.n_feet, 2))]
        self._addresses = [a.ctypes.data for a in self._in + self._out]
        self._error = ctypes.create_string_buffer(_ERROR_SIZE)

    def contact_forward(self, q: np.ndarray, v: np.ndarray, u: np.ndarray, stance: np.ndarray,
                        targets: np.ndarray, omega: float, zeta: float) -> tuple[np.ndarray, np.ndarray]:
        """Accelerations (S, nv) and wall forces (S, F, 2), state s on robot s (`BatchDynamics.contact_forward`)."""
        if not self.one_call:
            parts = [b.contact_forward(q[s:s + 1], v[s:s + 1], u[s:s + 1], stance[s:s + 1], targets[s:s + 1], omega,
                                       zeta) for s, b in enumerate(self._batches)]
            return np.concatenate([a for a, _ in parts]), np.concatenate([f for _, f in parts])
        for buffer, x in zip(self._in, (q, v, u, stance, targets, (omega, zeta))):
            buffer[...] = x
        status = self._pm._lib.rnea2_contact_forward_models(self._handles, len(self._batches), *self._addresses,
                                                            self._error, _ERROR_SIZE)
        if status != 0:
            raise RuntimeError(f"rnea2_contact_forward_models failed: {self._error.value.decode(errors='replace')}")
        return self._out[0].copy(), self._out[1].copy()


_BATCH: dict[int, tuple[object, BatchDynamics | None]] = {}  # id(robot) → (robot, its batch dynamics)


def batch_dynamics(robot) -> BatchDynamics | None:
    """The library for this robot (built once per robot object), or None where it cannot be used."""
    entry = _BATCH.get(id(robot))
    if entry is None or entry[0] is not robot:
        entry = (robot, new_batch_dynamics(robot))
        _BATCH[id(robot)] = entry
    return entry[1]


def new_batch_dynamics(robot) -> BatchDynamics | None:
    """`batch_dynamics` without the cache, for robots made by the thousand (the execution's error samples)."""
    pm = SecondOrderInverseDynamics(split_planar_base(robot.model), robot.foot_frame_ids)
    return BatchDynamics(pm) if pm.exact else None

