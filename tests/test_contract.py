"""Any MJCF that meets the contract loads; one that breaks it is refused with one line naming why."""

from __future__ import annotations

import pytest
from helpers import model_variant

from twin.errors import ModelError
from twin.plant.feed_drive import FeedDrive


def _rename_joint(old, new):
    def edit(root):
        for el in root.iter():
            for attr in ("name", "joint", "joint1", "joint2"):
                if el.get(attr) == old and (attr != "name" or el.tag == "joint"):
                    el.set(attr, new)
    return edit


def _set(tag, name, **attrs):
    def edit(root):
        for el in root.iter(tag):
            if el.get("name") == name:
                for k, v in attrs.items():
                    el.set(k, v)
    return edit


def _remove(tag, name=None):
    """Remove the elements ``tag`` named ``name`` (all of them if name is None)."""
    def edit(root):
        for parent in root.iter():
            for el in list(parent):
                if el.tag == tag and name in (None, el.get("name")):
                    parent.remove(el)
    return edit


def _set_tendon_coef(tendon, joint, coef):
    def edit(root):
        for fixed in root.iter("fixed"):
            if fixed.get("name") == tendon:
                for j in fixed:
                    if j.get("joint") == joint:
                        j.set("coef", coef)
    return edit


@pytest.mark.parametrize(("edit", "message"), [
    (_rename_joint("x1", "x_axis"), "slide joint 'x1' is missing"),
    (_rename_joint("rotor2", "spindle"), "hinge joint 'rotor2' is missing"),
    (_set("joint", "x2", type="hinge"), "joint 'x2' must be a slide joint, it is a hinge joint"),
    (_remove("equality"), r"needs a tendon equality 'screw1' \(a rigid screw\) or a positive stiffness"),
    (_set_tendon_coef("screw1", "rotor1", "0"), "tendon 'screw1' gives a lead of 0 m"),
    (_set_tendon_coef("screw2", "rotor2", "0.0015915494309189536"), "tendon 'screw2' gives a lead"),
    (_remove("motor", "motor2"), "actuator 'motor2' is missing"),
    (_set("motor", "motor1", joint="x1"), "actuator 'motor1' must be a <motor> on joint 'rotor1'"),
    (_set("motor", "motor1", ctrlrange="0 10"), "actuator 'motor1' needs a ctrlrange around 0"),
    (_set("motor", "motor1", ctrllimited="false"), "actuator 'motor1' needs a ctrlrange"),
])
def test_contract_violations_are_named(tmp_path, edit, message):
    path = model_variant(tmp_path, edit)
    with pytest.raises(ModelError, match=message) as info:
        FeedDrive(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_unloadable_files(tmp_path):
    with pytest.raises(ModelError, match="model file not found"):
        FeedDrive(tmp_path / "absent.xml")
    broken = tmp_path / "broken.xml"
    broken.write_text("<mujoco><worldbody><body></mujoco>")
    with pytest.raises(ModelError, match="cannot load MJCF") as info:
        FeedDrive(broken)
    assert "\n" not in str(info.value)


def test_an_edited_mass_changes_the_derived_parameters(tmp_path):
    """Adding 5 kg to carriage 2 adds 5 kg to both Je (axis 1 carries axis 2): no code changes."""
    def heavier(root):
        for body in root.iter("body"):
            if body.get("name") == "carriage2":
                body.find("inertial").set("mass", "17.0")
    edited = {p.name: p for p in FeedDrive(model_variant(tmp_path, heavier)).params}
    shipped = {p.name: p for p in FeedDrive().params}
    assert edited["x1"].Je == pytest.approx(shipped["x1"].Je + 5.0, rel=1e-12)
    assert edited["x2"].Je == pytest.approx(shipped["x2"].Je + 5.0, rel=1e-12)
    assert edited["x1"].Be == shipped["x1"].Be


def test_edited_friction_and_damping(tmp_path):
    def edit(root):
        _set("joint", "x1", frictionloss="30.0")(root)
        _set("joint", "rotor2", damping="0.002")(root)
    p = {q.name: q for q in FeedDrive(model_variant(tmp_path, edit)).params}
    assert p["x1"].L == pytest.approx(45.5 + 10.0, rel=1e-12)
    assert p["x2"].Be == pytest.approx(40.0 + 0.002 * (2 * 3.141592653589793 / 0.01) ** 2, rel=1e-12)
