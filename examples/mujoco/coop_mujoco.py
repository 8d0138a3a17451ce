"""coop's cooperative controller driving a MuJoCo plant.

A coop scenario (arms from URDF, an object with grasps) is turned into a MuJoCo model: each arm's
bodies, joint axes and inertias come from coop's own chains (`coop.Chain`: fixed links lumped as
coop's dynamics lump them), the object's mass and inertia from the scenario's object, and each grasp
becomes an equality constraint between a site at the arm's tip and a site on the object — `connect`
(a point) for a point grasp, `weld` (a frame) for a rigid one; a contact grasp (`grasp_kind =
"contact"`) is no constraint but a frictional contact between a sphere on the tip and the object's
box (`condim` 3, elliptic cones, the arm's μ; `run_mujoco_contact`, planar objects). MuJoCo steps the plant; every control
period `coop.CooperativeController` reads MuJoCo's joint states and returns the joint torques,
applied as generalised forces, with the scenario's environment wrench on the object (−F_d(t):
coop's object equation is M0 v̇0 + C0 v0 + g0 = Σ Gᵀλ − F_d).

MuJoCo's equality constraints are soft (a spring-damper of time constant `solref[0]` and impedance
`solimp`), so the grasps hold only up to a small violation; `MujocoOptions` sets them.
"""

from __future__ import annotations

import dataclasses
import math
import time
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

import coop


@dataclasses.dataclass
class MujocoOptions:
    """How MuJoCo integrates the plant."""

    integrator: str = "RK4"  # MuJoCo's integrator: RK4, Euler, implicit, implicitfast
    substeps: int = 1  # MuJoCo steps per control period
    solref: tuple = (0.002, 1.0)  # equality constraints: time constant (s), damping ratio
    solimp: tuple = (0.99, 0.999, 0.001, 0.5, 2.0)  # impedance (MuJoCo's default is 0.9 0.95)
    # Contact grasps (`grasp_kind = "contact"`): a sphere of this radius (m) on each tip, touching
    # the object's box; the contacts' own soft-constraint parameters (MuJoCo's defaults).
    tip_radius: float = 0.005
    contact_solref: tuple = (0.02, 1.0)
    contact_solimp: tuple = (0.9, 0.95, 0.001, 0.5, 2.0)
    noslip_iterations: int = 0  # MuJoCo's noslip post-processing (0: off, its default)


def _fmt(v):
    return " ".join(f"{x:.17g}" for x in np.ravel(v))


def _quat(rot):
    """Rotation matrix -> MuJoCo quaternion (w, x, y, z)."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot, dtype=np.float64).ravel())
    return q


def _rpy(r, p, y):
    """URDF roll-pitch-yaw -> rotation matrix Rz(y) Ry(p) Rx(r)."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _inertial(parent, mass, com, inertia):
    i = np.asarray(inertia)
    # MuJoCo's fullinertia order: ixx iyy izz ixy ixz iyz.
    full = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]
    ET.SubElement(parent, "inertial", pos=_fmt(com), mass=f"{mass:.17g}", fullinertia=_fmt(full))


def _add_arm(world, arm, chain):
    """The arm's body tree at q = 0 under a body at its base pose; returns the tip site's name and
    the tip body's element."""
    name = arm["name"]
    base = ET.SubElement(
        world,
        "body",
        name=f"{name}_base",
        pos=_fmt(arm["base_position"]),
        quat=_fmt(_quat(_rpy(*arm["base_rpy"]))),
    )
    poses = chain.body_poses(np.zeros(chain.dof))  # joint frames in the arm's base frame
    inertias = chain.body_inertias()
    parent, prev = base, np.eye(4)
    for i, (jname, kind) in enumerate(zip(chain.joint_names, chain.joint_kinds)):
        local = np.linalg.solve(prev, poses[i])  # parent joint frame -> this joint frame
        body = ET.SubElement(
            parent, "body", name=f"{name}_{jname}", pos=_fmt(local[:3, 3]), quat=_fmt(_quat(local[:3, :3]))
        )
        ET.SubElement(
            body,
            "joint",
            name=f"{name}/{jname}",
            type="hinge" if kind == "revolute" else "slide",
            axis=_fmt(chain.joint_axes[i]),
        )
        b = inertias[i]
        _inertial(body, b["mass"], b["com"], b["inertia"])
        parent, prev = body, poses[i]
    tip = chain.tip_offset
    site = f"{name}_tip"
    ET.SubElement(parent, "site", name=site, pos=_fmt(tip[:3, 3]), quat=_fmt(_quat(tip[:3, :3])))
    return site, parent


def _add_object(world, obj):
    body = ET.SubElement(world, "body", name="object")
    if obj["kind"] == "planar":
        ET.SubElement(body, "joint", name="object/x", type="slide", axis="1 0 0")
        ET.SubElement(body, "joint", name="object/y", type="slide", axis="0 1 0")
        ET.SubElement(body, "joint", name="object/theta", type="hinge", axis="0 0 1")
        # Only I_zz acts in the plane; the other two keep MuJoCo's inertia positive definite.
        izz = obj["inertia"][2, 2]
        inertia = np.diag([izz, izz, izz])
    else:
        ET.SubElement(body, "freejoint", name="object/free")
        inertia = obj["inertia"]
    _inertial(body, obj["mass"], obj["com"], inertia)
    return body


def _object_qpos(obj_kind, pose):
    """coop's object pose -> MuJoCo's object qpos (planar [x, y, θ]; free [p, w x y z])."""
    if obj_kind == "planar":
        return np.asarray(pose, dtype=float)
    x, y, z, qx, qy, qz, qw = pose
    return np.array([x, y, z, qw, qx, qy, qz])


def contact_normal(obj, grasp):
    """The contact normal of a contact grasp in the object frame, pointing into the object: coop's
    default (planar: from the grasp point towards the object's origin; spatial: the grasp frame's
    z axis). An object file's own `normal` is not read here."""
    pose = obj["grasps"][grasp]
    if obj["kind"] == "planar":
        p = -np.asarray(pose[:3, 3], dtype=float)
        p[2] = 0.0
        return p / np.linalg.norm(p)
    return np.asarray(pose[:3, 2], dtype=float)


def _model_xml(scenario, sim, opts, grasp_sites=None, tip_spheres=None):
    """The MJCF text; `grasp_sites` maps arm name -> its grasp site's pose in the object frame,
    `tip_spheres` a contact grasp's arm name -> its tip sphere's centre in the tip body's frame."""
    root = ET.Element("mujoco", model=f"coop_{scenario.name}")
    dt = scenario.control_period / opts.substeps
    contacts = grasp_sites is not None and any(a["grasp_kind"] == "contact" for a in scenario.arms)
    opt = ET.SubElement(root, "option", timestep=f"{dt:.17g}", gravity=_fmt(scenario.gravity), integrator=opts.integrator)
    if contacts:
        # Frictional contacts: elliptic cones; only the explicit <pair>s below collide.
        opt.set("cone", "elliptic")
        if opts.noslip_iterations:
            opt.set("noslip_iterations", str(opts.noslip_iterations))
    else:
        ET.SubElement(opt, "flag", contact="disable")
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    world = ET.SubElement(root, "worldbody")
    tips, tip_bodies = {}, {}
    for arm in scenario.arms:
        chain = coop.Chain.from_urdf(arm["urdf"], arm["base_link"], arm["tip_link"])
        tips[arm["name"]], tip_bodies[arm["name"]] = _add_arm(world, arm, chain)
    obj = sim.object
    body = _add_object(world, obj)
    if grasp_sites is not None:
        eq = ET.SubElement(root, "equality")
        pairs = ET.SubElement(root, "contact") if contacts else None
        if contacts:
            half = 0.5 * np.asarray(obj["size"], dtype=float)
            ET.SubElement(body, "geom", name="object_geom", type="box", size=_fmt(half), contype="0", conaffinity="0",
                          mass="0")
        for arm in scenario.arms:
            pose = grasp_sites[arm["name"]]
            site = f"object_{arm['grasp']}_{arm['name']}"
            ET.SubElement(body, "site", name=site, pos=_fmt(pose[:3, 3]), quat=_fmt(_quat(pose[:3, :3])))
            if arm["grasp_kind"] == "contact":
                # A frictional point contact: a small sphere on the tip touching the object's face
                # at the grasp point, condim 3 (normal + 2 tangential), coop's μ, no constraint.
                geom = f"{arm['name']}_tip_geom"
                ET.SubElement(tip_bodies[arm["name"]], "geom", name=geom, type="sphere", size=f"{opts.tip_radius:.17g}",
                              pos=_fmt(tip_spheres[arm["name"]]), contype="0", conaffinity="0", mass="0")
                mu = arm["friction"]
                ET.SubElement(pairs, "pair", geom1=geom, geom2="object_geom", condim="3",
                              friction=f"{mu:.17g} {mu:.17g} 0 0 0", solref=_fmt(opts.contact_solref),
                              solimp=_fmt(opts.contact_solimp))
                continue
            kind = "weld" if arm["grasp_kind"] == "rigid" else "connect"
            ET.SubElement(
                eq, kind, site1=tips[arm["name"]], site2=site, solref=_fmt(opts.solref), solimp=_fmt(opts.solimp)
            )
    return ET.tostring(root, encoding="unicode")


class MujocoPlant:
    """A scenario's arms and object as a MuJoCo model, at coop's start state."""

    def __init__(self, scenario, opts=None):
        self.scenario = scenario
        self.opts = opts or MujocoOptions()
        sim = coop.Simulation(scenario)  # coop's start state (IK) and nominal object
        self.object_kind = sim.object["kind"]
        self.coop = sim  # start state, nominal object, F_d(t)
        q0, qd0 = sim.joint_positions, sim.joint_velocities
        pose0 = sim.object_pose
        # Pass 1, no grasps: MuJoCo's own FK at coop's start state places the object's grasp
        # sites exactly where the tips are, so that every constraint starts satisfied.
        m = mujoco.MjModel.from_xml_string(_model_xml(scenario, sim, self.opts))
        d = mujoco.MjData(m)
        self._set_state(m, d, q0, qd0, pose0, None)
        mujoco.mj_kinematics(m, d)
        obj_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
        world_obj = _homogeneous(d.xpos[obj_id], d.xmat[obj_id])
        sites, spheres = {}, {}
        for arm in scenario.arms:
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{arm['name']}_tip")
            world_tip = _homogeneous(d.site_xpos[sid], d.site_xmat[sid])
            sites[arm["name"]] = np.linalg.solve(world_obj, world_tip)
            if arm["grasp_kind"] == "contact":
                # The sphere's centre one radius outside the face, along the normal, so that it
                # touches the face at the grasp point; in the tip body's frame.
                n_world = world_obj[:3, :3] @ contact_normal(sim.object, arm["grasp"])
                centre = world_tip[:3, 3] - self.opts.tip_radius * n_world
                bid = m.site_bodyid[sid]
                world_body = _homogeneous(d.xpos[bid], d.xmat[bid])
                spheres[arm["name"]] = np.linalg.solve(world_body, np.append(centre, 1.0))[:3]
        self.contact_arms = [a["name"] for a in scenario.arms if a["grasp_kind"] == "contact"]
        self.xml = _model_xml(scenario, sim, self.opts, sites, spheres)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self.obj_body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "object")
        self._set_state(self.model, self.data, q0, qd0, pose0, sim.object_velocity)
        mujoco.mj_forward(self.model, self.data)

    def _arm_joint_ids(self, m):
        ids = []
        for arm in self.scenario.arms:
            chain = coop.Chain.from_urdf(arm["urdf"], arm["base_link"], arm["tip_link"])
            ids += [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{arm['name']}/{j}") for j in chain.joint_names]
        return ids

    def _set_state(self, m, d, q, qd, pose, velocity):
        ids = self._arm_joint_ids(m)
        self.qadr = np.array([m.jnt_qposadr[j] for j in ids])
        self.vadr = np.array([m.jnt_dofadr[j] for j in ids])
        d.qpos[self.qadr] = q
        d.qvel[self.vadr] = qd
        first = "object/x" if self.object_kind == "planar" else "object/free"
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, first)
        self.obj_qadr, self.obj_vadr = m.jnt_qposadr[jid], m.jnt_dofadr[jid]
        nq = 3 if self.object_kind == "planar" else 7
        d.qpos[self.obj_qadr : self.obj_qadr + nq] = _object_qpos(self.object_kind, pose)
        if velocity is not None:
            v = np.asarray(velocity, dtype=float)
            if self.object_kind == "spatial":
                # coop: [ṗ; ω] world axes. MuJoCo's free joint: linear (world), angular (body axes).
                quat = d.qpos[self.obj_qadr + 3 : self.obj_qadr + 7]
                rot = np.zeros(9)
                mujoco.mju_quat2Mat(rot, quat)
                v = np.concatenate([v[:3], rot.reshape(3, 3).T @ v[3:]])
            d.qvel[self.obj_vadr : self.obj_vadr + len(v)] = v

    @property
    def joint_positions(self):
        return self.data.qpos[self.qadr].copy()

    @property
    def joint_velocities(self):
        return self.data.qvel[self.vadr].copy()

    def object_position(self):
        return self.data.xpos[self.obj_body].copy()

    def constraint_violation(self):
        """Largest |residual| of the grasp constraints (m for positions)."""
        d = self.data
        rows = [i for i in range(d.nefc) if d.efc_type[i] == mujoco.mjtConstraint.mjCNSTR_EQUALITY]
        return float(np.max(np.abs(d.efc_pos[rows]))) if rows else 0.0

    def step(self, tau, wrench):
        """One control period with the joint torques `tau` and the wrench `wrench` on the object
        (world axes, at the object frame's origin) held."""
        m, d = self.model, self.data
        for _ in range(self.opts.substeps):
            d.qfrc_applied[:] = 0.0
            d.qfrc_applied[self.vadr] = tau
            force, torque = np.zeros(3), np.zeros(3)
            if self.object_kind == "planar":
                force[:2], torque[2] = wrench[:2], wrench[2]
            else:
                force[:], torque[:] = wrench[:3], wrench[3:]
            mujoco.mj_applyFT(m, d, force, torque, d.xpos[self.obj_body].copy(), self.obj_body, d.qfrc_applied)
            mujoco.mj_step(m, d)


def _homogeneous(pos, xmat):
    h = np.eye(4)
    h[:3, :3] = np.asarray(xmat).reshape(3, 3)
    h[:3, 3] = pos
    return h


def run_mujoco(scenario, opts=None):
    """Runs `scenario`'s controller on the MuJoCo plant for the scenario's duration. Returns a
    dict: rms_error_norm_position and max_error_norm_position (m; of the TRUE MuJoCo object
    position against the reference, sampled as coop samples it: at every control step), the
    largest grasp constraint violation, the wall time and whether the controller stopped."""
    plant = MujocoPlant(scenario, opts)
    ctl = coop.CooperativeController(scenario)
    dt = scenario.control_period
    steps = int(round(scenario.duration / dt))
    npos = 2 if plant.object_kind == "planar" else 3
    sq_sum, worst, worst_violation = 0.0, 0.0, 0.0
    start = time.perf_counter()
    reason = None
    for k in range(steps):
        t = k * dt
        try:
            tau = ctl.step(t, plant.joint_positions, plant.joint_velocities)
        except coop.CoopError as e:
            reason = str(e)
            break
        est, _ = ctl.object_estimate()
        reference = est[:npos] - ctl.tracking_error()[:npos]
        e = np.linalg.norm(plant.object_position()[:npos] - reference)
        sq_sum += e * e
        worst = max(worst, e)
        worst_violation = max(worst_violation, plant.constraint_violation())
        # coop's object equation is M0 v̇0 + C0 v0 + g0 = Σ Gᵀλ − F_d (docs/paper.md eq. 12): the
        # environment's wrench on the object is −F_d.
        plant.step(tau, -plant.coop.disturbance(t))
    n = k + 1 if reason is None else max(k, 1)
    return {
        "rms_error_norm_position": math.sqrt(sq_sum / n),
        "max_error_norm_position": worst,
        "max_constraint_violation": worst_violation,
        "wall_time_s": time.perf_counter() - start,
        "ok": reason is None,
        "reason": reason,
    }


def _object_state(plant):
    """MuJoCo's object pose and velocity in coop's coordinates (planar: [x, y, θ], [ẋ, ẏ, θ̇])."""
    d = plant.data
    if plant.object_kind != "planar":
        raise ValueError("contact grasps on MuJoCo: planar objects only")
    pose = d.qpos[plant.obj_qadr : plant.obj_qadr + 3].copy()
    velocity = d.qvel[plant.obj_vadr : plant.obj_vadr + 3].copy()
    return pose, velocity


def _tip_in_object(plant, arm):
    m, d = plant.model, plant.data
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{arm}_tip")
    world_obj = _homogeneous(d.xpos[plant.obj_body], d.xmat[plant.obj_body])
    return np.linalg.solve(world_obj, np.append(d.site_xpos[sid], 1.0))[:3]


def _touching(plant):
    """Per contact arm: whether its tip sphere touches the object (an active contact)."""
    m, d = plant.model, plant.data
    out = {}
    for arm in plant.contact_arms:
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{arm}_tip_geom")
        out[arm] = any(g in (d.contact[i].geom1, d.contact[i].geom2) and d.contact[i].dist < 0.0 for i in range(d.ncon))
    return out


DROP_OPEN_S = 0.02  # s: every contact open this long is a drop
DROP_SLIP_M = 0.045  # m: a tip this far from its start on the face has slid off (the cube's faces are 0.1 m)


def run_mujoco_contact(scenario, opts=None):
    """Runs a scenario with contact grasps (planar) on the MuJoCo plant, the controller fed
    MuJoCo's object state as coop's simulation feeds it its plant's (`step_with_object`). Returns a
    dict: per contact arm the largest tangential slip of its tip on the object's face (m: the tip's
    displacement in the object frame from its start, less its normal part), the first time a
    contact was lost (s, or None), whether the object dropped (every contact lost), the RMS
    position error, the stop reason (None: the whole run)."""
    plant = MujocoPlant(scenario, opts)
    ctl = coop.CooperativeController(scenario)
    obj = plant.coop.object
    normals = {a["name"]: contact_normal(obj, a["grasp"]) for a in scenario.arms if a["grasp_kind"] == "contact"}
    start = {a: _tip_in_object(plant, a) for a in plant.contact_arms}
    slip = {a: 0.0 for a in plant.contact_arms}
    dt = scenario.control_period
    steps = int(round(scenario.duration / dt))
    lost, dropped, reason, sq_sum, n, open_steps = None, None, None, 0.0, 0, 0
    wall = time.perf_counter()
    for k in range(steps):
        t = k * dt
        q, qd = plant.joint_positions, plant.joint_velocities
        pose, velocity = _object_state(plant)
        try:
            tau = ctl.step_with_object(t, q, qd, pose, velocity)
        except coop.CoopError as e:
            reason = str(e)
            break
        e = ctl.tracking_error()[:2]
        sq_sum += float(e @ e)
        n += 1
        for a in plant.contact_arms:
            delta = _tip_in_object(plant, a) - start[a]
            tangential = delta - (delta @ normals[a]) * normals[a]
            slip[a] = max(slip[a], float(np.linalg.norm(tangential)))
        if k > 0:
            touching = _touching(plant)
            if lost is None and not all(touching.values()):
                lost = t
            # MuJoCo's contacts flicker open for a step or two under the arms' torques; a drop is
            # every contact open for DROP_OPEN_S, or a tip slid off its face.
            open_steps = 0 if any(touching.values()) else open_steps + 1
            off = max(slip.values()) > DROP_SLIP_M
            if open_steps * dt >= DROP_OPEN_S or off:
                dropped = t
                reason = f"dropped at t = {t:.3f} s ({'a tip slid off its face' if off else 'no contact left'})"
                break
        plant.step(tau, -plant.coop.disturbance(t))
        if not np.all(np.isfinite(plant.data.qpos)):
            reason = f"MuJoCo state not finite at t = {t:.3f} s"
            break
    return {
        "max_slip_distance": [slip[a] for a in plant.contact_arms],
        "contact_lost": lost,
        "dropped": dropped,
        "rms_error_norm_position": math.sqrt(sq_sum / max(n, 1)),
        "duration_s": n * dt,
        "wall_time_s": time.perf_counter() - wall,
        "ok": reason is None,
        "reason": reason,
    }
