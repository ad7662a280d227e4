#!/usr/bin/env python3
"""Writes independent reference values from Pinocchio for our tests.

    python reference.py [OUT_JSON]

with a Python that has the PyPI packages `pin` (Pinocchio 4.x) and `numpy`, e.g. the venv that
run.sh makes (default OUT_JSON: tests/data/reference/pinocchio.json). Three kinds of mechanism:

1. `models`: the triple pendulum, the 6-link revolute-z chain and the sagittal biped, built as
   `planar_multibody::models` builds them, at q = 0 and three random states each.
2. `trees`: random planar trees (fixed seed) with branching, revolute joints about +z and -z
   (JointModelRZ, JointModelRevoluteUnaligned(0, 0, -1) = our `revolute_cw`), prismatic joints
   along an in-plane axis (JointModelPrismaticUnaligned(ax, ay, 0)), and planar floating bases
   (JointModelPX, PY, RZ in series with two massless bodies, as `ModelBuilder::add_floating_base`
   builds them). A joint's placement SE3(Rz(theta), (x, y, z)) is our `at_pose(x, y, theta)`:
   the joint frame in the parent body's frame. A body's inertia is our `Inertia::new(mass, com,
   i_com)` (Izz about the COM); the off-plane parts that Pinocchio gets (placement z, COM z,
   Ixx, Iyy, Ixz, Iyz) cannot act on motion about z in the x-y plane, which the reference checks
   by giving them random values. Each tree's full description is written into the JSON, so the
   Rust test rebuilds the same model with `ModelBuilder`; nothing depends on a shared RNG.
3. `urdfs`: the planar URDFs of tests/data, read by Pinocchio's own parser in the file's 3-D
   coordinates (gravity (0, 0, -9.81), as `urdf::LoadOptions` has by default). Joint variables
   keep their URDF meaning in our loader (an axis along -n becomes `revolute_cw`), so H, C, tau,
   qdd and the derivatives need no mapping beyond the joint order, which the test takes by name;
   the centre of mass is projected onto the plane's x and y axes. A joint our loader locks at 0
   is locked in Pinocchio too (buildReducedModel at the neutral configuration); a planar
   floating base (a file's `floating` root joint, or `LoadOptions::floating_base`) is written
   into the URDF text as the three joints it becomes (prismatic along the plane's x and y,
   continuous about the normal) before Pinocchio reads it. Skipped: four_bar.urdf and
   slider_crank.urdf (loop joints, which Pinocchio's tree models do not close) and
   tests/data/malformed/ (files our loader must refuse).

For every case Pinocchio's

    H (crba, symmetrised), C (nonLinearEffects), tau = rnea(q, qd, qdd),
    qdd = aba(q, qd, tau_in), com = centerOfMass(q) (x, y in the plane),
    d tau / d q, d tau / d qd (computeRNEADerivatives at q, qd, qdd) and
    d qdd / d q, d qdd / d qd, d qdd / d tau (computeABADerivatives at q, qd, tau_in)

are stored with the state. q is in tangent coordinates (the angle of a continuous joint, whose
Pinocchio configuration is (cos, sin), is pin.integrate'd from the neutral configuration), and
every vector and matrix is in Pinocchio's joint order, whose names a case lists. Before a case
is written, Pinocchio is checked against itself (H qdd + C = tau, the derivatives against
central differences of its rnea and aba). tests/pinocchio_reference.rs loads the JSON and checks
our values against it; the JSON is committed, so the test suite needs Rust alone.
"""

import json
import os
import sys
import xml.etree.ElementTree as ET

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



def rot_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def random_tree(rng, n, floating):
    """A description of n bodies in our body order (every parent before its child): entry k
    (1-based) hangs from entry `parent` (0 is the world). Entry 1 of a floating tree is a
    planar floating base on the world (3 joints); every other entry is one joint."""
    bodies = []
    for k in range(1, n + 1):
        body = {"name": f"b{k}"}
        if floating and k == 1:
            body.update(parent=0, joint="floating", placement=[0.0, 0.0, 0.0])
        else:
            # a floating tree keeps the world for its base; others may grow a forest on it
            body["parent"] = int(rng.integers(1 if floating else 0, k))
            kind = rng.choice(["revolute", "revolute_cw", "prismatic"], p=[0.4, 0.3, 0.3])
            body["joint"] = str(kind)
            if kind == "prismatic":
                a = rng.uniform(-np.pi, np.pi)
                body["axis"] = [float(np.cos(a)), float(np.sin(a))]
            body["placement"] = [
                float(rng.uniform(-0.5, 0.5)),
                float(rng.uniform(-0.5, 0.5)),
                float(rng.uniform(-np.pi, np.pi)),
            ]
        body["mass"] = float(rng.uniform(0.2, 3.0))
        body["com"] = [float(rng.uniform(-0.3, 0.3)), float(rng.uniform(-0.3, 0.3))]
        body["i_com"] = float(rng.uniform(0.001, 0.1))
        # what Pinocchio gets beyond the plane: none of it may change the planar dynamics
        izz = body["i_com"]
        body["off_plane"] = {
            "placement_z": float(rng.uniform(-0.1, 0.1)) if body["joint"] != "floating" else 0.0,
            "com_z": float(rng.uniform(-0.1, 0.1)),
            # Ixx, Iyy, Ixz, Iyz: diagonally dominant, so the 3-D tensor is positive definite
            "inertia": [
                float(izz * rng.uniform(1.0, 2.0)),
                float(izz * rng.uniform(1.0, 2.0)),
                float(izz * rng.uniform(-0.2, 0.2)),
                float(izz * rng.uniform(-0.2, 0.2)),
            ],
        }
        bodies.append(body)
    return bodies


def tree_model(bodies):
    """The Pinocchio model of a random_tree description, and its joint names in q order.

    Pinocchio's algorithms take every subtree's joints to be contiguous (crba reads a subtree
    as the columns idx_v .. idx_v + nvSubtree), so the joints are added depth first; our q
    order is the description's, and the Rust test maps the two by joint name."""
    model = new_model()
    joint_of = {0: 0}  # Pinocchio joint id carrying each entry (0: the world)
    names = []
    children = {k: [] for k in range(len(bodies) + 1)}
    for k, body in enumerate(bodies, start=1):
        children[body["parent"]].append(k)
    order, stack = [], list(reversed(children[0]))
    while stack:
        k = stack.pop()
        order.append(k)
        stack += reversed(children[k])
    for k in order:
        body = bodies[k - 1]
        off = body["off_plane"]
        ixx, iyy, ixz, iyz = off["inertia"]
        izz = body["i_com"]
        tensor = np.array([[ixx, 0.0, ixz], [0.0, iyy, iyz], [ixz, iyz, izz]])
        inertia = pin.Inertia(body["mass"], np.array([body["com"][0], body["com"][1], off["com_z"]]), tensor)
        parent = joint_of[body["parent"]]
        x, y, theta = body["placement"]
        placement = pin.SE3(rot_z(theta), np.array([x, y, off["placement_z"]]))
        name = body["name"]
        if body["joint"] == "floating":
            # ModelBuilder::add_floating_base: prismatic x, prismatic y (massless), revolute
            jx = model.addJoint(parent, pin.JointModelPX(), placement, f"{name}_x")
            jy = model.addJoint(jx, pin.JointModelPY(), pin.SE3.Identity(), f"{name}_y")
            j = model.addJoint(jy, pin.JointModelRZ(), pin.SE3.Identity(), f"{name}_theta")
            names += [f"{name}_x", f"{name}_y", f"{name}_theta"]
        else:
            joint = {
                "revolute": lambda: pin.JointModelRZ(),
                "revolute_cw": lambda: pin.JointModelRevoluteUnaligned(np.array([0.0, 0.0, -1.0])),
                "prismatic": lambda: pin.JointModelPrismaticUnaligned(
                    np.array([body["axis"][0], body["axis"][1], 0.0])
                ),
            }[body["joint"]]()
            j = model.addJoint(parent, joint, placement, name)
            names.append(name)
        model.appendBodyToJoint(j, inertia, pin.SE3.Identity())
        joint_of[k] = j
    return model, names


# the plane axes of our loader (docs/urdf.md): planar x, planar y, normal, in URDF world axes
XZ = ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0])
YZ = ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0])

# name, path, plane, joints locked at 0 (our lock_nonplanar), planar floating base:
# None, ("root", LINK) for LoadOptions::floating_base, or ("joint", NAME) for a `floating` joint
# of the file; the stored `options` are the LoadOptions the Rust test loads the file with.
# urdfdom (Pinocchio's parser) reports biped.urdf's <capsule> collision shapes as errors and
# drops them; only the geometry goes, the inertials (all the dynamics needs) are read.
URDFS = [
    ("urdf_triple_pendulum_neg_y", "tests/data/triple_pendulum_neg_y.urdf", XZ, [], None),
    ("urdf_triple_pendulum_pos_y", "tests/data/triple_pendulum_pos_y.urdf", XZ, [], None),
    ("urdf_fixed_inertials", "tests/data/fixed_inertials.urdf", XZ, [], None),
    ("urdf_gripper", "tests/data/gripper.urdf", XZ, [], None),
    ("urdf_mesh_shapes", "tests/data/mesh_shapes.urdf", XZ, [], None),
    ("urdf_biped", "tests/data/biped.urdf", XZ, ["left_hip_roll", "right_hip_roll"], ("joint", "base")),
    ("urdf_double_pendulum", "tests/data/robots/double_pendulum/double_pendulum.urdf", YZ, [], None),
    ("urdf_solo", "tests/data/robots/solo/solo.urdf", XZ, [], None),
    ("urdf_solo_floating", "tests/data/robots/solo/solo.urdf", XZ, [], ("root", "base_link")),
    ("urdf_bolt_floating", "tests/data/robots/bolt/bolt.urdf", XZ, ["FL_HAA", "FR_HAA"], ("root", "base_link")),
]
SKIPPED_URDFS = {
    "tests/data/four_bar.urdf": "a <loop_joint> closes it; Pinocchio's models are trees",
    "tests/data/slider_crank.urdf": "a <loop_joint> closes it; Pinocchio's models are trees",
    "tests/data/malformed/": "files our loader refuses by design",
}


def fmt(v):
    return " ".join(repr(float(x)) for x in v)


def planar_three(robot, name, parent, child, xyz, plane):
    """Appends to `robot` (an ElementTree) the three joints of a planar floating base named
    `name` from link `parent` to link `child`, at `xyz` (no rotation), with two massless links."""
    ex, ey, n = plane
    prismatic_limit = '<limit lower="-1e6" upper="1e6" effort="1e6" velocity="1e6"/>'
    links = [parent, f"{name}__x_link", f"{name}__y_link", child]
    for link in links[1:3]:
        robot.append(ET.fromstring(f'<link name="{link}"/>'))
    for k, (suffix, kind, axis) in enumerate(
        [("x", "prismatic", ex), ("y", "prismatic", ey), ("theta", "continuous", n)]
    ):
        origin = fmt(xyz) if k == 0 else "0 0 0"
        limit = prismatic_limit if kind == "prismatic" else ""
        robot.append(
            ET.fromstring(
                f'<joint name="{name}_{suffix}" type="{kind}"><parent link="{links[k]}"/>'
                f'<child link="{links[k + 1]}"/><origin xyz="{origin}" rpy="0 0 0"/>'
                f'<axis xyz="{fmt(axis)}"/>{limit}</joint>'
            )
        )


def urdf_model(root_dir, path, plane, locked, floating):
    """Pinocchio's model of the URDF (its own parser), with the locks and floating base of our
    loader, and its joint names in q order (one name a degree of freedom)."""
    robot = ET.parse(os.path.join(root_dir, path)).getroot()
    if floating is not None:
        how, what = floating
        if how == "joint":
            # the file's `floating` joint from a massless world: our three planar joints
            joint = next(j for j in robot.findall("joint") if j.get("name") == what)
            origin = joint.find("origin")
            assert origin is None or float(sum(abs(float(a)) for a in origin.get("rpy", "0 0 0").split())) == 0
            xyz = [float(a) for a in origin.get("xyz").split()] if origin is not None else [0, 0, 0]
            parent, child = joint.find("parent").get("link"), joint.find("child").get("link")
            robot.remove(joint)
            planar_three(robot, what, parent, child, xyz, plane)
        else:
            # LoadOptions::floating_base: the root link on x, y, theta from a new massless world
            assert all(link.get("name") != "world" for link in robot.findall("link"))
            robot.append(ET.fromstring('<link name="world"/>'))
            planar_three(robot, what, "world", what, [0.0, 0.0, 0.0], plane)
    model = pin.buildModelFromXML(ET.tostring(robot, encoding="unicode"))
    model.gravity = pin.Motion(np.array([0.0, 0.0, -9.81]), np.zeros(3))
    if locked:
        ids = [model.getJointId(name) for name in locked]
        assert all(i < model.njoints for i in ids), f"{path}: a locked joint is missing"
        model = pin.buildReducedModel(model, ids, pin.neutral(model))
    names = []
    for j in range(1, model.njoints):
        assert model.joints[j].nv == 1, f"{path}: joint {model.names[j]} has {model.joints[j].nv} dof"
        names.append(model.names[j])
    return model, names


def states(n, rng, rest=True, count=3):
    """q = 0 at rest (if `rest`), then `count` random states (q in [-pi, pi), the rest in
    [-2, 2))."""
    out = [(np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n))] if rest else []
    for _ in range(count):
        out.append(
            (
                rng.uniform(-np.pi, np.pi, n),
                rng.uniform(-2.0, 2.0, n),
                rng.uniform(-2.0, 2.0, n),
                rng.uniform(-2.0, 2.0, n),
            )
        )
    return out


def rel(a, b):
    return np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b)))


def check_derivatives(model, q, qd, qdd, tau_in, drnea_dq, drnea_dqd, daba_dq, daba_dqd):
    """Pinocchio's derivatives against central differences of its own rnea and aba."""
    data, eps, nv = model.createData(), 1e-6, model.nv
    fd = {k: np.zeros((nv, nv)) for k in ["rq", "rv", "aq", "av"]}
    for j in range(nv):
        e = np.zeros(nv)
        e[j] = eps
        qp, qm = pin.integrate(model, q, e), pin.integrate(model, q, -e)
        fd["rq"][:, j] = (pin.rnea(model, data, qp, qd, qdd) - pin.rnea(model, data, qm, qd, qdd)) / (2 * eps)
        fd["rv"][:, j] = (pin.rnea(model, data, q, qd + e, qdd) - pin.rnea(model, data, q, qd - e, qdd)) / (2 * eps)
        fd["aq"][:, j] = (pin.aba(model, data, qp, qd, tau_in) - pin.aba(model, data, qm, qd, tau_in)) / (2 * eps)
        fd["av"][:, j] = (pin.aba(model, data, q, qd + e, tau_in) - pin.aba(model, data, q, qd - e, tau_in)) / (
            2 * eps
        )
    for key, analytic in [("rq", drnea_dq), ("rv", drnea_dqd), ("aq", daba_dq), ("av", daba_dqd)]:
        assert rel(analytic, fd[key]) < 1e-6, f"Pinocchio's {key} derivative against differences: {rel(analytic, fd[key])}"


def case(name, model, q_tangent, qd, qdd, tau_in, plane_xy=None):
    """One case; q_tangent is integrated from Pinocchio's neutral configuration (equal to it for
    every joint but a continuous one). plane_xy projects the centre of mass (default: x, y)."""
    q = pin.integrate(model, pin.neutral(model), q_tangent)
    data = model.createData()
    h = pin.crba(model, data, q).copy()
    h = np.triu(h) + np.triu(h, 1).T
    c = pin.nonLinearEffects(model, data, q, qd).copy()
    tau = pin.rnea(model, data, q, qd, qdd).copy()
    aba_qdd = pin.aba(model, data, q, qd, tau_in).copy()
    com = pin.centerOfMass(model, data, q).copy()
    com = com[:2] if plane_xy is None else np.array([com @ np.array(plane_xy[0]), com @ np.array(plane_xy[1])])
    pin.computeRNEADerivatives(model, data, q, qd, qdd)
    drnea_dq, drnea_dqd = data.dtau_dq.copy(), data.dtau_dv.copy()
    pin.computeABADerivatives(model, data, q, qd, tau_in)
    daba_dq, daba_dqd = data.ddq_dq.copy(), data.ddq_dv.copy()
    minv = np.triu(data.Minv) + np.triu(data.Minv, 1).T
    # consistency of Pinocchio with itself: H qdd + C = tau, the derivatives
    assert rel(h @ qdd + c, tau) < 1e-12, f"{name}: H qdd + C - tau {rel(h @ qdd + c, tau)}"
    assert np.allclose(minv @ h, np.eye(model.nv), atol=1e-9)
    check_derivatives(model, q, qd, qdd, tau_in, drnea_dq, drnea_dqd, daba_dq, daba_dqd)
    return {
        "mechanism": name,
        "q": q_tangent.tolist(),
        "qd": qd.tolist(),
        "qdd": qdd.tolist(),
        "tau_in": tau_in.tolist(),
        "H": h.tolist(),
        "C": c.tolist(),
        "rnea_tau": tau.tolist(),
        "aba_qdd": aba_qdd.tolist(),
        "com": com.tolist(),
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

    # random trees: their own seed, so the cases above stay as they were
    rng = np.random.default_rng(20152)
    trees = {}
    for k, (n, floating) in enumerate([(3, False), (5, True), (6, False), (8, False), (10, True), (7, False)]):
        name = f"tree_{k}"
        bodies = random_tree(rng, n, floating)
        model, names = tree_model(bodies)
        trees[name] = {"bodies": bodies, "joints": names}
        for q, qd, qdd, tau_in in states(model.nv, rng, rest=False):
            cases.append(case(name, model, q, qd, qdd, tau_in))

    rng = np.random.default_rng(20153)
    urdfs = {}
    for name, path, plane, locked, floating in URDFS:
        model, names = urdf_model(root, path, plane, locked, floating)
        urdfs[name] = {
            "path": path,
            "options": {"lock_nonplanar": bool(locked), "floating_base": floating is not None and floating[0] == "root"},
            "plane_x": plane[0],
            "plane_y": plane[1],
            "joints": names,
        }
        for q, qd, qdd, tau_in in states(model.nv, rng, rest=False, count=2):
            cases.append(case(name, model, q, qd, qdd, tau_in, plane))

    doc = {
        "generator": "benches/compare/reference.py",
        "pinocchio_version": pin.__version__,
        "description": "Pinocchio's H (symmetrised crba), C (nonLinearEffects), rnea tau, aba qdd "
        "(from tau_in), centre of mass (x, y in the plane), the RNEA's derivatives at (q, qd, qdd) "
        "and the ABA's at (q, qd, tau_in), with Minv as d qdd / d tau, for models::triple_pendulum, "
        "models::revolute_chain(6) and models::sagittal_biped (z axes, gravity (0, -9.81, 0)), for "
        "the random planar trees of `trees` (built from their descriptions) and for the URDFs of "
        "`urdfs` read by Pinocchio's parser in their own 3-D coordinates (gravity (0, 0, -9.81)). "
        "Vectors and matrices are in the joint order of each model's `joints` (the models' joints "
        "are in our q order); q is in tangent coordinates (a continuous joint's angle).",
        "skipped_urdfs": SKIPPED_URDFS,
        "trees": trees,
        "urdfs": urdfs,
        "cases": cases,
    }
    os.makedirs(os.path.dirname(out), exist_ok=True)
    # compact: the header keys one per line, then one case per line
    tmp = out + ".tmp"
    with open(tmp, "w") as f:
        f.write("{\n")
        for key in ["generator", "pinocchio_version", "description", "skipped_urdfs", "trees", "urdfs"]:
            f.write(f" {json.dumps(key)}: {json.dumps(doc[key])},\n")
        f.write(' "cases": [\n')
        f.write(",\n".join("  " + json.dumps(c, separators=(",", ":")) for c in cases))
        f.write("\n ]\n}\n")
    json.load(open(tmp))  # it parses
    os.replace(tmp, out)
    print(f"wrote {len(cases)} cases ({len(trees)} trees, {len(urdfs)} URDFs) to {out}")
    for path, why in SKIPPED_URDFS.items():
        print(f"skipped {path}: {why}")


if __name__ == "__main__":
    main()
