"""The MuJoCo feed drive: load an MJCF, check the contract, read out and drive the axes.

The contract (docs/model.md) names, for each axis ``i`` in 1, 2: a slide joint ``x{i}`` [m], a
hinge joint ``rotor{i}`` [rad], a fixed tendon ``screw{i}`` = ``x{i} - p/(2*pi)*rotor{i}`` held by
a tendon equality of the same name, and a motor ``motor{i}`` on ``rotor{i}`` whose ``ctrl`` is
the armature current [A] (gear = torque constant [N m/A]) with a ``ctrlrange``.

Everything a controller or an energy model needs about the plant is derived from the compiled
model, never from the XML text, so an edited mass, damping or frictionloss takes effect
everywhere without touching code.
"""

from __future__ import annotations

import contextlib
import copy
import ctypes
import hashlib
import math
import threading
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import mujoco
import numpy as np

from twin.errors import ModelError

AXES = ("x1", "x2")
"""Axis names, in order; they are also the slide joint names."""

def _default_model() -> Path:
    """models/feed_drive_xy.xml of the source tree, or the copy a wheel installs as twin/models."""
    package = Path(__file__).resolve().parent.parent           # twin/
    source = package.parent / "models" / "feed_drive_xy.xml"
    return source if source.is_file() else package / "models" / "feed_drive_xy.xml"


DEFAULT_MODEL = _default_model()

CONTROL_PERIOD_S = 2e-4
"""The paper's sampling time [s]; the model's timestep must divide it."""

REST_VELOCITY_M_S = 1e-12
"""Below 1 pm/s an encoder velocity is read as exactly 0 [m/s]. At rest MuJoCo's NoSlip friction
solver leaves round-off of 1e-20..1e-16 m/s on a held rotor, and eq. (12)'s ``L*sign(xd)`` turns
each sign flip of it into a full +-L step (docs/model.md, "Exact stick"). Real motion is far above
the bound: one 50 us step of 1 mN net force on the lightest axis gives 6e-10 m/s; an axis at
1 pm/s covers 2e-16 m per control period."""


_WARNING_HANDLER = ctypes.CFUNCTYPE(None, ctypes.c_char_p)
_THIS_THREAD = threading.local()


def flag_warnings_here(flag: np.ndarray | None, texts: list[str] | None = None) -> None:
    """While :func:`mujoco_warnings_captured` is in force, count each MuJoCo warning raised in the calling
    thread in ``flag[0]`` and keep its text in ``texts`` (None: stop). The compiled period reads the
    flag after each period's physics, so a warning stops its simulation at that very period."""
    _THIS_THREAD.flag, _THIS_THREAD.texts = flag, texts


def _on_warning(text: bytes) -> None:
    message = " ".join(text.decode(errors="replace").split())
    flag, texts = getattr(_THIS_THREAD, "flag", None), getattr(_THIS_THREAD, "texts", None)
    if flag is not None:
        flag[0] += 1
    if texts is not None:
        texts.append(message)


@contextlib.contextmanager
def mujoco_warnings_captured():
    """Collect MuJoCo's warning messages (a list, yielded) instead of letting MuJoCo print them raw and
    append them to MUJOCO_LOG.TXT in the working directory; the previous handler is put back after.

    The handler is a C callback (ctypes takes the GIL for it), so it also serves the compiled control
    period, which steps MuJoCo without holding the GIL; each thread's warnings go where
    :func:`flag_warnings_here` says, which simulation warned is in its own counters
    (:meth:`FeedDrive.warnings`).
    """
    handler = _WARNING_HANDLER(_on_warning)
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(handler)
    try:
        yield
    finally:
        mujoco.set_mju_user_warning(previous)


@contextlib.contextmanager
def warnings_refused(source: str):
    """Work on a model outside the loop (loading it, applying a variant's factors, deriving its constants):
    a MuJoCo warning there means a model that cannot run (an inertia too small to invert, a NaN), so it is
    refused by name (ModelError), never printed raw or logged to MUJOCO_LOG.TXT."""
    texts: list[str] = []
    previous = getattr(_THIS_THREAD, "flag", None), getattr(_THIS_THREAD, "texts", None)
    with mujoco_warnings_captured():
        flag_warnings_here(None, texts)
        try:
            yield
        finally:
            flag_warnings_here(*previous)
    if texts:
        raise ModelError(f"{source}: MuJoCo warns about this model: {texts[0]}")


MAX_SUBSTEPS = 100
"""Most physics steps per control period (a 2 us timestep): beyond, a minute of simulation takes hours."""
COUPLING_TOLERANCE_M = 1e-9
"""How far a rigid screw's home may be off its coupling x = p/(2 pi)*theta [m]."""


def _check_physical(model: mujoco.MjModel, axes, source: str) -> None:
    """Refuse, by name, a model that compiles but cannot be a machine: a moving body without positive
    mass, a negative damping or friction, a home state beyond a slide's travel or off a rigid screw."""
    name = partial(mujoco.mj_id2name, model)
    for body in range(1, model.nbody):
        if model.body_mass[body] < 0.0 or (model.body_dofnum[body] > 0 and not model.body_mass[body] > 0.0):
            raise ModelError(f"{source}: body '{name(mujoco.mjtObj.mjOBJ_BODY, body)}' has mass "
                             f"{model.body_mass[body]:g} kg (a moving body needs a positive mass)")
    for dof in range(model.nv):
        joint = name(mujoco.mjtObj.mjOBJ_JOINT, int(model.dof_jntid[dof]))
        for attribute, values in (("damping", model.dof_damping), ("frictionloss", model.dof_frictionloss)):
            if not values[dof] >= 0.0:
                raise ModelError(f"{source}: joint '{joint}' has {attribute} {values[dof]:g} (it must be >= 0)")
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    qpos = model.key_qpos[key] if key >= 0 else model.qpos0
    for k, ix in enumerate(axes):
        slide = int(model.dof_jntid[ix.slide_dof])
        x = float(qpos[ix.slide_qpos])
        lo, hi = model.jnt_range[slide]
        if model.jnt_limited[slide] and not lo <= x <= hi:
            raise ModelError(f"{source}: the home position of '{name(mujoco.mjtObj.mjOBJ_JOINT, slide)}' is "
                             f"{x * 1e3:g} mm, beyond its travel [{lo * 1e3:g}, {hi * 1e3:g}] mm")
        coupling = x - ix.lead_m / (2.0 * math.pi) * float(qpos[ix.rotor_qpos])
        if ix.rigid and not abs(coupling) <= COUPLING_TOLERANCE_M:
            raise ModelError(f"{source}: the home state of axis {k + 1} is {coupling * 1e3:g} mm off its screw "
                             f"(x - p/(2 pi)*theta must be 0 for a rigid screw: set the rotor's home angle to match)")


def physics_substeps(timestep_s: float, period_s: float = CONTROL_PERIOD_S) -> int:
    """Physics steps per control period; raises ValueError unless the period is a whole number of steps."""
    n = round(period_s / timestep_s)
    if n < 1 or not math.isclose(n * timestep_s, period_s, rel_tol=1e-9, abs_tol=0.0):
        raise ValueError(f"the control period {period_s * 1e3:g} ms is not an integer multiple of the "
                         f"model timestep {timestep_s * 1e3:g} ms")
    return n


@dataclass(frozen=True)
class AxisParams:
    """Lumped parameters of one axis, eq. (3), as the compiled model realises them.

    Attributes:
        name: axis name (``x1`` or ``x2``).
        lead_m: screw lead p [m/rev].
        Je: equivalent inertia [N s^2/m] = (4 pi^2 n + m p^2)/p^2, eq. (3).
        Be: equivalent viscous damping [N s/m] = (4 pi^2 h + c p^2)/p^2, eq. (3).
        L: Coulomb friction force [N] (slide frictionloss + rotor frictionloss * 2 pi/p + the Coulomb
            level of LuGre elements on the axis's joints).
        Kmu: force constant [N/A] = 2 pi kt/p, eq. (3).
        kt: motor torque constant [N m/A] (the actuator gear).
        KE: back-EMF coefficient at the table [V s/m] = 2 pi ke/p (custom numeric
            ``motor<i>_back_emf_V_s_per_rad``).
        Z: motor impedance [ohm] (custom numeric ``motor<i>_impedance_ohm``).
        Pf: power factor (custom numeric ``motor<i>_power_factor``).
        current_limit_A: drive current limit (symmetric part of ctrlrange) [A].
        travel_m: (min, max) of the slide joint range [m], or (-inf, inf) if unlimited.
    """

    name: str
    lead_m: float
    Je: float
    Be: float
    L: float
    Kmu: float
    kt: float
    KE: float
    Z: float
    Pf: float
    current_limit_A: float
    travel_m: tuple[float, float]

    @property
    def force_limit_N(self) -> float:
        """Largest force the drive can produce, Kmu * current limit [N]."""
        return self.Kmu * self.current_limit_A


def _one_line(exc: Exception) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


def load_model(path: str | Path) -> mujoco.MjModel:
    """Compile an MJCF file; raise :class:`ModelError` with one line if it cannot be loaded."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"{path}: model file not found")
    try:
        with warnings_refused(str(path)):
            return mujoco.MjModel.from_xml_path(str(path))
    except ModelError:
        raise
    except Exception as exc:  # mujoco raises ValueError with the XML parser's message
        raise ModelError(f"{path}: cannot load MJCF: {_one_line(exc)}") from None


def _named_id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str, what: str, source: str) -> int:
    idx = mujoco.mj_name2id(model, obj, name)
    if idx < 0:
        raise ModelError(f"{source}: {what} '{name}' is missing (see the model contract in docs/model.md)")
    return idx


@dataclass(frozen=True)
class _AxisIndex:
    """Addresses of one axis in the compiled model."""

    slide_qpos: int
    slide_dof: int
    rotor_qpos: int
    rotor_dof: int
    actuator: int
    ctrl: int
    tendon: int
    rigid: bool
    lead_m: float
    back_emf_V_s_per_rad: float
    impedance_ohm: float
    power_factor: float


CURRENT_LOOP_DYNAMICS = {int(mujoco.mjtDyn.mjDYN_NONE), int(mujoco.mjtDyn.mjDYN_FILTER),
                         int(mujoco.mjtDyn.mjDYN_FILTEREXACT)}
"""Actuator dynamics a motor may have: none, or a first-order lag of the current (the current loop)."""


def _check_axis(model: mujoco.MjModel, i: int, source: str) -> _AxisIndex:
    """Check the contract for axis ``i`` (1-based) and return its addresses."""
    slide_name, rotor_name = f"x{i}", f"rotor{i}"
    screw_name, motor_name = f"screw{i}", f"motor{i}"
    slide = _named_id(model, mujoco.mjtObj.mjOBJ_JOINT, slide_name, "slide joint", source)
    rotor = _named_id(model, mujoco.mjtObj.mjOBJ_JOINT, rotor_name, "hinge joint", source)
    for jid, name, kind in ((slide, slide_name, mujoco.mjtJoint.mjJNT_SLIDE),
                            (rotor, rotor_name, mujoco.mjtJoint.mjJNT_HINGE)):
        actual = mujoco.mjtJoint(model.jnt_type[jid])
        if actual != kind:
            raise ModelError(f"{source}: joint '{name}' must be a {kind.name[6:].lower()} joint, "
                             f"it is a {actual.name[6:].lower()} joint")

    tendon = _named_id(model, mujoco.mjtObj.mjOBJ_TENDON, screw_name, "fixed tendon", source)
    adr, num = model.tendon_adr[tendon], model.tendon_num[tendon]
    types = {int(w) for w in model.wrap_type[adr:adr + num]}
    coefs = {int(j): float(c) for j, c in zip(model.wrap_objid[adr:adr + num], model.wrap_prm[adr:adr + num])}
    if types != {int(mujoco.mjtWrap.mjWRAP_JOINT)} or set(coefs) != {slide, rotor}:
        raise ModelError(f"{source}: tendon '{screw_name}' must be a fixed tendon of exactly the joints "
                         f"'{slide_name}' and '{rotor_name}'")
    c_slide, c_rotor = coefs[slide], coefs[rotor]
    lead = 2.0 * math.pi * abs(c_rotor / c_slide) if c_slide != 0.0 else math.inf
    if not (math.isfinite(lead) and lead > 0.0) or c_rotor / c_slide > 0.0:
        raise ModelError(f"{source}: tendon '{screw_name}' gives a lead of {lead:g} m; it must be "
                         f"x - p/(2*pi)*theta with 0 < p < inf (coef 1 on '{slide_name}', -p/(2*pi) on '{rotor_name}')")

    # The screw is rigid (a tendon equality holds screw{i} at 0) or axially compliant (no equality:
    # the tendon's stiffness and damping are the screw, nut and bearings between rotor and table).
    eq = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, screw_name)
    rigid = eq >= 0
    if rigid and (model.eq_type[eq] != mujoco.mjtEq.mjEQ_TENDON or model.eq_obj1id[eq] != tendon
                  or model.eq_obj2id[eq] != -1 or not model.eq_active0[eq]):
        raise ModelError(f"{source}: equality '{screw_name}' must be an active tendon equality on tendon "
                         f"'{screw_name}' alone")
    if not rigid and not model.tendon_stiffness[tendon] > 0.0:
        raise ModelError(f"{source}: the screw of axis {i} needs a tendon equality '{screw_name}' (a rigid screw) "
                         f"or a positive stiffness on tendon '{screw_name}' (an axially compliant one, N/m)")

    act = _named_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, motor_name, "actuator", source)
    # A <motor> (current applied at once), or a <general> whose first-order filter is the drive's
    # current loop (act = the current that flows, ctrl = the current commanded).
    if (model.actuator_trntype[act] != mujoco.mjtTrn.mjTRN_JOINT or model.actuator_trnid[act, 0] != rotor
            or int(model.actuator_dyntype[act]) not in CURRENT_LOOP_DYNAMICS
            or model.actuator_gaintype[act] != mujoco.mjtGain.mjGAIN_FIXED or model.actuator_gainprm[act, 0] != 1.0
            or model.actuator_biastype[act] != mujoco.mjtBias.mjBIAS_NONE or model.actuator_ctrlnum[act] != 1):
        raise ModelError(f"{source}: actuator '{motor_name}' must be a <motor> on joint '{rotor_name}' (or a "
                         f"<general> with gain 1 and a filter for the current loop)")
    if model.actuator_gear[act, 0] <= 0.0:
        raise ModelError(f"{source}: actuator '{motor_name}' needs a positive gear (the torque constant in N m/A)")
    lo, hi = model.actuator_ctrlrange[act]
    if not model.actuator_ctrllimited[act] or not (lo < 0.0 < hi):
        raise ModelError(f"{source}: actuator '{motor_name}' needs a ctrlrange around 0 (the drive current limit in A)")

    electrical = {}
    for key, what in (("back_emf_V_s_per_rad", "back-EMF constant"), ("impedance_ohm", "impedance"),
                      ("power_factor", "power factor")):
        name = f"{motor_name}_{key}"
        nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
        if nid < 0:
            raise ModelError(f"{source}: custom numeric '{name}' is missing "
                             f"(the energy model needs the motor's {what})")
        value = float(model.numeric_data[model.numeric_adr[nid]])
        if not (math.isfinite(value) and value > 0.0):
            raise ModelError(f"{source}: custom numeric '{name}' must be positive, got {value:g}")
        if key == "power_factor" and value > 1.0:     # cos(phi): more would make energy out of nothing
            raise ModelError(f"{source}: custom numeric '{name}' is a power factor, at most 1, got {value:g}")
        electrical[key] = value
    return _AxisIndex(slide_qpos=int(model.jnt_qposadr[slide]), slide_dof=int(model.jnt_dofadr[slide]),
                      rotor_qpos=int(model.jnt_qposadr[rotor]), rotor_dof=int(model.jnt_dofadr[rotor]),
                      actuator=act, ctrl=int(model.actuator_ctrladr[act]), tendon=tendon, rigid=rigid,
                      lead_m=lead, back_emf_V_s_per_rad=electrical["back_emf_V_s_per_rad"],
                      impedance_ohm=electrical["impedance_ohm"], power_factor=electrical["power_factor"])


# MuJoCo 4.0 stores a dcmotor's LuGre parameters in its compiled arrays (pinned by tests/test_machine.py):
# dynprm[5:7] = bristle stiffness sigma0, damping sigma1; biasprm[3:6] = Coulomb, static, Stribeck velocity.
LUGRE_BRISTLE = slice(5, 7)
LUGRE_LEVELS = slice(3, 6)
COGGING = slice(0, 3)
"""biasprm[0:3] of a dcmotor: cogging amplitude [N m or N], periods per revolution, phase [rad]."""


@dataclass(frozen=True)
class PassiveElement:
    """A passive ``dcmotor`` (``input="none"``) on a joint of an axis: LuGre friction and/or cogging.

    Values are in the joint's units (N, m for a slide; N m, rad for a hinge), as in the MJCF.
    """

    name: str
    axis: str
    joint: str
    lugre: tuple[float, float, float, float, float] | None
    """(sigma0 stiffness, sigma1 damping, Coulomb, static, Stribeck velocity), or None."""
    cogging: tuple[float, float, float] | None
    """(amplitude, periods per revolution, phase), or None."""


def passive_elements(model: mujoco.MjModel) -> list[PassiveElement]:
    """The passive dcmotors on the axes' joints, in actuator order."""
    joints = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{kind}{i + 1}"): (axis, f"{kind}{i + 1}")
              for i, axis in enumerate(AXES) for kind in ("x", "rotor")}
    out = []
    for a in range(model.nactuator):
        if (model.actuator_dyntype[a] != mujoco.mjtDyn.mjDYN_DCMOTOR or model.actuator_ctrlnum[a] != 0
                or model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT or model.actuator_trnid[a, 0] not in joints):
            continue
        axis, joint = joints[int(model.actuator_trnid[a, 0])]
        dyn, bias = model.actuator_dynprm[a], model.actuator_biasprm[a]
        lugre = (*dyn[LUGRE_BRISTLE], *bias[LUGRE_LEVELS]) if dyn[LUGRE_BRISTLE][0] > 0.0 else None
        cogging = tuple(bias[COGGING]) if bias[COGGING][0] != 0.0 else None
        out.append(PassiveElement(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a), axis, joint,
                                  None if lugre is None else tuple(float(v) for v in lugre),
                                  None if cogging is None else tuple(float(v) for v in cogging)))
    return out


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


class FeedDrive:
    """A compiled feed-drive model and its state, with named read-outs per axis.

    Args:
        path: MJCF file that meets the contract.

    Raises:
        ModelError: if the file cannot be loaded or breaks the contract.
    """

    def __init__(self, path: str | Path = DEFAULT_MODEL):
        self.path = Path(path)
        self.model = load_model(self.path)
        self.sha256 = _sha256(self.path)
        source = str(self.path)
        self._index = tuple(_check_axis(self.model, i + 1, source) for i in range(len(AXES)))
        try:
            self.substeps = physics_substeps(float(self.model.opt.timestep))
        except ValueError as exc:
            raise ModelError(f"{source}: {exc}") from None
        if self.substeps > MAX_SUBSTEPS:
            raise ModelError(f"{source}: timestep {self.model.opt.timestep * 1e6:g} us makes {self.substeps} physics "
                             f"steps per control period (more than {MAX_SUBSTEPS}: a run would take hours)")
        _check_physical(self.model, self._index, source)
        self._lump_rigid_friction()
        self.data = mujoco.MjData(self.model)
        with warnings_refused(source):
            self.params = self._derive_params()
        self._rotor_qpos = [ix.rotor_qpos for ix in self._index]
        self._rotor_dof = [ix.rotor_dof for ix in self._index]
        self._slide_qpos = [ix.slide_qpos for ix in self._index]
        self._slide_dof = [ix.slide_dof for ix in self._index]
        self._ctrl = [ix.ctrl for ix in self._index]
        self._meters_per_rad = [ix.lead_m / (2.0 * math.pi) for ix in self._index]
        self.reset()

    def copy(self) -> FeedDrive:
        """An independent plant with a copy of this one's compiled model and a fresh state (no file
        is read); after editing its model, call :meth:`model_changed`."""
        other = copy.copy(self)
        other.model = copy.copy(self.model)
        other.data = mujoco.MjData(other.model)
        other.reset()
        return other

    def model_changed(self) -> None:
        """Re-derive the model's constants, the lumped parameters and the state after ``model``'s fields
        were edited in place (MuJoCo 4 only sees an edited ``body_inertia`` after ``mj_setConst``)."""
        self._lump_rigid_friction()
        self.data = mujoco.MjData(self.model)
        with warnings_refused(f"{self.path} with the variant's factors"):
            mujoco.mj_setConst(self.model, self.data)
            self.params = self._derive_params()
        self.reset()

    def _lump_rigid_friction(self) -> None:
        """Put each rigid axis's Coulomb friction on its rotor joint, in the compiled model.

        Through a rigid screw the slide's and the rotor's frictionloss hold one body: their split
        is statically indeterminate, and MuJoCo's friction rows, coupled by the (slightly soft)
        screw equality, then let the rotor break away before the axis (measured with NoSlip: at
        65 N instead of L + d = 85 N on x2). One row per axis removes the ambiguity. The rotor
        carries it because the encoder reads the rotor: NoSlip then holds the measured angle
        exactly. The lumped L of eq. (3) is unchanged: the slide's frictionloss f moves to the
        rotor as f*p/(2*pi). An axially compliant axis keeps its split: there it is physics.
        """
        loss = self.model.dof_frictionloss
        for ix in self._index:
            if ix.rigid and loss[ix.slide_dof] != 0.0:
                loss[ix.rotor_dof] += loss[ix.slide_dof] * ix.lead_m / (2.0 * math.pi)
                loss[ix.slide_dof] = 0.0

    def elements(self) -> list[tuple[str, str, str]]:
        """What the model adds to eq. (3), as (axis, element, value with units) rows for ``--describe``."""
        m, rows = self.model, []
        for name, ix in zip(AXES, self._index):
            if ix.rigid:
                rows.append((name, "screw", "rigid (tendon equality); Coulomb friction lumped on the rotor"))
            else:
                rows.append((name, "screw", f"axially compliant: {m.tendon_stiffness[ix.tendon] * 1e-6:g} N/um, "
                                            f"{m.tendon_damping[ix.tendon]:g} N s/m"))
            dyn = m.actuator_dyntype[ix.actuator]
            if dyn != mujoco.mjtDyn.mjDYN_NONE:
                tau = float(m.actuator_dynprm[ix.actuator, 0])
                bandwidth_hz = 1.0 / (2.0 * math.pi * tau)
                rows.append((name, "current loop", f"first order, {tau * 1e6:.1f} us ({bandwidth_hz:.0f} Hz)"))
            if m.actuator_delay[ix.actuator] > 0.0:
                rows.append((name, "actuator delay", f"{m.actuator_delay[ix.actuator] * 1e3:g} ms"))
        for e in passive_elements(m):
            unit = ("N", "m/s", "N/m", "N s/m") if e.joint.startswith("x") else ("N m", "rad/s", "N m/rad", "N m s/rad")
            if e.lugre:
                s0, s1, fc, fs, vs = e.lugre
                rows.append((e.axis, f"LuGre '{e.name}' on {e.joint}",
                             f"Coulomb {fc:g} {unit[0]}, static {fs:g} {unit[0]}, Stribeck {vs:g} {unit[1]}, "
                             f"sigma0 {s0:g} {unit[2]}, sigma1 {s1:g} {unit[3]}"))
            if e.cogging:
                amp, periods, phase = e.cogging
                rows.append((e.axis, f"cogging '{e.name}' on {e.joint}",
                             f"{amp:g} {unit[0]}, {periods:g} per revolution, phase {phase:g} rad"))
        return rows

    def layout(self) -> dict[str, list[int]]:
        """Where each axis lives in the compiled model (per axis): the rotor's qpos and dof
        addresses, the slide's, and the motor's control index (twin.sim.kernel reads the state there)."""
        return {"rotor_qpos": list(self._rotor_qpos), "rotor_dof": list(self._rotor_dof),
                "slide_qpos": list(self._slide_qpos), "slide_dof": list(self._slide_dof), "ctrl": list(self._ctrl)}

    @property
    def current_loop_in_model(self) -> bool:
        """Whether the MJCF's motors carry the drive's current loop (a filter actuator, act = the current)."""
        return any(self.model.actuator_dyntype[ix.actuator] != mujoco.mjtDyn.mjDYN_NONE for ix in self._index)

    @property
    def timestep_s(self) -> float:
        """Physics timestep [s]."""
        return float(self.model.opt.timestep)

    def home_keyframe(self) -> int:
        """Id of the model's ``home`` keyframe, or -1 if it has none (the state is then qpos0)."""
        return mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, "home")

    def reset(self) -> None:
        """Go to the ``home`` keyframe if there is one, else to qpos0; clear applied forces."""
        key = self.home_keyframe()
        if key >= 0:
            mujoco.mj_resetDataKeyframe(self.model, self.data, key)
        else:
            mujoco.mj_resetData(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)

    def _derive_params(self) -> tuple[AxisParams, ...]:
        """Lumped Je, Be, L, Kmu of each axis from the compiled model, eq. (3).

        Along the screw constraint the generalized velocity is ``qdot = w * xdot`` with
        ``w = 1`` on the slide and ``2*pi/p`` on the rotor, so the axis sees the inertia
        ``w' M w`` (rotor inertia reflected by (2 pi/p)^2, armature included), the damping
        ``sum(damping * w^2)`` and the Coulomb force ``sum(frictionloss * |w|)``.
        """
        m, d = self.model, mujoco.MjData(self.model)
        mujoco.mj_forward(m, d)
        mass = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, mass)
        passive = passive_elements(m)
        params = []
        for name, ix in zip(AXES, self._index):
            w = np.zeros(m.nv)
            w[ix.slide_dof] = 1.0
            w[ix.rotor_dof] = 2.0 * math.pi / ix.lead_m
            lo, hi = m.actuator_ctrlrange[ix.actuator]
            slide = m.dof_jntid[ix.slide_dof]
            travel = tuple(m.jnt_range[slide]) if m.jnt_limited[slide] else (-math.inf, math.inf)
            kt = float(m.actuator_gear[ix.actuator, 0])
            lugre_N = sum(abs(m.actuator_gear[m.actuator(e.name).id, 0] * w[m.jnt_dofadr[m.joint(e.joint).id]])
                          * e.lugre[2] for e in passive if e.axis == name and e.lugre)
            params.append(AxisParams(
                name=name, lead_m=ix.lead_m,
                Je=float(w @ mass @ w),
                Be=float(np.sum(m.dof_damping * w * w)),
                L=float(np.sum(m.dof_frictionloss * np.abs(w)) + lugre_N),
                Kmu=kt * 2.0 * math.pi / ix.lead_m, kt=kt,
                KE=ix.back_emf_V_s_per_rad * 2.0 * math.pi / ix.lead_m, Z=ix.impedance_ohm, Pf=ix.power_factor,
                current_limit_A=float(min(-lo, hi)),
                travel_m=(float(travel[0]), float(travel[1]))))
        return tuple(params)

    # -- read-outs, per axis (for Python code; the compiled period reads the state in place) ---

    def encoder_positions(self) -> list[float]:
        """Rotary-encoder positions: rotor angle * p/(2*pi) [m], per axis."""
        qpos = self.data.qpos
        return [qpos[a] * k for a, k in zip(self._rotor_qpos, self._meters_per_rad)]

    def encoder_velocities(self) -> list[float]:
        """Rotor angular velocity * p/(2*pi) [m/s], per axis; exactly 0 below REST_VELOCITY_M_S."""
        qvel = self.data.qvel
        speeds = (qvel[a] * k for a, k in zip(self._rotor_dof, self._meters_per_rad))
        return [v if abs(v) >= REST_VELOCITY_M_S else 0.0 for v in speeds]

    def table_positions(self) -> list[float]:
        """True carriage (slide joint) positions [m], per axis."""
        qpos = self.data.qpos
        return [qpos[a] for a in self._slide_qpos]

    def table_velocities(self) -> list[float]:
        """True carriage velocities [m/s], per axis."""
        qvel = self.data.qvel
        return [qvel[a] for a in self._slide_dof]

    def coupling_slip(self) -> list[float]:
        """Screw coupling violation x - p/(2*pi)*theta [m], per axis (ideally 0)."""
        return [x - e for x, e in zip(self.table_positions(), self.encoder_positions())]

    # -- inputs ----------------------------------------------------------------------------

    def set_current(self, currents_A) -> None:
        """Set the armature currents [A] (the motors' ctrl), held until changed."""
        ctrl = self.data.ctrl
        for a, i in zip(self._ctrl, currents_A):
            ctrl[a] = i

    def set_disturbance(self, disturbance_N) -> None:
        """Apply the external disturbance d [N] per axis with the sign of eq. (3).

        ``u = Je*xdd + Be*xd + L*sign(xd) + d``: a positive d opposes a positive drive force,
        so it enters the slide as the generalized force ``-d``.
        """
        qfrc = self.data.qfrc_applied
        for a, d in zip(self._slide_dof, disturbance_N):
            qfrc[a] = -d

    def step(self, nstep: int) -> None:
        """Advance the physics by ``nstep`` timesteps with the inputs held (zero-order hold)."""
        mujoco.mj_step(self.model, self.data, nstep)

    def warnings(self) -> list[str]:
        """Names of the MuJoCo warnings raised since the last reset."""
        return [mujoco.mjtWarning(i).name for i, w in enumerate(self.data.warning) if w.number > 0]
