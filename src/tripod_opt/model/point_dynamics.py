"""Pinocchio's dynamics at many points at once, on NumPy arrays, with analytical first derivatives.

The Pinocchio side of the CasADi bridge (`ocp.bridge` wraps these in callbacks) and of the lifted
evaluation (`ocp.lifted` calls them directly):

- `InverseDynamics`: τ_full(q, v, a, f) = rnea(q, v, a) − Σ_i J_i(q)ᵀ f_i at M points, its Jacobian from
  `computeRNEADerivatives` and the feet's frame Jacobians, the q-dependence of the contact term from the
  kinematic Hessian of the foot points in closed form (`_point_hessians`); second derivatives by central
  differences of the analytical Jacobians (`model.native` has the exact ones);
- `split_planar_base`: a copy of the model whose planar root is three single-axis joints — Pinocchio 4.1's
  `computeRNEADerivatives` is wrong for the composite root joint of `model.robot.load_robot` (the yaw
  column of ∂τ/∂q and ∂τ/∂v), while values agree to machine precision; `check_same_dynamics` proves the
  copy reproduces the original's RNEA and frame placements.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
FD_STEP = 1e-5  # relative step for the finite-difference second derivatives (truncation ~h², rounding ~eps/h)


def split_planar_base(model: pin.Model) -> pin.Model:
    """Copy of `model` whose 3-dof composite root joint is replaced by PX → PY → RZ joints.

    Same configuration vector, inertias and frames (same frame ids); the two
    extra joints carry no body. Needed because Pinocchio's derivative
    algorithms mishandle the composite joint (module docstring).
    """
    if model.joints[1].nv != 3 or model.joints[1].shortname() != "JointModelComposite":
        raise ValueError("split_planar_base: expected a 3-dof composite root joint (model.load_robot)")
    split = pin.Model()
    split.name = model.name
    split.gravity = pin.Motion(model.gravity)
    base_x = split.addJoint(0, pin.JointModelPX(), model.jointPlacements[1], "base_x")
    base_y = split.addJoint(base_x, pin.JointModelPY(), pin.SE3.Identity(), "base_y")
    base_yaw = split.addJoint(base_y, pin.JointModelRZ(), pin.SE3.Identity(), model.names[1])
    split.appendBodyToJoint(base_yaw, model.inertias[1], pin.SE3.Identity())
    shift = base_yaw - 1
    for joint in range(2, model.njoints):
        new = split.addJoint(
            model.parents[joint] + shift, model.joints[joint], model.jointPlacements[joint], model.names[joint]
        )
        split.appendBodyToJoint(new, model.inertias[joint], pin.SE3.Identity())
    for frame in list(model.frames)[1:]:
        parent = frame.parentJoint + shift if frame.parentJoint > 0 else 0
        # append_inertia=False: the bodies' inertias were appended to their joints above
        copy = pin.Frame(frame.name, parent, frame.parentFrame, frame.placement, frame.type, frame.inertia)
        split.addFrame(copy, False)
    split.lowerPositionLimit = model.lowerPositionLimit.copy()
    split.upperPositionLimit = model.upperPositionLimit.copy()
    split.armature = model.armature.copy()  # reflected rotor inertia (robot.armature_kgm2): same dynamics
    return split


def check_same_dynamics(original: pin.Model, split: pin.Model, frame_ids: tuple[int, ...], seed: int = 0) -> None:
    """Raise if `split` does not reproduce `original`'s `pin.rnea` and frame placements at a random state."""
    rng = np.random.default_rng(seed)
    q, v, a = (rng.uniform(-1.0, 1.0, original.nv) for _ in range(3))
    d_orig, d_split = original.createData(), split.createData()
    tau_error = np.abs(pin.rnea(original, d_orig, q, v, a) - pin.rnea(split, d_split, q, v, a)).max()
    pin.framesForwardKinematics(original, d_orig, q)
    pin.framesForwardKinematics(split, d_split, q)
    place_error = max(np.abs(d_orig.oMf[f].homogeneous - d_split.oMf[f].homogeneous).max() for f in frame_ids)
    if tau_error > 1e-10 or place_error > 1e-12:
        raise ValueError(f"split base model differs: |Δτ| = {tau_error:.2e}, |Δplacement| = {place_error:.2e}")


def _cross(u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """u × w along axis 2 (the 3-vector axis of (M, F, 3, ...) arrays); explicit, several times faster than np.cross."""
    u0, u1, u2 = u[:, :, 0], u[:, :, 1], u[:, :, 2]
    w0, w1, w2 = w[:, :, 0], w[:, :, 1], w[:, :, 2]
    return np.stack([u1 * w2 - u2 * w1, u2 * w0 - u0 * w2, u0 * w1 - u1 * w0], axis=2)


def _point_hessians(jac6: np.ndarray) -> np.ndarray:
    """(M, F, 3, nv, nv) second derivatives ∂²p/∂q_k∂q_l of F frame origins p (world), from their Jacobians.

    `jac6` (M, F, 6, nv) are `getFrameJacobian(..., LOCAL_WORLD_ALIGNED)`:
    rows 0–2 the origin's linear velocity, rows 3–5 the angular velocity,
    zero columns for joints not supporting the frame. For a kinematic chain
    ∂J_k/∂q_l = ω_min(k,l) × J_max(k,l) (the ancestor's axis turns the
    descendant's column; the same closed form as Pinocchio's
    `getJointKinematicHessian`), valid because joint indices increase along
    every chain and the base coordinates are Euclidean (v = q̇).
    """
    linear, angular = jac6[:, :, :3, :], jac6[:, :, 3:, :]
    cross = _cross(angular[:, :, :, :, None], linear[:, :, :, None, :])  # [m, f, :, a, b] = ω_a × J_b
    idx = np.arange(jac6.shape[-1])
    return cross[:, :, :, np.minimum.outer(idx, idx), np.maximum.outer(idx, idx)]


def _force_weighted_point_hessian(jac6: np.ndarray, forces: np.ndarray) -> np.ndarray:
    """(M, nv, nv) Σ_i f_i · ∂²p_i/∂q² = ∂(Σ_i J_iᵀ f_i)/∂q, for world forces `forces` (M, F, 2) in the x, y plane.

    Same closed form as `_point_hessians`, contracted with f first:
    f·(ω_a × J_b) = (f × ω_a)·J_b, one batched matrix product instead of the full tensor.
    """
    m_count, n_feet, _, nv = jac6.shape
    force3 = np.zeros((m_count, n_feet, 3, 1))
    force3[:, :, :2, 0] = forces
    turned = _cross(force3, jac6[:, :, 3:, :])  # [m, f, :, a] = f × ω_a
    pairs = np.matmul(
        turned.reshape(m_count, 3 * n_feet, nv).transpose(0, 2, 1), jac6[:, :, :3, :].reshape(m_count, 3 * n_feet, nv)
    )  # [m, a, b] = Σ_f (f × ω_a)·J_b
    return np.triu(pairs) + np.swapaxes(np.triu(pairs, 1), 1, 2)


class PointModel:
    """A function evaluated independently at each of M points, with analytical Jacobians.

    Inputs are arrays (M, n_i), the output is (M, n_out). Second derivatives
    ∂²o/∂x∂y come from central differences of `jacobians` in the inputs
    `fd_inputs`; the other blocks from the symmetry ∂²o/∂x∂y = (∂²o/∂y∂x)ᵀ,
    from `exact_second_blocks`, or are structurally zero (`zero_second_blocks`).
    """

    name: str = ""
    in_names: tuple[str, ...] = ()
    in_dims: tuple[int, ...] = ()
    out_name: str = ""
    out_dim: int = 0
    fd_inputs: tuple[int, ...] = (0,)  # q
    zero_second_blocks: frozenset[tuple[int, int]] = frozenset()

    def values(self, x: list[np.ndarray]) -> np.ndarray:
        raise NotImplementedError

    def jacobians(self, x: list[np.ndarray]) -> list[np.ndarray]:
        """One (M, n_out, n_i) block per input."""
        raise NotImplementedError

    def exact_second_blocks(self, x: list[np.ndarray]) -> dict[tuple[int, int], np.ndarray]:
        """Blocks neither differenced nor obtained by symmetry (both inputs outside `fd_inputs`)."""
        return {}

    def second_block_is_zero(self, wrt_first: int, wrt_second: int) -> bool:
        return (wrt_first, wrt_second) in self.zero_second_blocks

    def values_and_jacobians(self, x: list[np.ndarray]) -> tuple[np.ndarray, list[np.ndarray]]:
        """Both at once (a model may share the work)."""
        return self.values(x), self.jacobians(x)

    def weighted_second_derivatives(self, x: list[np.ndarray], w: np.ndarray) -> np.ndarray:
        """(M, n, n) Σ_k w_k ∂²o_k/∂x∂x over all inputs stacked (n = Σ n_i), for weights w (M, n_out), contracted
        from `second_derivatives`' blocks (the tests compare a subclass's own route with this one)."""
        n = int(sum(self.in_dims))
        return self._add_contracted_blocks(x, w, np.zeros((x[0].shape[0], n, n)))

    def add_weighted_second_derivatives(self, x: list[np.ndarray], w: np.ndarray, out: np.ndarray) -> np.ndarray:
        """`out` += `weighted_second_derivatives(x, w)`, in place (the Hessian adds it to its own blocks)."""
        return self._add_contracted_blocks(x, w, out)

    def _add_contracted_blocks(self, x: list[np.ndarray], w: np.ndarray, out: np.ndarray) -> np.ndarray:
        offsets = np.cumsum([0, *self.in_dims])
        for (i, j), block in self.second_derivatives(x).items():
            out[:, offsets[i]:offsets[i + 1], offsets[j]:offsets[j + 1]] += np.einsum("mk,mkab->mab", w, block)
        return out

    def second_derivatives(self, x: list[np.ndarray]) -> dict[tuple[int, int], np.ndarray]:
        """(M, n_out, n_x, n_y) blocks ∂²o/∂x∂y, keyed (x, y); all points at once."""
        blocks: dict[tuple[int, int], np.ndarray] = {}
        for y in self.fd_inputs:
            per_column = []
            for k in range(self.in_dims[y]):
                step = FD_STEP * (1.0 + np.abs(x[y][:, k]))
                plus = [xi.copy() for xi in x]
                minus = [xi.copy() for xi in x]
                plus[y][:, k] += step
                minus[y][:, k] -= step
                jac_plus, jac_minus = self.jacobians(plus), self.jacobians(minus)
                per_column.append([(jp - jm) / (2.0 * step[:, None, None]) for jp, jm in zip(jac_plus, jac_minus)])
            for wrt in range(len(x)):
                blocks[(wrt, y)] = np.stack([col[wrt] for col in per_column], axis=-1)
        others = [i for i in range(len(x)) if i not in self.fd_inputs]
        for y in others:
            for wrt in self.fd_inputs:
                blocks[(wrt, y)] = np.swapaxes(blocks[(y, wrt)], 2, 3)
        blocks.update(self.exact_second_blocks(x))
        for key in [key for key in blocks if self.second_block_is_zero(*key)]:
            del blocks[key]
        return blocks


class InverseDynamics(PointModel):
    """τ_full = rnea(q, v, a) − Σ_i J_i(q)ᵀ f_i, f_i the wall's force on foot i (world x, y) [N].

    Value: `pin.rnea` and `getFrameJacobian(LOCAL_WORLD_ALIGNED)` rows x, y.
    Jacobian: `pin.computeRNEADerivatives` (∂τ/∂q, ∂τ/∂v, M = ∂τ/∂a) minus the
    contact term's q-derivative f·∂²p/∂q² (`_force_weighted_point_hessian`); ∂τ/∂f = −Jᵀ.
    """

    name = "inverse_dynamics"
    in_names = ("q", "v", "a", "f")
    out_name = "tau"
    # τ is affine in (a, f) jointly, and M(q), J(q) do not depend on v
    zero_second_blocks = frozenset({(2, 2), (2, 3), (3, 2), (3, 3), (2, 1), (1, 2), (3, 1), (1, 3)})

    def __init__(self, model: pin.Model, foot_frame_ids: tuple[int, ...]):
        self.model, self.data, self.feet = model, model.createData(), foot_frame_ids
        self.in_dims = (model.nv, model.nv, model.nv, 2 * len(foot_frame_ids))
        self.out_dim = model.nv
        # feet frame Jacobians at the last q of `values`, reused by the Jacobian at the same x (IPOPT's next call)
        self._frame_jacobians: tuple[np.ndarray, np.ndarray] | None = None

    def _cached_frame_jacobians(self, q: np.ndarray) -> np.ndarray | None:
        cache = self._frame_jacobians
        return cache[1] if cache is not None and np.array_equal(cache[0], q) else None

    def values(self, x: list[np.ndarray]) -> np.ndarray:
        q, v, a, f = x
        model, data, feet = self.model, self.data, self.feet
        rnea, joint_jacobians, frame_jacobian = pin.rnea, pin.computeJointJacobians, pin.getFrameJacobian  # hot loop
        tau = np.empty((q.shape[0], model.nv))
        jac = np.empty((q.shape[0], len(feet), 6, model.nv))
        for tau_j, jac_j, q_j, v_j, a_j in zip(tau, jac, q, v, a):
            tau_j[:] = rnea(model, data, q_j, v_j, a_j)
            joint_jacobians(model, data, q_j)
            for i, frame in enumerate(feet):
                jac_j[i] = frame_jacobian(model, data, frame, WORLD_ALIGNED)
        self._frame_jacobians = (q.copy(), jac)
        return tau - np.einsum("mick,mic->mk", jac[:, :, :2], f.reshape(-1, len(feet), 2))

    def jacobians(self, x: list[np.ndarray]) -> list[np.ndarray]:
        q, v, a, f = x
        model, data, feet = self.model, self.data, self.feet
        derivatives, frame_jacobian = pin.computeRNEADerivatives, pin.getFrameJacobian  # hot loop
        m_count, nv = q.shape[0], model.nv
        d_q, d_v, mass = (np.empty((m_count, nv, nv)) for _ in range(3))
        jac = self._cached_frame_jacobians(q)
        if jac is not None:
            for j, (q_j, v_j, a_j) in enumerate(zip(q, v, a)):
                # returns references into `data`: copied here before the next call overwrites them
                d_q[j], d_v[j], mass[j] = derivatives(model, data, q_j, v_j, a_j)
        else:
            jac = np.empty((m_count, len(feet), 6, nv))
            for j, (q_j, v_j, a_j) in enumerate(zip(q, v, a)):
                d_q[j], d_v[j], mass[j] = derivatives(model, data, q_j, v_j, a_j)
                # computeRNEADerivatives leaves data.J and data.oMi up to date for q_j
                for i, frame in enumerate(feet):
                    jac[j, i] = frame_jacobian(model, data, frame, WORLD_ALIGNED)
        mass = np.triu(mass) + np.swapaxes(np.triu(mass, 1), 1, 2)  # Pinocchio fills the upper triangle only
        return self._with_contact(d_q, d_v, mass, jac, f)

    def _with_contact(self, d_q: np.ndarray, d_v: np.ndarray, mass: np.ndarray, jac: np.ndarray,
                      f: np.ndarray) -> list[np.ndarray]:
        """The Jacobian blocks of τ_full from RNEA's (∂τ/∂q, ∂τ/∂v, M) and the feet's frame Jacobians (M, F, 6, nv)."""
        m_count, nv, feet = d_q.shape[0], self.model.nv, len(self.feet)
        d_q = d_q - _force_weighted_point_hessian(jac, f.reshape(m_count, feet, 2))
        d_f = -jac[:, :, :2, :].transpose(0, 3, 1, 2).reshape(m_count, nv, 2 * feet)
        return [d_q, d_v, mass, d_f]

    def exact_second_blocks(self, x: list[np.ndarray]) -> dict[tuple[int, int], np.ndarray]:
        """∂²τ/∂v² exactly: ∂τ/∂v = ∂(C(q, v) v)/∂v is linear in v, so ∂²τ/∂v∂v_k = ∂τ/∂v at (q, e_k, 0)."""
        q = x[0]
        model, data, nv = self.model, self.data, self.model.nv
        zero = np.zeros(nv)
        unit = np.eye(nv)
        out = np.empty((q.shape[0], nv, nv, nv))
        for j in range(q.shape[0]):
            for k in range(nv):
                out[j, :, :, k] = pin.computeRNEADerivatives(model, data, q[j], unit[k], zero)[1]
        return {(1, 1): out}
