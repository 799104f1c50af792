"""The model's visual geometry and body poses, for viewers that have no MJCF loader (Rerun).

The geometry is read from the compiled model once (shape, size, colour, pose in its body);
the bodies' world poses come from forward kinematics of recorded joint positions.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class Geom:
    """One visual geom.

    Attributes:
        name: geom name (or ``geom<id>``).
        body: name of the body it belongs to (``world`` for the static scene).
        kind: MuJoCo geom type name (``box``, ``cylinder``, ``sphere``, ``capsule``, ``plane``, ...).
        size: MuJoCo's geom_size (half-sizes, radius, half-length) [m].
        pos: position in the body frame [m].
        quat: orientation in the body frame, (w, x, y, z).
        rgba: colour, 0..1.
    """

    name: str
    body: str
    kind: str
    size: tuple[float, float, float]
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    rgba: tuple[float, float, float, float]


def _name(model: mujoco.MjModel, obj: mujoco.mjtObj, i: int, prefix: str) -> str:
    return mujoco.mj_id2name(model, obj, i) or f"{prefix}{i}"


def visual_geoms(model: mujoco.MjModel, max_group: int = 2) -> list[Geom]:
    """The geoms a viewer should draw: groups 0..max_group, with their material's colour."""
    geoms = []
    for i in range(model.ngeom):
        if model.geom_group[i] > max_group:
            continue
        mat = model.geom_matid[i]
        rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[i]
        geoms.append(Geom(
            name=_name(model, mujoco.mjtObj.mjOBJ_GEOM, i, "geom"),
            body=_name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[i], "body"),
            kind=mujoco.mjtGeom(model.geom_type[i]).name[len("mjGEOM_"):].lower(),
            size=tuple(float(s) for s in model.geom_size[i]),
            pos=tuple(float(p) for p in model.geom_pos[i]),
            quat=tuple(float(q) for q in model.geom_quat[i]),
            rgba=tuple(float(c) for c in rgba)))
    return geoms


def moving_bodies(model: mujoco.MjModel) -> list[str]:
    """Bodies that move (they, or an ancestor, have a joint)."""
    names = []
    for b in range(1, model.nbody):
        ancestor = b
        while ancestor > 0 and model.body_jntnum[ancestor] == 0:
            ancestor = model.body_parentid[ancestor]
        if ancestor > 0:
            names.append(_name(model, mujoco.mjtObj.mjOBJ_BODY, b, "body"))
    return names


class Kinematics:
    """World poses of chosen bodies, and of a tool site, for given joint positions.

    Args:
        model: the compiled model.
        bodies: names of the bodies to report.
        tool_site: site whose world position is reported too (if the model has no such site,
            the last body's position stands in).
    """

    def __init__(self, model: mujoco.MjModel, bodies: list[str], tool_site: str = "tool"):
        self.model = model
        self.data = mujoco.MjData(model)
        self.bodies = bodies
        self._ids = [model.body(name).id for name in bodies]
        self._site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, tool_site)

    def poses(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For each qpos row: body positions (n, bodies, 3) [m], body quaternions (n, bodies, 4)
        as (x, y, z, w), and the tool site's position (n, 3) [m]."""
        n = len(qpos)
        pos = np.empty((n, len(self._ids), 3))
        quat = np.empty((n, len(self._ids), 4))
        tool = np.empty((n, 3))
        for k in range(n):
            self.data.qpos[:] = qpos[k]
            mujoco.mj_kinematics(self.model, self.data)
            pos[k] = self.data.xpos[self._ids]
            quat[k] = self.data.xquat[self._ids][:, [1, 2, 3, 0]]
            tool[k] = self.data.site_xpos[self._site] if self._site >= 0 else pos[k, -1]
        return pos, quat, tool
