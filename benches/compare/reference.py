#!/usr/bin/env python3
"""Writes independent reference values from Pinocchio for our tests.

    benches/compare/.venv/bin/python benches/compare/reference.py [OUT_JSON]

(default OUT_JSON: tests/data/reference/pinocchio.json; the venv is the one run.sh makes, with
the PyPI package `pin`). Builds the triple pendulum, the 6-link revolute-z chain and the sagittal
biped exactly as `planar_multibody::models` does (every joint axis along z, the mechanism in the
x-y plane, gravity (0, -9.81, 0)) and stores, at a few fixed states, Pinocchio's

    H (crba, symmetrised), C (nonLinearEffects), tau = rnea(q, qd, qdd),
    qdd = aba(q, qd, tau_in), com = centerOfMass(q) (x, y),
    d tau / d q, d tau / d qd (computeRNEADerivatives at q, qd, qdd) and
    d qdd / d q, d qdd / d qd, d qdd / d tau (computeABADerivatives at q, qd, tau_in)

together with the states themselves. tests/pinocchio_reference.rs loads the JSON and checks our
values against them; the JSON is committed, so the test suite needs Rust alone.
"""

import json
import os
import sys

import numpy as np
import pinocchio as pin


def planar_inertia(m, cx, cy, i_com):
    # only Izz acts in planar motion about z; Ixx = Iyy = Izz keeps the inertia valid
    return pin.Inertia(m, np.array([cx, cy, 0.0]), np.eye(3) * i_com)


def at(x, y):
    return pin.SE3(np.eye(3), np.array([x, y, 0.0]))


def new_model():
    model = pin.Model()
    model.gravity = pin.Motion(np.array([0.0, -9.81, 0.0]), np.zeros(3))
    return model


def revolute_chain(n):
    """models::revolute_chain(n): links of 0.3 m along x, 1 kg, COM mid-link, 0.01 about it."""
    model = new_model()
    parent = 0
    for k in range(n):
        parent = model.addJoint(parent, pin.JointModelRZ(), at(0.0 if k == 0 else 0.3, 0.0), f"j{k + 1}")
        model.appendBodyToJoint(parent, planar_inertia(1.0, 0.15, 0.0, 0.01), pin.SE3.Identity())
    return model


def triple_pendulum():
    """models::triple_pendulum(): upright, links 0.2, 0.25, 0.35 m along +y, point masses
    0.7, 0.5, 0.3 kg at the far end of each link."""
    model = new_model()
    parent, prev = 0, 0.0
    for k, (length, mass) in enumerate(zip([0.2, 0.25, 0.35], [0.7, 0.5, 0.3])):
        parent = model.addJoint(parent, pin.JointModelRZ(), at(0.0, prev), f"q{k + 1}")
        model.appendBodyToJoint(
            parent, pin.Inertia(mass, np.array([0.0, length, 0.0]), np.zeros((3, 3))), pin.SE3.Identity()
        )
        prev = length
    return model


def sagittal_biped():
    """models::sagittal_biped(): torso on prismatic x, prismatic y, revolute z; per side
    hip, knee, ankle, then shoulder, elbow (our body order, so q has the same order)."""
    model = new_model()
    tx = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "torso_x")
    ty = model.addJoint(tx, pin.JointModelPY(), pin.SE3.Identity(), "torso_y")
    torso = model.addJoint(ty, pin.JointModelRZ(), pin.SE3.Identity(), "torso_theta")
    model.appendBodyToJoint(torso, planar_inertia(10.0, 0.0, 0.25, 0.3), pin.SE3.Identity())
    for side in ["left", "right"]:
        hip = model.addJoint(torso, pin.JointModelRZ(), pin.SE3.Identity(), f"{side}_hip")
        model.appendBodyToJoint(hip, planar_inertia(3.0, 0.0, -0.2, 0.04), pin.SE3.Identity())
        knee = model.addJoint(hip, pin.JointModelRZ(), at(0.0, -0.4), f"{side}_knee")
        model.appendBodyToJoint(knee, planar_inertia(2.0, 0.0, -0.2, 0.03), pin.SE3.Identity())
        ankle = model.addJoint(knee, pin.JointModelRZ(), at(0.0, -0.4), f"{side}_ankle")
        model.appendBodyToJoint(ankle, planar_inertia(0.8, 0.05, -0.03, 0.004), pin.SE3.Identity())
        shoulder = model.addJoint(torso, pin.JointModelRZ(), at(0.0, 0.5), f"{side}_shoulder")
        model.appendBodyToJoint(shoulder, planar_inertia(1.5, 0.0, -0.15, 0.01), pin.SE3.Identity())
        elbow = model.addJoint(shoulder, pin.JointModelRZ(), at(0.0, -0.3), f"{side}_elbow")
        model.appendBodyToJoint(elbow, planar_inertia(1.0, 0.0, -0.15, 0.008), pin.SE3.Identity())
    return model


def states(n, rng):
    """q = 0 at rest, then three random states (q in [-pi, pi), the rest in [-2, 2))."""
    out = [(np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n))]
    for _ in range(3):
        out.append(
            (
                rng.uniform(-np.pi, np.pi, n),
                rng.uniform(-2.0, 2.0, n),
                rng.uniform(-2.0, 2.0, n),
                rng.uniform(-2.0, 2.0, n),
            )
        )
    return out


def case(name, model, q, qd, qdd, tau_in):
    data = model.createData()
    h = pin.crba(model, data, q).copy()
    h = np.triu(h) + np.triu(h, 1).T
    c = pin.nonLinearEffects(model, data, q, qd).copy()
    tau = pin.rnea(model, data, q, qd, qdd).copy()
    aba_qdd = pin.aba(model, data, q, qd, tau_in).copy()
    com = pin.centerOfMass(model, data, q).copy()
    pin.computeRNEADerivatives(model, data, q, qd, qdd)
    drnea_dq, drnea_dqd = data.dtau_dq.copy(), data.dtau_dv.copy()
    pin.computeABADerivatives(model, data, q, qd, tau_in)
    daba_dq, daba_dqd = data.ddq_dq.copy(), data.ddq_dv.copy()
    minv = np.triu(data.Minv) + np.triu(data.Minv, 1).T
    # consistency of Pinocchio with itself: H qdd + C = tau
    assert np.allclose(h @ qdd + c, tau, atol=1e-10)
    return {
        "mechanism": name,
        "q": q.tolist(),
        "qd": qd.tolist(),
        "qdd": qdd.tolist(),
        "tau_in": tau_in.tolist(),
        "H": h.tolist(),
        "C": c.tolist(),
        "rnea_tau": tau.tolist(),
        "aba_qdd": aba_qdd.tolist(),
        "com": com[:2].tolist(),
        "drnea_dq": drnea_dq.tolist(),
        "drnea_dqd": drnea_dqd.tolist(),
        "daba_dq": daba_dq.tolist(),
        "daba_dqd": daba_dqd.tolist(),
        "daba_dtau": minv.tolist(),
    }


def main():
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(root, "tests", "data", "reference", "pinocchio.json")
    rng = np.random.default_rng(20151)
    mechanisms = [
        ("triple_pendulum", triple_pendulum()),
        ("revolute_chain_6", revolute_chain(6)),
        ("sagittal_biped", sagittal_biped()),
    ]
    cases = []
    for name, model in mechanisms:
        for q, qd, qdd, tau_in in states(model.nv, rng):
            cases.append(case(name, model, q, qd, qdd, tau_in))
    doc = {
        "generator": "benches/compare/reference.py",
        "pinocchio_version": pin.__version__,
        "description": "Pinocchio's H (symmetrised crba), C (nonLinearEffects), rnea tau, aba qdd "
        "(from tau_in), centre of mass (x, y), the RNEA's derivatives at (q, qd, qdd) and the "
        "ABA's at (q, qd, tau_in) for models::triple_pendulum, "
        "models::revolute_chain(6) and models::sagittal_biped built in Pinocchio with z axes "
        "and gravity (0, -9.81, 0).",
        "cases": cases,
    }
    os.makedirs(os.path.dirname(out), exist_ok=True)
    with open(out, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    print(f"wrote {len(cases)} cases to {out}")


if __name__ == "__main__":
    main()
