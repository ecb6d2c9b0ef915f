"""MJCF text for the UR5e, its gripper, the segmented cable and the ground fixture.

The cable is a serial chain of ``n_segments`` capsules joined by two bending hinges each (about
the segment's y and z axes, stiffness ``EI/l``); every ``twist_stride``-th node also carries a
twist hinge about x that takes the torsional compliance of its neighbours (stride 1: ``GJ/l`` at
every node). A single
50-segment chain closed at both ends makes MuJoCo factorise a dense ~150x150 mass matrix every
step, so the chain is cut into ``n_subchains`` kinematic trees: the first hangs from the gripper
clamp, the others float (free joint) and each junction is a weld between the last link of one
tree (a "ghost" copy of the next segment carrying half its mass) and the first segment of the
next tree (the other half). Physics are unchanged up to the welds' tiny compliance, and the cost
per step drops several-fold (see ``benchmarks/bench_sim.py``).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from cablefx.config.cable import CableSpec
from cablefx.config.errors import ConfigError
from cablefx.config.robot import RobotSpec
from cablefx.robot.kinematics import flange_to_clamp
from cablefx.sim.config import SimSettings

# Data-generation joint servo: PD on the reference, gravity compensation of robot and gripper.
SERVO_KP = (3000.0, 3000.0, 2000.0, 500.0, 500.0, 200.0)  # N·m/rad
# Welds that close the cable must be nearly hard: the free sub-chain roots have tiny inertia, so
# MuJoCo's default impedance (0.9-0.95) would let the junctions kink by tens of degrees.
WELD_SOLIMP = "0.99 0.9999 0.001"
SERVO_KV = (120.0, 120.0, 80.0, 20.0, 20.0, 8.0)  # N·m·s/rad


def _v(x: np.ndarray | tuple | list) -> str:
    return " ".join(f"{float(v):.10g}" for v in np.ravel(x))


def _quat(r: np.ndarray) -> str:
    x, y, z, w = Rotation.from_matrix(r).as_quat()
    return _v([w, x, y, z])


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def segment_bounds(n_segments: int, n_subchains: int) -> list[tuple[int, int]]:
    """Half-open segment ranges [a, b) of each sub-chain."""
    k = max(1, min(n_subchains, n_segments // 2))
    edges = np.linspace(0, n_segments, k + 1).round().astype(int)
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def twist_joint_stiffness(cable: CableSpec, stride: int) -> dict[int, float]:
    """Torsional stiffness (N·m/rad) of each node that carries a twist hinge.

    Nodes 0, ``stride``, 2·``stride``, ... and the last carry one. Each node stands for the
    cable stretch around it (a segment; half a segment at a clamp) and hands its torsional
    compliance to the nearest twist node, so the compliances add up to L/GJ for any stride. For an
    isotropic cable the twisting moment is uniform along its length (Kirchhoff: dM3/ds = 0), so
    lumping the twist changes the static wrench only at second order in the joint angles
    (≤ 0.3 % measured) and otherwise the (artificial, armature-dominated) twist dynamics; see
    docs/cable_model.md.
    """
    n, length = cable.n_segments, cable.segment_length
    nodes = sorted(set(range(0, n + 1, stride)) | {n})
    compliance = dict.fromkeys(nodes, 0.0)
    for i in range(n + 1):
        stretch = length / 2 if i in (0, n) else length
        nearest = min(nodes, key=lambda j: (abs(j - i), j))
        compliance[nearest] += stretch / cable.twist_stiffness
    return {j: 1.0 / c for j, c in compliance.items()}


def bend_order(settings: SimSettings, node: int) -> str:
    """Bending hinges of ``node`` in kinematic order: "yz" (by, then bz) or "zy".

    Stacked hinges Ry(a) Rz(b) realise the rotation vector (a·b/2, a, b) + O(3): a twist a·b/2
    that no spring sees. With "alternating" its sign flips from node to node and the spurious
    twists cancel in pairs, which keeps a 3-D cable second-order accurate (docs/cable_model.md).
    """
    if settings.hinge_order == "alternating" and node % 2 == 1:
        return "zy"
    return "yz"


def _cable_joints(
    tag: str,
    cable: CableSpec,
    armature: float,
    twist: float | None,
    boundary: bool = False,
    order: str = "yz",
) -> str:
    # A joint stands for the curvature over the segment-long stretch centred on its node; at a
    # clamp that stretch is only half a segment (the other half is inside the clamp), so the
    # boundary joints are twice as stiff. This makes the discretisation converge at second order.
    # ``twist`` is the node's torsional stiffness, or None where the twist is lumped elsewhere.
    kb = (2.0 if boundary else 1.0) * cable.joint_bend_stiffness()
    db = cable.damping * kb
    out = ""
    if twist is not None:
        out += (
            f'<joint name="tx{tag}" axis="1 0 0" stiffness="{twist:.8g}" '
            f'damping="{cable.damping * twist:.8g}" armature="{armature:.8g}"/>'
        )
    bend = {
        a: f'<joint name="b{a}{tag}" axis="{"0 1 0" if a == "y" else "0 0 1"}" '
        f'stiffness="{kb:.8g}" damping="{db:.8g}" armature="{armature:.8g}"/>'
        for a in "yz"
    }
    out += bend[order[0]] + bend[order[1]]
    ka = cable.joint_axial_stiffness()
    if ka is not None:
        out += (
            f'<joint name="ax{tag}" type="slide" axis="1 0 0" stiffness="{ka:.8g}" '
            f'damping="{cable.damping * ka:.8g}" armature="{armature:.8g}"/>'
        )
    return out


def _segment_geom(cable: CableSpec, mass: float) -> str:
    length = cable.segment_length
    return (
        f'<geom type="capsule" fromto="0 0 0 {length:.10g} 0 0" size="{cable.radius:.8g}" '
        f'mass="{mass:.10g}" rgba="0.15 0.15 0.15 1"/>'
    )


def cable_xml(
    cable: CableSpec,
    settings: SimSettings,
    root_pos: str,
    root_quat: str,
    node_extras: dict[int, str] | None = None,
) -> tuple[str, str, str]:
    """MJCF pieces of the cable.

    ``node_extras`` maps an interior node index to MJCF placed in the body ``seg{i}`` whose
    origin is that node (the marker cubes).

    Returns
    -------
    attached : str
        The first sub-chain, to be placed inside the gripper clamp body.
    floating : str
        The other sub-chains, to be placed in the worldbody.
    equality : str
        The junction welds and the weld of the end stub to the fixture.
    """
    n, length, m = cable.n_segments, cable.segment_length, cable.segment_mass
    arm = settings.cable_armature
    bounds = segment_bounds(n, settings.n_subchains)
    twist = twist_joint_stiffness(cable, settings.twist_stride)
    trees, welds = [], []
    extras = node_extras or {}
    for c, (a, b) in enumerate(bounds):
        opening, closing = "", ""
        for i in range(a, b):
            if i == a and c > 0:
                opening += (
                    f'<body name="seg{i}" pos="{i * length:.10g} 0 0">'
                    f'<joint name="root{i}" type="free" armature="{arm:.8g}"/>'
                    + _segment_geom(cable, m / 2)
                )
            else:
                pos = root_pos if i == 0 else f"{length:.10g} 0 0"
                quat = f' quat="{root_quat}"' if i == 0 else ""
                opening += (
                    f'<body name="seg{i}" pos="{pos}"{quat}>'
                    + _cable_joints(
                        str(i), cable, arm, twist.get(i), i == 0, bend_order(settings, i)
                    )
                    + _segment_geom(cable, m)
                )
                if i == 0:
                    opening += '<site name="cable_clamp" size="0.004"/>'
            opening += extras.get(i, "")
            closing += "</body>"
        if c < len(bounds) - 1:
            opening += (
                f'<body name="ghost{b}" pos="{length:.10g} 0 0">'
                + _cable_joints(f"g{b}", cable, arm, twist.get(b), False, bend_order(settings, b))
                + _segment_geom(cable, m / 2)
                + "</body>"
            )
            welds.append(
                f'<weld name="junction{b}" body1="ghost{b}" body2="seg{b}" '
                f'relpose="0 0 0 1 0 0 0" solref="0.002 1" solimp="{WELD_SOLIMP}"/>'
            )
        else:
            # The stub is the cable's end inside the fixture clamp: the last joint bends against it.
            opening += (
                f'<body name="stub" pos="{length:.10g} 0 0">'
                + _cable_joints("end", cable, arm, twist.get(n), True, bend_order(settings, n))
                + '<inertial pos="0 0 0" mass="1e-3" diaginertia="1e-7 1e-7 1e-7"/>'
                + '<site name="fixture_clamp" size="0.004"/></body>'
            )
        trees.append(opening + closing)
    # Stub frame = fixture clamp frame turned half a turn about its y axis (x points into the
    # fixture), so a planar U between two equally oriented clamps is untwisted.
    welds.append(
        '<weld name="fixture_weld" body1="stub" body2="fixture" relpose="0 0 0 0 0 1 0" '
        f'solref="0.002 1" solimp="{WELD_SOLIMP}"/>'
    )
    return trees[0], "".join(trees[1:]), "".join(welds)


def _offset(robot: RobotSpec, i: int) -> tuple[np.ndarray, np.ndarray]:
    """Static part Tz(d_i) Tx(a_i) Rx(alpha_i) of DH row i: (translation, rotation)."""
    return np.array([robot.a[i], 0.0, robot.d[i]]), _rx(robot.alpha[i])


def robot_xml(robot: RobotSpec, cable_tree: str, gravcomp: bool = True) -> str:
    """Nested bodies of the arm from its DH table; body ``link{i+1}`` turns with joint i+1.

    The gripper (with the cable clamp and ``cable_tree`` inside it) sits on the flange. With
    ``gravcomp`` all robot bodies carry gravity compensation routed through the actuators, as a
    UR controller does for the arm and the configured tool, but not for the cable; without it
    (torque actuation) the controller under test has to compensate gravity itself.
    """
    g = robot.gripper
    gc = ' gravcomp="1"' if gravcomp else ""
    agc = ' actuatorgravcomp="true"' if gravcomp else ""
    clamp = flange_to_clamp(robot)
    off, rot = _offset(robot, 5)
    inner = (
        f'<body name="gripper" pos="{_v(off)}" quat="{_quat(rot)}"{gc}>'
        f'<inertial pos="{_v(g.com)}" mass="{g.mass:.6g}" '
        f'diaginertia="{_v(np.diag(g.inertia()))}"/>'
        f'<geom type="box" pos="{_v(g.com)}" size="{_v(g.size)}" rgba="0.3 0.3 0.35 1"/>'
        '<site name="wrist_ft" size="0.005"/>'
        f'<body name="clamp" pos="{_v(clamp[:3, 3])}" quat="{_quat(clamp[:3, :3])}">'
        f"{cable_tree}</body></body>"
    )
    for i in reversed(range(6)):
        off, rot = _offset(robot, i)
        com = off + rot @ robot.com[i]
        inertia = rot @ robot.inertia[i] @ rot.T
        full = _v(
            [
                inertia[0, 0],
                inertia[1, 1],
                inertia[2, 2],
                inertia[0, 1],
                inertia[0, 2],
                inertia[1, 2],
            ]
        )
        if i == 0:
            place = ""
        else:
            p_off, p_rot = _offset(robot, i - 1)
            place = f' pos="{_v(p_off)}" quat="{_quat(p_rot)}"'
        limit = robot.torque_limit[i]
        inner = (
            f'<body name="link{i + 1}"{place}{gc}>'
            f'<joint name="j{i + 1}" axis="0 0 1" armature="{robot.armature[i]:.6g}" '
            f'damping="{robot.joint_damping[i]:.6g}" actuatorfrcrange="{-limit:g} {limit:g}" '
            f'actuatorfrclimited="true"{agc}/>'
            f'<inertial pos="{_v(com)}" mass="{robot.mass[i]:.6g}" fullinertia="{full}"/>'
            f'<geom type="capsule" fromto="0 0 0 {_v(off)}" size="0.04" rgba="0.6 0.7 0.8 1"/>'
            f"{inner}</body>"
        )
    return inner


ACTUATIONS = ("servo", "torque")


def _actuators(robot: RobotSpec, actuation: str = "servo") -> str:
    if actuation == "torque":
        # Joint-torque motors for the controller benchmark: ctrl = tau (N·m), clipped at the
        # UR5e torque limits like the real drives.
        return "".join(
            f'<motor name="tau{i + 1}" joint="j{i + 1}" ctrllimited="true" '
            f'ctrlrange="{-lim:g} {lim:g}"/>'
            for i, lim in enumerate(robot.torque_limit)
        )
    out = []
    for i in range(6):
        out.append(f'<position name="pos{i + 1}" joint="j{i + 1}" kp="{SERVO_KP[i]:g}"/>')
    for i in range(6):
        out.append(f'<velocity name="vel{i + 1}" joint="j{i + 1}" kv="{SERVO_KV[i]:g}"/>')
    return "".join(out)


def _sensors(with_cable: bool = True) -> str:
    out = (
        '<force name="cable_force" site="cable_clamp"/>'
        '<torque name="cable_torque" site="cable_clamp"/>'
    )
    if with_cable:
        out += (
            '<force name="fixture_force" site="fixture_clamp"/>'
            '<torque name="fixture_torque" site="fixture_clamp"/>'
        )
    return out


def scene_xml(
    cable: CableSpec,
    settings: SimSettings,
    robot: RobotSpec | None = None,
    actuation: str = "servo",
    with_cable: bool = True,
    markers=None,
    camera=None,
) -> str:
    """The whole scene as MJCF text.

    With ``robot=None`` the gripper clamp is a mocap body (the static solver's cable-only scene);
    otherwise the cable hangs from the UR5e's gripper. The fixture is always a mocap body, so an
    episode can move it without recompiling the model. ``actuation`` is "servo" (position and
    velocity servos with MuJoCo gravity compensation: data generation) or "torque" (joint-torque
    motors, no gravity compensation: controller tests). ``with_cable=False`` leaves only the
    robot and gripper (the clamp keeps its site, so the cable sensors read zero).

    ``markers`` (:class:`cablefx.perception.MarkerCubes`) adds the marker cubes, whose textures
    are the assets of :func:`cablefx.sim.camera.marker_assets`; ``camera``
    (:class:`cablefx.perception.CameraSpec`) adds the fixed camera "camera". Both default to
    None, which leaves the text unchanged.
    """
    assets, visual, cam = "", "", ""
    node_extras = None
    if markers is not None or camera is not None:
        # Lazy: OpenCV (the markers' textures) is an optional extra.
        from cablefx.sim import camera as mjcam

        if markers is not None:
            if not with_cable:
                raise ConfigError("marker cubes need the cable")
            bad = [i for i in markers.nodes if not 0 < i < cable.n_segments]
            if bad:
                raise ConfigError(f"marker nodes must be interior (1..{cable.n_segments - 1})")
            assets = f"<asset>{mjcam.marker_assets(markers)[0]}</asset>"
            node_extras = {i: mjcam.cube_geoms(markers, j) for j, i in enumerate(markers.nodes)}
        if camera is not None:
            visual, cam = mjcam.visual_xml(camera), mjcam.camera_xml(camera)
    if actuation not in ACTUATIONS:
        raise ConfigError(f"unknown actuation {actuation!r}; valid: {list(ACTUATIONS)}")
    if with_cable:
        attached, floating, equality = cable_xml(cable, settings, "0 0 0", "1 0 0 0", node_extras)
    else:
        if robot is None:
            raise ConfigError("a scene without cable needs a robot")
        attached, floating, equality = '<site name="cable_clamp" size="0.004"/>', "", ""
    if robot is None:
        holder = f'<body name="clamp" mocap="true">{attached}</body>'
        extra_sensors, actuators = "", ""
    else:
        holder = (
            '<body name="base"><geom type="cylinder" size="0.075 0.045" pos="0 0 0.045"/>'
            f"{robot_xml(robot, attached, gravcomp=actuation == 'servo')}</body>"
        )
        extra_sensors = (
            '<force name="wrist_force" site="wrist_ft"/>'
            '<torque name="wrist_torque" site="wrist_ft"/>'
        )
        actuators = f"<actuator>{_actuators(robot, actuation)}</actuator>"
    # Island discovery is off: the welds join cable and robot into one island anyway, so it only
    # costs time (3 % per step, results bit-identical; docs/cable_model.md).
    return f"""<mujoco model="cablefx">
<compiler angle="radian" autolimits="true"/>
<option timestep="{settings.timestep:.8g}" integrator="{settings.integrator}"
        solver="{settings.solver}" iterations="{settings.solver_iterations}" gravity="0 0 -9.81">
<flag island="disable"/></option>
<default><geom contype="0" conaffinity="0" group="1"/><joint type="hinge"/></default>
{assets}{visual}<worldbody>{cam}
<light pos="0 0 3" dir="0 0 -1"/>
<geom name="floor" type="plane" pos="0 0 -0.35" size="2 2 0.1" rgba="0.9 0.9 0.9 1"/>
{holder}
{floating}
<body name="fixture" mocap="true">
<geom type="box" size="0.03 0.03 0.03" pos="-0.03 0 0" rgba="0.2 0.6 0.3 1"/>
<site name="fixture_frame" size="0.005"/></body>
</worldbody>
<equality>{equality}</equality>
{actuators}
<sensor>{_sensors(with_cable)}{extra_sensors}</sensor>
</mujoco>"""
