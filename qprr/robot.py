"""A manipulator model on MuJoCo: forward kinematics and body/spatial Jacobians.

Kinematics is MuJoCo's own (``mj_kinematics``, ``mj_comPos``, ``mj_jacSite``); nothing here is a
hand-written DH chain. The end-effector is a site (``ee`` by default); the base frame is the
MuJoCo world frame.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from qprr.errors import InputError, ModelError
from qprr.lie import check_vector
from qprr.resources import models_dir as _models_dir

#: Folder of the shipped MJCF models: ``$QPRR_MODELS``, else the installed package
#: ``qprr.models`` (the repository's top-level ``models/``, mapped into wheels, sdists and
#: editable installs by ``pyproject.toml``), else ``models/`` next to a source checkout.
MODELS_DIR = Path(os.environ.get("QPRR_MODELS", "") or _models_dir())

_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])

_SUPPORTED = {int(mujoco.mjtJoint.mjJNT_HINGE): "hinge", int(mujoco.mjtJoint.mjJNT_SLIDE): "slide"}


def available_models() -> list[str]:
    """Names of the models shipped in :data:`MODELS_DIR` (file stems of ``*.xml``)."""
    return sorted(p.stem for p in MODELS_DIR.glob("*.xml"))


def _custom_numeric(model: mujoco.MjModel, name: str, n: int) -> np.ndarray | None:
    """Read ``<custom><numeric name=...>`` of length n, or None when the model has none."""
    idx = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if idx < 0:
        return None
    adr, size = model.numeric_adr[idx], model.numeric_size[idx]
    data = np.array(model.numeric_data[adr : adr + size], dtype=np.float64)
    if data.shape != (n,):
        raise ModelError(f"custom numeric {name!r} has {data.size} values, expected {n}.")
    return data


@dataclass(eq=False)
class Robot:
    """A serial manipulator loaded from MJCF, with hinge and slide joints only.

    Use :meth:`Robot.load` rather than the constructor.

    Attributes:
        name: Model name (file stem).
        model: The ``mujoco.MjModel``.
        ee_site: Name of the end-effector site.
        n: Number of joints.
        joint_names: Joint names in qpos order.
        q_min, q_max: Joint position limits, shape (n,) (±inf for unlimited joints).
        qdot_max: Joint velocity limits, shape (n,) (inf when the model gives none).
        torque_max: Actuator torque limits per joint, shape (n,) (inf when unlimited).
        kp, kd: Default PD gains for tracking, shape (n,).
        home: A well-conditioned configuration inside the limits, shape (n,).
    """

    name: str
    model: mujoco.MjModel
    ee_site: str
    path: Path | None = None
    data: mujoco.MjData = field(init=False, repr=False)
    n: int = field(init=False)
    joint_names: list[str] = field(init=False)
    q_min: np.ndarray = field(init=False, repr=False)
    q_max: np.ndarray = field(init=False, repr=False)
    qdot_max: np.ndarray = field(init=False, repr=False)
    torque_max: np.ndarray = field(init=False, repr=False)
    kp: np.ndarray = field(init=False, repr=False)
    kd: np.ndarray = field(init=False, repr=False)
    home: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        m = self.model
        bad = [
            mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"#{j}"
            for j in range(m.njnt)
            if int(m.jnt_type[j]) not in _SUPPORTED
        ]
        if bad:
            raise ModelError(
                f"model {self.name!r} has joints qprr cannot handle yet (free or ball): {bad}. "
                "Only hinge and slide joints are supported; weld the base or remove them."
            )
        if m.njnt == 0:
            raise ModelError(f"model {self.name!r} has no joints.")
        self._site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, self.ee_site)
        if self._site < 0:
            sites = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SITE, i) for i in range(m.nsite)]
            raise ModelError(
                f"model {self.name!r} has no site {self.ee_site!r}; its sites are {sites}. "
                "Pass ee_site=... or add <site name='ee'/> to the end-effector body."
            )
        self.data = mujoco.MjData(m)
        self.n = int(m.nq)
        self._bind_views()
        self.joint_names = [
            mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}" for j in range(m.njnt)
        ]
        limited = m.jnt_limited.astype(bool)
        self.q_min = np.where(limited, m.jnt_range[:, 0], -np.inf)
        self.q_max = np.where(limited, m.jnt_range[:, 1], np.inf)
        qd = _custom_numeric(m, "qprr_qdot_max", self.n)
        self.qdot_max = qd if qd is not None else np.full(self.n, np.inf)
        self.torque_max = np.full(self.n, np.inf)
        for a in range(m.nu):
            if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and m.actuator_ctrllimited[a]:
                dof = m.jnt_dofadr[m.actuator_trnid[a, 0]]
                gear = abs(m.actuator_gear[a, 0])
                self.torque_max[dof] = gear * np.max(np.abs(m.actuator_ctrlrange[a]))
        kp = _custom_numeric(m, "qprr_kp", self.n)
        kd = _custom_numeric(m, "qprr_kd", self.n)
        self.kp = kp if kp is not None else np.full(self.n, 100.0)
        self.kd = kd if kd is not None else 2.0 * np.sqrt(self.kp)
        home = _custom_numeric(m, "qprr_home", self.n)
        if home is None:
            lo = np.where(np.isfinite(self.q_min), self.q_min, -np.pi)
            hi = np.where(np.isfinite(self.q_max), self.q_max, np.pi)
            home = np.clip(np.zeros(self.n), lo, hi)
        self.home = home

    def _bind_views(self) -> None:
        """Buffers and views into ``data`` for the kinematics kernel (rebuilt on unpickling,
        where ``data`` is a copy)."""
        d = self.data
        self._jac_world = np.empty((2, 3, self.model.nv))  # mj_jacSite's (J_p, J_ω), world axes
        self._qpos = d.qpos
        self._site_R = d.site_xmat[self._site].reshape(3, 3)
        self._site_p = d.site_xpos[self._site]

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        for key in ("_jac_world", "_qpos", "_site_R", "_site_p"):
            state.pop(key, None)
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._bind_views()

    @classmethod
    def load(cls, name_or_path: str | os.PathLike[str], ee_site: str = "ee") -> Robot:
        """Load a shipped model by name (``"panda"``, ``"ur5e"``, ``"planar3r"``) or an MJCF path.

        Args:
            name_or_path: A name from :func:`available_models` or a path to an MJCF file.
            ee_site: Name of the end-effector site.

        Raises:
            ModelError: Unknown name, unreadable file, unsupported joints or missing site.
        """
        path = Path(name_or_path)
        if path.suffix.lower() != ".xml":
            shipped = MODELS_DIR / f"{name_or_path}.xml"
            if not shipped.exists():
                raise ModelError(
                    f"unknown model {str(name_or_path)!r}; shipped models are "
                    f"{available_models()} (or pass a path to an MJCF .xml file)."
                )
            path = shipped
        if not path.exists():
            raise ModelError(f"MJCF file {str(path)!r} does not exist.")
        try:
            model = mujoco.MjModel.from_xml_path(str(path))
        except ValueError as err:
            raise ModelError(f"MuJoCo could not load {str(path)!r}: {err}") from err
        return cls(name=path.stem, model=model, ee_site=ee_site, path=path)

    # -- kinematics -------------------------------------------------------------------------

    def check_q(self, q: np.ndarray, name: str = "q") -> np.ndarray:
        """Return q as a finite float64 vector of shape (n,), or raise :class:`InputError`."""
        return check_vector(q, self.n, name)

    def _kinematics(self, q: np.ndarray) -> None:
        self._qpos[:] = q
        mujoco.mj_kinematics(self.model, self.data)

    def last_pose(self) -> np.ndarray:
        """g(q) of the q last passed to a kinematics call (:meth:`jacobian_into`, :meth:`fk`,
        :meth:`fk_jacobian`)."""
        g = np.empty((4, 4))
        g[:3, :3] = self._site_R
        g[:3, 3] = self._site_p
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
        mujoco.mj_jacSite(m, d, jac[0], jac[1], self._site)
        if frame == "body":
            # J^b = [Rᵀ J_p; Rᵀ J_ω] (Lynch & Park eq. 5.18, from world-frame point Jacobians).
            np.matmul(self._site_R.T, jac, out=out.reshape(2, 3, -1))
        else:
            # J^s = [J_p + [p] J_ω; J_ω]: v_s = ṗ − ω × p = ṗ + p × ω (Lynch & Park eq. 5.11).
            x, y, z = self._site_p
            out[:3] = jac[0] + np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]]) @ jac[1]
            out[3:] = jac[1]

    def fk(self, q: np.ndarray) -> np.ndarray:
        """Forward kinematics g(θ): the 4×4 pose of the end-effector site in the base frame."""
        self._kinematics(self.check_q(q))
        return self.last_pose()

    def fk_jacobian(self, q: np.ndarray, frame: str = "body") -> tuple[np.ndarray, np.ndarray]:
        """Pose g(θ) and Jacobian of the end-effector in one kinematics pass.

        Args:
            q: Joint configuration, shape (n,).
            frame: ``"body"`` for J^b with g⁻¹ġ = J^b θ̇, ``"spatial"`` for J^s with
                ġg⁻¹ = J^s θ̇.

        Returns:
            ``(g, J)``: the 4×4 pose and the 6×n Jacobian with rows (v, ω).
        """
        if frame not in ("body", "spatial"):
            raise InputError("frame", f"expected 'body' or 'spatial', got {frame!r}.")
        jac = np.empty((6, self.model.nv))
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
