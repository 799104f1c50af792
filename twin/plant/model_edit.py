"""Give a model other lumped Je, Be, L per axis by editing the MJCF's own values (the fitted model).

The lumped parameters of eq. (3) come from the compiled model (``FeedDrive.params``); this module
goes the other way. Per axis, one factor scales each of them, keeping the base model's split
between rotor and table (the ratios documented in its XML):

- Be: the ``damping`` of the axis's two joints (slide ``x<i>`` and rotor ``rotor<i>``);
- L: their ``frictionloss`` and the Coulomb and static levels of LuGre elements on them (an axis
  without any friction gets it on its rotor, as ``L*p/(2*pi)``);
- Je: the mass and inertia of the axis's bodies and its rotor's armature. A body belongs to the
  axis of the nearest of the four axis joints at or above it, so carriage 2, which rides on
  carriage 1, is axis 2's: it also counts in Je1. Je is linear in those scale factors,
  ``Je = A f``, so the factors solve a 2 x 2 system.

The edit is made on the XML elements (``xml.etree``), not through ``MjSpec.to_xml``, which writes
6 significant digits; a value that a default class supplies is written onto the element.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from twin.errors import ModelError
from twin.plant.feed_drive import AXES, FeedDrive, load_model, passive_elements
from twin.plant.model_files import scaled_numbers

LUGRE_ATTRIBUTE_LEVELS = (2, 3)
"""Where the Coulomb and static levels stand in a dcmotor's ``lugre="sigma0 sigma1 Fc Fs vs"``."""

AXIS_JOINTS = tuple((f"x{i + 1}", f"rotor{i + 1}") for i in range(len(AXES)))
"""Each axis's slide and rotor joint names."""


def body_axes(model: mujoco.MjModel) -> list[int | None]:
    """Per body, the index of the axis whose joints move it nearest (None: fixed to the world)."""
    owner = {model.joint(name).id: k for k, names in enumerate(AXIS_JOINTS) for name in names}
    axes: list[int | None] = []
    for body in range(model.nbody):
        axis, b = None, body
        while b > 0 and axis is None:
            start, count = model.body_jntadr[b], model.body_jntnum[b]
            axis = next((owner[j] for j in range(start, start + count) if j in owner), None)
            b = model.body_parentid[b]
        axes.append(axis)
    return axes


def inertia_matrix(plant: FeedDrive) -> np.ndarray:
    """A[i, g]: the part of axis i's Je [N s^2/m] that the bodies (and armature) of axis g make, so that
    Je = A @ 1. Je is linear in them: doubling group g adds its column."""
    base, axes = plant.model, body_axes(plant.model)
    rotor_dofs = [base.joint(rotor).dofadr[0] for _, rotor in AXIS_JOINTS]
    columns = []
    for g in range(len(AXES)):
        trial = plant.copy()
        double = np.array([2.0 if a == g else 1.0 for a in axes])
        trial.model.body_mass[:] = base.body_mass * double
        trial.model.body_inertia[:] = base.body_inertia * double[:, None]
        trial.model.dof_armature[rotor_dofs[g]] = 2.0 * base.dof_armature[rotor_dofs[g]]
        trial.model_changed()
        columns.append([t.Je - p.Je for t, p in zip(trial.params, plant.params)])
    return np.array(columns).T


def scale_factors(plant: FeedDrive, Je: Sequence[float], Be: Sequence[float], L: Sequence[float]) -> dict:
    """The per-axis factors that take ``plant``'s lumped values to the given ones."""
    A = inertia_matrix(plant)
    je_factor = np.linalg.solve(A, np.asarray(Je, dtype=float))
    if not np.all(je_factor > 0.0):
        raise ModelError("the fitted inertias cannot be realised by scaling the base model's masses "
                         f"(factors {', '.join(f'{f:.3g}' for f in je_factor)}): is the log of this machine?")
    be_factor = [b / p.Be if p.Be > 0.0 else math.nan for b, p in zip(Be, plant.params)]
    l_factor = [c / p.L if p.L > 0.0 else math.nan for c, p in zip(L, plant.params)]
    return {"Je": [float(f) for f in je_factor], "Be": be_factor, "L": l_factor}


def _named(root: ET.Element, tag: str, name: str) -> ET.Element:
    for element in root.iter(tag):
        if element.get("name") == name:
            return element
    raise ModelError(f"the base model has no <{tag} name='{name}'> element to edit (a name from a default "
                     "class or an included file cannot be edited here)")


def fitted_xml(plant: FeedDrive, Je: Sequence[float], Be: Sequence[float], L: Sequence[float], header: str) -> str:
    """The base model's MJCF with the lumped values ``Je``, ``Be``, ``L`` per axis, and ``header`` on top."""
    m = load_model(plant.path)     # the file's own values: FeedDrive lumps a rigid axis's friction on its rotor
    factors = scale_factors(plant, Je, Be, L)
    root = ET.parse(plant.path, ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))).getroot()
    for body, axis in zip(range(m.nbody), body_axes(m)):
        if axis is None or m.body_mass[body] == 0.0:
            continue
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, body)
        inertial = _named(root, "body", name).find("inertial")
        if inertial is None:
            raise ModelError(f"body '{name}' has no <inertial>: give it one to fit its mass")
        for attr in ("mass", "diaginertia", "fullinertia"):
            if attr in inertial.attrib:
                inertial.set(attr, scaled_numbers(inertial.get(attr), factors["Je"][axis]))
    for k, joints in enumerate(AXIS_JOINTS):
        for name in joints:
            joint, dof = _named(root, "joint", name), m.joint(name).dofadr[0]
            for attr, field, factor in (("damping", m.dof_damping, factors["Be"][k]),
                                        ("frictionloss", m.dof_frictionloss, factors["L"][k]),
                                        ("armature", m.dof_armature, factors["Je"][k])):
                if field[dof] != 0.0 and math.isfinite(factor):
                    joint.set(attr, repr(float(field[dof]) * factor))
        if not math.isfinite(factors["L"][k]) and L[k] > 0.0:    # no friction in the base: on the rotor
            _named(root, "joint", joints[1]).set("frictionloss", repr(L[k] * plant.params[k].lead_m / (2 * math.pi)))
        if not math.isfinite(factors["Be"][k]) and Be[k] > 0.0:
            _named(root, "joint", joints[0]).set("damping", repr(float(Be[k])))
    for element in passive_elements(m):
        k = AXES.index(element.axis)
        if element.lugre and math.isfinite(factors["L"][k]):
            node = _named(root, "dcmotor", element.name)
            values = [float(v) for v in node.get("lugre").split()]
            for j in LUGRE_ATTRIBUTE_LEVELS:
                values[j] *= factors["L"][k]
            node.set("lugre", " ".join(repr(v) for v in values))
    root.set("model", f"{root.get('model')}_fitted")
    return header + ET.tostring(root, encoding="unicode") + "\n"


def check_fitted(path: Path, Je: Sequence[float], Be: Sequence[float], L: Sequence[float]) -> FeedDrive:
    """Load the written model and check that it realises the fitted values (raises ModelError)."""
    plant = FeedDrive(path)
    for p, want in zip(plant.params, zip(Je, Be, L)):
        got = (p.Je, p.Be, p.L)
        if not all(math.isclose(g, w, rel_tol=1e-9, abs_tol=1e-12) for g, w in zip(got, want)):
            raise ModelError(f"{path}: the written model gives {p.name} Je, Be, L = {got}, not the fit's {want}")
    return plant

