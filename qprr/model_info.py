"""What qprr reads from a MuJoCo model: the file, the end-effector frame, the joint chain,
keyframes, torque limits, custom numerics and the joint-space inertia used for default gains.

These are the model-reading helpers behind :class:`qprr.Robot`; they take a ``mujoco.MjModel``
and return plain numbers, names and ids.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import cast

import mujoco
import numpy as np

from qprr.errors import ModelError

#: Suffixes loaded as MJCF; ``.urdf`` goes through MuJoCo's URDF import.
MJCF_SUFFIXES = (".xml", ".mjcf")
URDF_SUFFIXES = (".urdf",)

_HINGE, _SLIDE = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)
_JOINT_KIND = {_HINGE: "hinge", _SLIDE: "slide", int(mujoco.mjtJoint.mjJNT_BALL): "ball",
               int(mujoco.mjtJoint.mjJNT_FREE): "free"}


def _names(model: mujoco.MjModel, obj: mujoco.mjtObj, count: int) -> list[str]:
    return [mujoco.mj_id2name(model, obj, i) or f"#{i}" for i in range(count)]


def load_model(path: Path) -> mujoco.MjModel:
    """Compile an MJCF or URDF file.

    URDF files are compiled with ``fusestatic`` off, so links attached by fixed joints (a
    ``tool0`` or flange link) stay bodies that can be named as end-effectors.

    Raises:
        ModelError: The file is missing or MuJoCo cannot compile it.
    """
    if not path.exists():
        raise ModelError(f"model file {str(path)!r} does not exist.")
    try:
        if path.suffix.lower() in URDF_SUFFIXES:
            spec = mujoco.MjSpec.from_file(str(path))
            spec.compiler.fusestatic = False
            return spec.compile()
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as err:
        raise ModelError(f"MuJoCo could not load {str(path)!r}: {err}") from err


def urdf_velocity_limits(path: Path) -> dict[str, float]:
    """``<limit velocity=...>`` of each URDF joint that has one (MuJoCo does not keep them)."""
    out: dict[str, float] = {}
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return out
    for joint in root.iter("joint"):
        lim = joint.find("limit")
        if lim is not None and lim.get("velocity") is not None and joint.get("name"):
            v = float(lim.get("velocity", "0"))
            if v > 0:
                out[str(joint.get("name"))] = v
    return out


def resolve_ee(model: mujoco.MjModel, ee: str | None) -> tuple[str, int, str]:
    """The end-effector frame ``(kind, id, name)``, kind ``"site"`` or ``"body"``.

    A site wins over a body of the same name. Without ``ee``, the site ``ee``.

    Raises:
        ModelError: No such site or body; the message lists the model's sites and bodies.
    """
    name = "ee" if ee is None else str(ee)
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
    if sid >= 0:
        return "site", sid, name
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    if bid > 0:  # the world body is no end-effector
        return "body", bid, name
    sites = _names(model, mujoco.mjtObj.mjOBJ_SITE, model.nsite)
    bodies = _names(model, mujoco.mjtObj.mjOBJ_BODY, model.nbody)[1:]
    hint = ("name the end-effector with ee='<site or body>'" if ee is None
            else "pass one of these as ee=")
    raise ModelError(
        f"no site or body {name!r}; its sites are {sites} and its bodies {bodies}: "
        f"{hint} (or add <site name='ee'/> to the end-effector body)."
    )


def chain_joints(model: mujoco.MjModel, body: int) -> list[int]:
    """Ids of the joints from the world to ``body``, in qpos order (hinge and slide only).

    Raises:
        ModelError: A free or ball joint on the chain, or no joint at all.
    """
    ids: list[int] = []
    b = body
    while b > 0:
        start, count = model.body_jntadr[b], model.body_jntnum[b]
        ids.extend(range(start, start + count) if count > 0 else [])
        b = model.body_parentid[b]
    bad = [j for j in ids if int(model.jnt_type[j]) not in (_HINGE, _SLIDE)]
    if bad:
        names = [f"{_names(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt)[j]} "
                 f"({_JOINT_KIND[int(model.jnt_type[j])]})" for j in bad]
        raise ModelError(
            f"the chain to the end-effector has joints qprr cannot handle (free or ball): "
            f"{names}. Only hinge and slide joints are supported; weld the base, or pass "
            "joints=[...] and keep the free/ball joints off the chain."
        )
    if not ids:
        raise ModelError("the end-effector is fixed to the world: its chain has no joints. "
                         "Choose an end-effector on a moving body (ee=...).")
    return sorted(ids, key=lambda j: int(model.jnt_qposadr[j]))


def select_joints(model: mujoco.MjModel, names: list[str]) -> list[int]:
    """Ids of the named hinge/slide joints, in qpos order.

    Raises:
        ModelError: Unknown, repeated or unsupported joint names (the message lists the model's).
    """
    every = _names(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt)
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, str(n)) for n in names]
    unknown = [n for n, j in zip(names, ids, strict=True) if j < 0]
    if unknown or not names:
        raise ModelError(f"unknown joints {unknown}; the model's joints are {every}.")
    if len(set(ids)) != len(ids):
        raise ModelError(f"joints {list(names)} name a joint twice.")
    bad = [every[j] for j in ids if int(model.jnt_type[j]) not in (_HINGE, _SLIDE)]
    if bad:
        raise ModelError(f"joints {bad} are free or ball joints; only hinge and slide joints "
                         "can be planned.")
    return sorted(ids, key=lambda j: int(model.jnt_qposadr[j]))


def keyframe_id(model: mujoco.MjModel, name: str, *, required: bool) -> int:
    """Id of the keyframe ``name``; -1 when absent and not ``required``.

    Raises:
        ModelError: ``required`` and no such keyframe (the message lists the keyframes).
    """
    k = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, name)
    if k < 0 and required:
        keys = _names(model, mujoco.mjtObj.mjOBJ_KEY, model.nkey)
        raise ModelError(f"model has no keyframe {name!r}; its keyframes are {keys}.")
    return cast(int, k)


def custom_numeric(model: mujoco.MjModel, name: str, n: int | None = None,
                   chain: tuple[np.ndarray, int] | None = None) -> np.ndarray | None:
    """``<custom><numeric name=...>``, or None when the model has none.

    With ``n``: the values of the n planned joints. The numeric holds either n values, or one
    per joint of the default chain (the chain to the end-effector); ``chain`` is then
    ``(positions of the planned joints in that chain, length of the chain)``.

    Raises:
        ModelError: The numeric has neither length.
    """
    idx = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if idx < 0:
        return None
    adr, size = model.numeric_adr[idx], model.numeric_size[idx]
    data = np.array(model.numeric_data[adr : adr + size], dtype=np.float64)
    if n is None or data.size == n:
        return data
    if chain is not None and data.size == chain[1]:
        return cast("np.ndarray | None", data[chain[0]])
    raise ModelError(f"custom numeric {name!r} has {data.size} values, expected {n} (one per "
                     "planned joint, in qpos order, or one per joint of the chain to the "
                     "end-effector).")


def is_motor(model: mujoco.MjModel, a: int) -> bool:
    """A joint actuator with force = gain · gear · ctrl: no dynamics, fixed gain, no bias."""
    return bool(
        model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
        and model.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_NONE
        and model.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
        and model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE
    )


def joint_actuators(model: mujoco.MjModel, joint: int) -> list[int]:
    """Actuators whose transmission is ``joint``."""
    return [a for a in range(model.nu)
            if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
            and model.actuator_trnid[a, 0] == joint]


def torque_limits(model: mujoco.MjModel, joints: list[int]) -> np.ndarray:
    """Torque (force) limit per joint: the smallest of the joint's ``actuatorfrcrange``, its
    actuators' ``forcerange`` × |gear|, and a motor's ``ctrlrange`` × |gain · gear|; inf when
    none applies. A position servo's ctrlrange is a position range and is never used."""
    out = np.full(len(joints), np.inf)
    for i, j in enumerate(joints):
        if model.jnt_actfrclimited[j]:
            out[i] = min(out[i], float(np.max(np.abs(model.jnt_actfrcrange[j]))))
        for a in joint_actuators(model, j):
            gear = abs(float(model.actuator_gear[a, 0]))
            if model.actuator_forcelimited[a]:
                out[i] = min(out[i], gear * float(np.max(np.abs(model.actuator_forcerange[a]))))
            if is_motor(model, a) and model.actuator_ctrllimited[a]:
                gain = abs(float(model.actuator_gainprm[a, 0]))
                ctrl = float(np.max(np.abs(model.actuator_ctrlrange[a])))
                out[i] = min(out[i], gain * gear * ctrl)
    return out


def arm_inertia(model: mujoco.MjModel, qpos: np.ndarray, dofs: np.ndarray) -> np.ndarray:
    """The joint-space inertia M_aa(q) of the planned dofs (``mj_fullM``, armature included)."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    if hasattr(data, "qM"):  # MuJoCo < 4: mj_fullM(m, dst, qM)
        mujoco.mj_fullM(model, M, data.qM)
    else:  # MuJoCo ≥ 4: mj_fullM(m, d, dst)
        mujoco.mj_fullM(model, data, M)
    return cast(np.ndarray, M[np.ix_(dofs, dofs)])


def effective_inertia(M: np.ndarray) -> np.ndarray:
    """m_i = 1 / (M⁻¹)_ii: the inertia joint i feels when the other planned joints are free.

    m_i ≤ M_ii. Gains K = diag(m) ω² keep every eigenvalue of M⁻¹K at most n ω² (their sum is
    tr(M⁻¹K) = n ω²), where gains from the diagonal M_ii can put a light, strongly coupled
    wrist far above ω².
    """
    return 1.0 / np.diag(np.linalg.inv(M))
def contiguous(adr: np.ndarray) -> slice | np.ndarray:
    """A slice when the addresses are contiguous (views, no copies in the hot path)."""
    if adr.size and np.array_equal(adr, np.arange(adr[0], adr[0] + adr.size)):
        return slice(int(adr[0]), int(adr[0]) + int(adr.size))
    return adr



