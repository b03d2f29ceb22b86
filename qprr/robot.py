"""A manipulator model on MuJoCo: forward kinematics and body/spatial Jacobians.

Kinematics is MuJoCo's own (``mj_kinematics``, ``mj_comPos``, ``mj_jacSite``/``mj_jacBody``);
nothing here is a hand-written DH chain. The end-effector is a site or a body of the model; the
base frame is the MuJoCo world frame. The planned joints are the hinge and slide joints on the
chain from the world to the end-effector (or a chosen list); every other joint of the model
(fingers, objects in a scene) is held at the reference configuration ``qpos_ref`` (the
keyframe, else ``qpos0``) in kinematics.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import mujoco
import numpy as np

from qprr import model_info as mi
from qprr.errors import InputError, ModelError
from qprr.lie import check_finite, check_vector
from qprr.reprs import short_repr
from qprr.resources import MODELS_DIR, available_models
from qprr.validation import check_frame

#: Default closed-loop bandwidth ω (rad/s) of the tracking gains K_p = m ω², K_d = 2 m ω.
DEFAULT_BANDWIDTH = 60.0

_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])


@dataclass(eq=False, repr=False)
class Robot:
    """A serial manipulator loaded from MJCF or URDF; hinge and slide joints are planned.

    Use :meth:`Robot.load` rather than the constructor.

    Attributes:
        name: Model name (file stem).
        model: The ``mujoco.MjModel``.
        ee: Name of the end-effector frame; ``ee_kind`` says whether it is a site or a body.
        ee_site: Same as ``ee`` (kept for code written when the end-effector was a site).
        ee_kind: ``"site"`` or ``"body"`` (a body's frame is its ``xpos``/``xmat``).
        n: Number of planned joints.
        joint_names: Planned joint names in qpos order.
        qpos_adr, dof_adr: Their qpos and dof addresses in the model, shape (n,).
        qpos_ref: Full MuJoCo qpos (nq,) the other joints are held at (keyframe, else qpos0).
        ctrl_ref: Controls (nu,) of the same keyframe (zeros without one): how tracking holds
            the actuators that are not the arm's (a gripper).
        keyframe: Name of the keyframe behind ``qpos_ref``, or None.
        home_source: Where ``home`` came from (keyframe, custom numeric, argument, zeros).
        q_min, q_max: Joint position limits, shape (n,) (±inf for unlimited joints).
        qdot_max: Joint velocity limits, shape (n,) (inf when the model gives none).
        qddot_max: Acceleration limits (n,) of the custom numeric ``qprr_qddot_max`` or None.
        torque_max: Torque limits per joint, shape (n,) (inf when unlimited): see
            :func:`qprr.model_info.torque_limits`.
        kp, kd: Default PD gains for tracking, shape (n,): ``qprr_kp``/``qprr_kd`` numerics,
            else K_p,i = m_i ω², K_d,i = 2 m_i ω with m_i = 1/(M⁻¹)_ii at ``home``.
        inertia: Effective inertia m_i of each planned joint at ``home``, shape (n,).
        bandwidth: ω of the default gains (rad/s); nan when the model gives its gains.
        home: A configuration inside the limits, shape (n,) (see :meth:`load`).
    """

    name: str
    model: mujoco.MjModel
    ee_site: str | None = None
    path: Path | None = None
    ee: str | None = None
    joint_selection: Sequence[str] | None = None
    home_choice: str | np.ndarray | None = field(default=None, repr=False)
    qdot_choice: float | np.ndarray | None = field(default=None, repr=False)
    data: mujoco.MjData = field(init=False, repr=False)
    n: int = field(init=False)
    joint_names: list[str] = field(init=False)
    ee_kind: str = field(init=False)
    qpos_adr: np.ndarray = field(init=False, repr=False)
    dof_adr: np.ndarray = field(init=False, repr=False)
    qpos_ref: np.ndarray = field(init=False, repr=False)
    ctrl_ref: np.ndarray = field(init=False, repr=False)
    keyframe: str | None = field(init=False)
    home_source: str = field(init=False)
    q_min: np.ndarray = field(init=False, repr=False)
    q_max: np.ndarray = field(init=False, repr=False)
    qdot_max: np.ndarray = field(init=False, repr=False)
    qddot_max: np.ndarray | None = field(init=False, repr=False)
    torque_max: np.ndarray = field(init=False, repr=False)
    kp: np.ndarray = field(init=False, repr=False)
    kd: np.ndarray = field(init=False, repr=False)
    inertia: np.ndarray = field(init=False, repr=False)
    bandwidth: float = field(init=False)
    home: np.ndarray = field(init=False, repr=False)

    def __repr__(self) -> str:
        return short_repr(self, {"name": self.name, "n": self.n, "ee": self.ee,
                                 "ee_kind": self.ee_kind, "home": self.home_source,
                                 "path": str(self.path) if self.path else None})

    def __post_init__(self) -> None:
        m = self.model
        if m.njnt == 0:
            raise ModelError(f"model {self.name!r} has no joints.")
        if self.ee is not None and self.ee_site is not None and self.ee != self.ee_site:
            raise InputError("ee", f"ee={self.ee!r} and ee_site={self.ee_site!r} disagree; "
                                   "pass only ee.")
        try:
            self.ee_kind, self._frame, self.ee = mi.resolve_ee(m, self.ee or self.ee_site)
            body = self._frame if self.ee_kind == "body" else int(m.site_bodyid[self._frame])
            ids = (mi.chain_joints(m, body) if self.joint_selection is None
                   else mi.select_joints(m, list(self.joint_selection)))
        except ModelError as err:
            raise ModelError(f"model {self.name!r}: {err}") from None
        self._chain = self._chain_positions(body, ids)
        self.ee_site = self.ee
        self._joint_ids = np.array(ids, dtype=np.int64)
        self.n = len(ids)
        self.joint_names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
                            for j in ids]
        self.qpos_adr = m.jnt_qposadr[self._joint_ids].astype(np.int64)
        self.dof_adr = m.jnt_dofadr[self._joint_ids].astype(np.int64)
        limited = m.jnt_limited[self._joint_ids].astype(bool)
        rng = m.jnt_range[self._joint_ids]
        self.q_min = np.where(limited, rng[:, 0], -np.inf)
        self.q_max = np.where(limited, rng[:, 1], np.inf)
        self._read_home()
        self.qdot_max, self.qddot_max = self._read_qdot_max(), self._numeric("qprr_qddot_max")
        self.torque_max = mi.torque_limits(m, ids)
        self._read_gains()
        self.data = mujoco.MjData(m)
        self._bind_views()

    # -- what the model says ----------------------------------------------------------------

    def _chain_positions(self, body: int, ids: list[int]) -> tuple[np.ndarray, int] | None:
        """Where the planned joints sit in the default chain, so that custom numerics written
        for the chain also serve a selection of its joints; None when some are off it."""
        try:
            chain = mi.chain_joints(self.model, body)
        except ModelError:
            return None
        if not set(ids) <= set(chain):
            return None
        return np.array([chain.index(j) for j in ids], dtype=np.int64), len(chain)

    def _numeric(self, name: str) -> np.ndarray | None:
        return mi.custom_numeric(self.model, name, self.n, self._chain)

    def _read_home(self) -> None:
        """qpos_ref / ctrl_ref from the keyframe, and home: argument > keyframe > numeric >
        zeros clipped to the limits."""
        m, choice = self.model, self.home_choice
        named = isinstance(choice, str)
        key = mi.keyframe_id(m, choice if isinstance(choice, str) else "home", required=named)
        self.keyframe = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_KEY, key) if key >= 0 else None
        self.qpos_ref = np.array(m.key_qpos[key] if key >= 0 else m.qpos0, dtype=np.float64)
        self.ctrl_ref = np.array(m.key_ctrl[key] if key >= 0 else np.zeros(m.nu),
                                 dtype=np.float64)
        numeric = self._numeric("qprr_home")
        if choice is not None and not isinstance(choice, str):
            self.home = check_vector(np.asarray(choice), self.n, "home").copy()
            self.home_source = "argument"
        elif key >= 0:
            self.home = self.qpos_ref[self.qpos_adr].copy()
            self.home_source = f"keyframe {self.keyframe!r}"
        elif numeric is not None:
            self.home, self.home_source = numeric, "custom numeric qprr_home"
        else:
            lo = np.where(np.isfinite(self.q_min), self.q_min, -np.pi)
            hi = np.where(np.isfinite(self.q_max), self.q_max, np.pi)
            self.home, self.home_source = np.clip(np.zeros(self.n), lo, hi), "zeros clipped " \
                "to the limits"

    def _read_qdot_max(self) -> np.ndarray:
        """Argument > ``qprr_qdot_max`` numeric > URDF ``<limit velocity>`` > inf."""
        if self.qdot_choice is not None:
            qd = np.array(self.qdot_choice, dtype=np.float64)
            qd = np.full(self.n, float(qd)) if qd.ndim == 0 else qd
            if qd.shape != (self.n,) or np.any(np.isnan(qd)) or np.any(qd <= 0):
                raise InputError("qdot_max", f"expected a scalar or {self.n} values > 0 (inf "
                                             f"for none), got {self.qdot_choice!r}.")
            return qd
        numeric = self._numeric("qprr_qdot_max")
        if numeric is not None:
            return numeric
        out = np.full(self.n, np.inf)
        if self.path is not None and self.path.suffix.lower() in mi.URDF_SUFFIXES:
            urdf = mi.urdf_velocity_limits(self.path)
            out = np.array([urdf.get(j, np.inf) for j in self.joint_names])
        return out

    def _read_gains(self) -> None:
        m = self.model
        qpos = self.qpos_ref.copy()
        qpos[self.qpos_adr] = self.home
        self.inertia = mi.effective_inertia(mi.arm_inertia(m, qpos, self.dof_adr))
        kp, kd = self._numeric("qprr_kp"), self._numeric("qprr_kd")
        bw = mi.custom_numeric(m, "qprr_bandwidth")
        self.bandwidth = float(bw[0]) if bw is not None else DEFAULT_BANDWIDTH
        if kp is None:
            self.kp = self.inertia * self.bandwidth**2
            self.kd = 2.0 * self.inertia * self.bandwidth if kd is None else kd
        else:
            self.bandwidth = float("nan")
            self.kp = kp
            self.kd = kd if kd is not None else 2.0 * np.sqrt(kp)

    # -- buffers, pickling ------------------------------------------------------------------

    def _bind_views(self) -> None:
        """Buffers and views into ``data`` for the kinematics kernel (rebuilt on unpickling,
        where ``data`` is a copy); addresses are mapped here once, not per call."""
        d = self.data
        d.qpos[:] = self.qpos_ref
        self._jac_world = np.empty((2, 3, self.model.nv))  # (J_p, J_ω), world axes
        self._qpos = d.qpos
        self._qsel = mi.contiguous(self.qpos_adr)
        self._dsel = mi.contiguous(self.dof_adr)
        self._all_dofs = isinstance(self._dsel, slice) and self._dsel == slice(0, self.model.nv)
        self._jac_fn = mujoco.mj_jacSite if self.ee_kind == "site" else mujoco.mj_jacBody
        self._R, self._p = self.frame_views(d)

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        for key in ("_jac_world", "_qpos", "_R", "_p", "_jac_fn"):
            state.pop(key, None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._bind_views()

    def frame_views(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Views ``(R, p)`` of the end-effector's rotation (3×3) and position (3,) in ``data``
        (site or body frame), valid after any kinematics call on that data."""
        if self.ee_kind == "site":
            return data.site_xmat[self._frame].reshape(3, 3), data.site_xpos[self._frame]
        return data.xmat[self._frame].reshape(3, 3), data.xpos[self._frame]

    def full_qpos(self, q: np.ndarray) -> np.ndarray:
        """The model's qpos (nq,) for planned joints q: ``qpos_ref`` with q at ``qpos_adr``."""
        out = self.qpos_ref.copy()
        out[self.qpos_adr] = q
        return cast(np.ndarray, out)

    @classmethod
    def load(
        cls,
        name_or_path: str | os.PathLike[str],
        ee: str | None = None,
        *,
        joints: Sequence[str] | None = None,
        home: str | np.ndarray | None = None,
        qdot_max: float | np.ndarray | None = None,
        ee_site: str | None = None,
    ) -> Robot:
        """Load a shipped model by name (``"panda"``, ``"ur5e"``, ``"planar3r"``), or an MJCF
        (``.xml``) or URDF (``.urdf``) file such as a MuJoCo Menagerie arm.

        Args:
            name_or_path: A name from :func:`available_models` or a path to a model file.
            ee: The end-effector: a site or a body (a site wins when both have the name).
                None → the site ``ee``.
            joints: Names of the joints to plan; None → the hinge and slide joints on the
                chain from the world to the end-effector, in qpos order. The other joints are
                held at ``qpos_ref`` in kinematics and simulated as they are in tracking.
            home: None → the model's keyframe ``home`` when it has one, else the custom
                numeric ``qprr_home``, else zeros clipped to the limits; a keyframe name; or
                an array of n joint values.
            qdot_max: Joint velocity limits (scalar or (n,)); None → the custom numeric
                ``qprr_qdot_max``, else a URDF's ``<limit velocity>``, else none (inf).
            ee_site: Former name of ``ee`` (a site), still accepted.

        Raises:
            ModelError: Unknown name, unreadable file, no such end-effector (the message lists
                the sites and bodies), unknown joints or keyframe, free/ball joints on the chain.
        """
        if not isinstance(name_or_path, (str, os.PathLike)):
            raise InputError("name_or_path", f"expected a model name or a file path, got "
                                             f"{name_or_path!r}; shipped models are "
                                             f"{available_models()}.")
        path = Path(name_or_path)
        if path.suffix.lower() not in mi.MJCF_SUFFIXES + mi.URDF_SUFFIXES:
            shipped = MODELS_DIR / f"{name_or_path}.xml"
            if not shipped.exists():
                raise ModelError(
                    f"unknown model {str(name_or_path)!r}; shipped models are "
                    f"{available_models()} (or pass a path to an MJCF .xml or a .urdf file)."
                )
            path = shipped
        model = mi.load_model(path)
        return cls(name=path.stem, model=model, ee_site=ee_site, path=path, ee=ee,
                   joint_selection=joints, home_choice=home, qdot_choice=qdot_max)

    # -- kinematics -------------------------------------------------------------------------

    def check_q(self, q: np.ndarray, name: str = "q") -> np.ndarray:
        """Return q as a finite float64 vector of shape (n,), or raise :class:`InputError`."""
        return check_vector(q, self.n, name)

    def _kinematics(self, q: np.ndarray) -> None:
        self._qpos[self._qsel] = q
        mujoco.mj_kinematics(self.model, self.data)

    def last_pose(self) -> np.ndarray:
        """g(q) of the q last passed to a kinematics call (:meth:`jacobian_into`, :meth:`fk`,
        :meth:`fk_jacobian`)."""
        g = np.empty((4, 4))
        g[:3, :3] = self._R
        g[:3, 3] = self._p
        g[3] = _LAST_ROW
        return g

    def jacobian_into(self, q: np.ndarray, out: np.ndarray, frame: str = "body") -> None:
        """Write the end-effector Jacobian at q into ``out`` (6×n, C-ordered float64): the
        allocation-free kernel of :meth:`fk_jacobian`, for loops that keep one buffer.

        q is not validated here (pass a finite float64 vector of shape (n,)); afterwards
        :meth:`last_pose` gives g(q). ``frame``: ``"body"`` for J^b (g⁻¹ġ = J^b θ̇),
        ``"spatial"`` for J^s (ġg⁻¹ = J^s θ̇); rows (v, ω).
        """
        self._kinematics(q)
        m, d = self.model, self.data
        mujoco.mj_comPos(m, d)
        jac = self._jac_world
        self._jac_fn(m, d, jac[0], jac[1], self._frame)  # mj_jacSite or mj_jacBody
        cols = jac if self._all_dofs else jac[:, :, self._dsel]
        if frame == "body":
            # J^b = [Rᵀ J_p; Rᵀ J_ω] (Lynch & Park eq. 5.18, from world-frame point Jacobians).
            np.matmul(self._R.T, cols, out=out.reshape(2, 3, -1))
        else:
            # J^s = [J_p + [p] J_ω; J_ω]: v_s = ṗ − ω × p = ṗ + p × ω (Lynch & Park eq. 5.11).
            x, y, z = self._p
            out[:3] = cols[0] + np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]]) @ cols[1]
            out[3:] = cols[1]

    def fk(self, q: np.ndarray) -> np.ndarray:
        """Forward kinematics g(θ): the 4×4 pose of the end-effector in the base frame.

        Args:
            q: One configuration (n,), or a batch (K, n).

        Returns:
            The pose (4, 4), or the poses (K, 4, 4) of a batch.
        """
        a = np.asarray(q, dtype=np.float64)
        if a.ndim != 2:
            self._kinematics(self.check_q(a))
            return self.last_pose()
        if a.shape[1] != self.n:
            raise InputError("q", f"expected shape ({self.n},) or (K, {self.n}), got {a.shape}.")
        check_finite(a, "q")
        out = np.empty((a.shape[0], 4, 4))
        out[:, 3] = _LAST_ROW
        for k in range(a.shape[0]):
            self._kinematics(a[k])
            out[k, :3, :3] = self._R
            out[k, :3, 3] = self._p
        return out

    def fk_jacobian(self, q: np.ndarray, frame: str = "body") -> tuple[np.ndarray, np.ndarray]:
        """Pose g(θ) and Jacobian of the end-effector in one kinematics pass.

        Args:
            q: Joint configuration, shape (n,).
            frame: ``"body"`` for J^b with g⁻¹ġ = J^b θ̇, ``"spatial"`` for J^s with
                ġg⁻¹ = J^s θ̇.

        Returns:
            ``(g, J)``: the 4×4 pose and the 6×n Jacobian with rows (v, ω).
        """
        check_frame(frame)
        jac = np.empty((6, self.n))
        self.jacobian_into(self.check_q(q), jac, frame)
        return self.last_pose(), jac

    def jacobian(self, q: np.ndarray, frame: str = "body") -> np.ndarray:
        """The 6×n end-effector Jacobian, rows (v, ω).

        Args:
            q: Joint configuration, shape (n,).
            frame: ``"body"``: J^b with g⁻¹ġ = J^b θ̇ (the default); ``"spatial"``: J^s with
                ġg⁻¹ = J^s θ̇.
        """
        return self.fk_jacobian(q, frame)[1]

    def within_limits(self, q: np.ndarray, tol: float = 0.0) -> bool:
        """True when q_min − tol ≤ q ≤ q_max + tol for every joint."""
        q = self.check_q(q)
        return bool(np.all(q >= self.q_min - tol) and np.all(q <= self.q_max + tol))

    def random_configuration(self, rng: np.random.Generator, margin: float = 0.0) -> np.ndarray:
        """A uniformly random q within the limits shrunk by ``margin`` (±π for unlimited)."""
        lo = np.where(np.isfinite(self.q_min), self.q_min, -np.pi) + margin
        hi = np.where(np.isfinite(self.q_max), self.q_max, np.pi) - margin
        return rng.uniform(lo, hi)


__all__ = ["DEFAULT_BANDWIDTH", "MODELS_DIR", "Robot", "available_models"]
