"""Plant and gain variations of a run: what a sweep varies, as factors on the model's values.

A variant is a set of named values. The plant factors scale fields of the compiled MJCF model
(1 keeps the file's value), so a variant is the plant a user would get by editing those numbers
in the MJCF; the gain factors scale the sliding-mode controllers' Table 2/3 gains; the
disturbance replaces the scenario's. One function computes each variant's model fields, for a
single run (:func:`apply_plant_factors`) and for a batch (twin.sim.batch), so both simulate the
same plant bit for bit.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import mujoco
import numpy as np

from twin.errors import ParameterError
from twin.plant.feed_drive import AXES, LUGRE_LEVELS, passive_elements

PLANT_FACTORS = {
    "inertia": "Je as a whole: the mass and inertia of every body and the armature of every joint, so that "
               "each axis's lumped inertia Je scales by exactly the factor (Fig. 16's Je change)",
    "carriage_mass": "mass and inertia of each carriage, the body of slide joint x1/x2 (what rides on it keeps "
                     "its own); Je grows by less than the factor, as the rotors dominate it",
    "rotor_inertia": "rotational inertia of each rotor, the body of hinge joint rotor1/rotor2 (motor rotor, "
                     "coupling and screw), and its joint's armature; its mass, which rides on the axis below, "
                     "stays",
    "friction": "Coulomb friction: the frictionloss of every joint (slides and rotors) and the Coulomb and "
                "static levels of every LuGre element (the machine model's guideways)",
    "damping": "viscous damping: the damping of every joint (slides and rotors), so Be scales by the factor",
    "stiffness": "axial stiffness of every compliant screw: the stiffness of tendons screw1/screw2 (machine model)",
}
"""Plant factor name -> what it scales (a factor multiplies the MJCF's values)."""

RENAMED = {"mass": "carriage_mass (the carriages only, as 'mass' did) or inertia (Je as a whole)"}
"""Former variation names -> what replaces them (refused by name, never silently read another way)."""

DISTURBANCE = "disturbance_N"
"""The variant value that sets the external disturbance d of both axes [N] (eq. 3 sign)."""

GAIN_PREFIX = "gain."
"""``gain.<name>`` scales one Table 2/3 gain of both axes (``gain.k``, ``gain.lambda``, ...)."""

CONSTANT_PREFIX = "const."
"""``const.<name>`` scales one of the sliding-mode controllers' open constants (``[smc]`` of params.toml:
``const.eps``, ``const.xi``, ...), the same for every axis and both presets."""


def _joint_bodies(model: mujoco.MjModel, joints: list[str]) -> list[int]:
    return [int(model.jnt_bodyid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)]) for j in joints]


def plant_fields(model: mujoco.MjModel, factors: Mapping[str, float]) -> dict[str, np.ndarray]:
    """The model fields the plant factors change, with their new values (copies).

    Args:
        model: the model as compiled from its MJCF (the factors scale its values).
        factors: plant factor name -> scale factor (names of :data:`PLANT_FACTORS`).
    """
    fields: dict[str, np.ndarray] = {}
    mass, inertia, armature = model.body_mass.copy(), model.body_inertia.copy(), model.dof_armature.copy()
    if "inertia" in factors:
        mass *= factors["inertia"]
        inertia *= factors["inertia"]
        armature *= factors["inertia"]
    if "carriage_mass" in factors:
        carriages = _joint_bodies(model, list(AXES))
        mass[carriages] *= factors["carriage_mass"]
        inertia[carriages] *= factors["carriage_mass"]
    if "rotor_inertia" in factors:
        rotors = [f"rotor{i + 1}" for i in range(len(AXES))]
        inertia[_joint_bodies(model, rotors)] *= factors["rotor_inertia"]
        for rotor in rotors:
            armature[model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, rotor)]] *= \
                factors["rotor_inertia"]
    if factors.keys() & {"inertia", "carriage_mass", "rotor_inertia"}:
        fields["body_mass"], fields["body_inertia"], fields["dof_armature"] = mass, inertia, armature
    if "friction" in factors:
        fields["dof_frictionloss"] = model.dof_frictionloss * factors["friction"]
        lugre = [model.actuator(e.name).id for e in passive_elements(model) if e.lugre]
        if lugre:
            bias = model.actuator_biasprm.copy()
            bias[lugre, LUGRE_LEVELS.start:LUGRE_LEVELS.start + 2] *= factors["friction"]   # Coulomb, static
            fields["actuator_biasprm"] = bias
    if "damping" in factors:
        fields["dof_damping"] = model.dof_damping * factors["damping"]
    if "stiffness" in factors:
        screws = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, f"screw{i + 1}") for i in range(len(AXES))]
        if not all(model.tendon_stiffness[screws] > 0.0):
            raise ParameterError("the stiffness factor scales compliant screws (a tendon stiffness, as in the "
                                 "machine model); this model's screws are rigid")
        stiffness = model.tendon_stiffness.copy()
        stiffness[screws] *= factors["stiffness"]
        fields["tendon_stiffness"] = stiffness
    return fields


def apply_plant_factors(model: mujoco.MjModel, factors: Mapping[str, float]) -> None:
    """Scale ``model``'s fields in place; the plant's :meth:`FeedDrive.model_changed` then recomputes the
    derived constants (``mj_setConst``, as the compiler would) and refuses a plant MuJoCo warns about."""
    for name, values in plant_fields(model, factors).items():
        getattr(model, name)[:] = values


def variation_names(gain_names: tuple[str, ...], constant_names: tuple[str, ...]) -> list[str]:
    """Every name a variation may have."""
    return [*PLANT_FACTORS, DISTURBANCE, *(GAIN_PREFIX + g for g in gain_names),
            *(CONSTANT_PREFIX + c for c in constant_names)]


def check_values(values: Mapping[str, float], gain_names: tuple[str, ...],
                 constant_names: tuple[str, ...] = ()) -> None:
    """Raise ParameterError for an unknown name or a factor that is not a positive finite number."""
    choices = variation_names(gain_names, constant_names)
    for name, value in values.items():
        if name in RENAMED:
            raise ParameterError(f"the variation '{name}' is now {RENAMED[name]}")
        if name not in choices:
            raise ParameterError(f"unknown variation '{name}' (choose from {', '.join(choices)})")
        if not np.isfinite(value) or (name != DISTURBANCE and value <= 0.0):
            what = "a finite force in N" if name == DISTURBANCE else "a positive finite factor"
            raise ParameterError(f"variation {name} must be {what}, got {value!r}")


def scale_gains(gains, factors: Mapping[str, float]):
    """A Table 2/3 gain row (control.smc.SMCGains) with the ``gain.`` factors applied.

    Factors may be floats (one run) or arrays (a batch, one element per variant).
    """
    by_key = {f.metadata.get("key", f.name): f.name for f in dataclasses.fields(gains)}
    changes = {by_key[name[len(GAIN_PREFIX):]]: getattr(gains, by_key[name[len(GAIN_PREFIX):]]) * value
               for name, value in factors.items() if name.startswith(GAIN_PREFIX)}
    return dataclasses.replace(gains, **changes)


def scale_constants(constants, factors: Mapping[str, float]):
    """The open constants (control.smc.SMCConstants) with the ``const.`` factors applied (floats or arrays)."""
    changes = {name[len(CONSTANT_PREFIX):]: getattr(constants, name[len(CONSTANT_PREFIX):]) * value
               for name, value in factors.items() if name.startswith(CONSTANT_PREFIX)}
    return dataclasses.replace(constants, **changes)


def gain_names(gains_type) -> tuple[str, ...]:
    """The names users give the fields of a Table 2/3 row or of the open constants (their params.toml keys)."""
    return tuple(f.metadata.get("key", f.name) for f in dataclasses.fields(gains_type))
