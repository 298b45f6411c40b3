"""Exact ground-truth 3D flow and visibility from the simulator's data association.

Every pixel of frame t that sees body b holds a point x_C(t) in the camera frame C; it
moves rigidly with its body, so at frame t+k it is at

    x_C(t+k) = X_CB(t+k) · X_CB(t)⁻¹ · x_C(t),        flow = x_C(t+k) − x_C(t)

(metres, camera frame). Pixels with no body (background, invalid depth) have zero flow.
A point is visible at t+k if it projects inside the image and, within a small window
around its pixel, frame t+k sees the same body at the same depth (±tolerance): otherwise
it is occluded or has left the image.

Body images hold the body index of the geometry a pixel sees (0 = nothing, or the world
body, which never moves). Poses are (B, 4, 4) arrays X_CB indexed by body index.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import CameraInfo, ImageDepth32F, ImageLabel16I

VISIBILITY_WINDOW = 2  # pixels each side: a 5x5 search window, as the authors' code
VISIBILITY_TOLERANCE = 0.01  # m


def rigid_flow(
    points: np.ndarray, bodies: np.ndarray, X_CB_t: np.ndarray, X_CB_tk: np.ndarray
) -> np.ndarray:
    """Flow (3, H, W) float32 of an organized cloud (3, H, W) whose pixels see `bodies`
    (H, W ints) at time t, with body poses in the camera frame at t and t+k (B, 4, 4)."""
    motion = np.einsum("bij,bjk->bik", X_CB_tk, np.linalg.inv(X_CB_t))  # X_C(t+k)C(t)
    motion[np.all(X_CB_t == X_CB_tk, axis=(1, 2))] = np.eye(4)  # unmoved: exactly zero flow
    motion[0] = np.eye(4)  # nothing / the world: no motion
    body = bodies.reshape(-1)
    x = points.reshape(3, -1).astype(np.float64)
    R, p = motion[body, :3, :3], motion[body, :3, 3]
    moved = np.einsum("nij,jn->in", R, x) + p.T
    flow = moved - x
    flow[:, body == 0] = 0.0
    flow[:, x[2] <= 0] = 0.0  # invalid depth
    return flow.reshape(points.shape).astype(np.float32)


def project(points: np.ndarray, info: CameraInfo) -> tuple[np.ndarray, np.ndarray]:
    """Pixel (column u, row v) integer indices containing each point's projection
    ((3, N) camera-frame points; Drake's convention: pixel u spans [u, u + 1))."""
    z = np.where(points[2] > 0, points[2], np.nan)
    with np.errstate(invalid="ignore"):
        u = np.floor(info.focal_x() * points[0] / z + info.center_x())
        v = np.floor(info.focal_y() * points[1] / z + info.center_y())
    return u, v


def visibility(
    points_t: np.ndarray,
    bodies_t: np.ndarray,
    flow: np.ndarray,
    depth_tk: np.ndarray,
    bodies_tk: np.ndarray,
    info: CameraInfo,
    window: int = VISIBILITY_WINDOW,
    tolerance: float = VISIBILITY_TOLERANCE,
) -> np.ndarray:
    """Bool, the shape of `bodies_t`: the pixel's point (moved by `flow`) is seen at t+k —
    inside the image, with the same body at the same depth (± tolerance, m) somewhere in a
    (2·window + 1)² neighbourhood of its projected pixel. Background pixels are False.

    The points may be a subsample of the image's pixels; `depth_tk`, `bodies_tk` and
    `info` describe the full image at t+k."""
    height, width = bodies_tk.shape
    moved = (points_t + flow).reshape(3, -1)
    u, v = project(moved, info)
    body = bodies_t.reshape(-1)
    inside = (body > 0) & np.isfinite(u) & (u >= 0) & (u < width) & (v >= 0) & (v < height)
    visible = np.zeros(body.shape, bool)
    ui, vi = u[inside].astype(int), v[inside].astype(int)
    z, b = moved[2, inside], body[inside]
    depth = np.where(np.isfinite(depth_tk), depth_tk, np.inf)
    found = np.zeros(len(ui), bool)
    for dv in range(-window, window + 1):
        for du in range(-window, window + 1):
            uu = np.clip(ui + du, 0, width - 1)
            vv = np.clip(vi + dv, 0, height - 1)
            found |= (bodies_tk[vv, uu] == b) & (np.abs(depth[vv, uu] - z) < tolerance)
    visible[np.flatnonzero(inside)] = found
    return visible.reshape(bodies_t.shape)


def poses_in_camera(X_WC: RigidTransform, body_poses: list[RigidTransform]) -> np.ndarray:
    """(B, 4, 4) X_CB of every body from the world poses."""
    X_CW = X_WC.inverse().GetAsMatrix4()
    return np.array([X_CW @ X.GetAsMatrix4() for X in body_poses])


def _declare_scene_inputs(system: LeafSystem, info: CameraInfo) -> tuple:
    """Declares the inputs point_cloud, label_image, body_poses and X_WC; returns them."""
    h, w = info.height(), info.width()
    return (
        system.DeclareAbstractInputPort(
            "point_cloud", AbstractValue.Make(np.zeros((3, h, w), np.float32))
        ),
        system.DeclareAbstractInputPort("label_image", AbstractValue.Make(ImageLabel16I(w, h))),
        system.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()])),
        system.DeclareAbstractInputPort("X_WC", AbstractValue.Make(RigidTransform())),
    )


class FlowGroundTruth(LeafSystem):
    """The ground-truth flow from k frames ago to now, as a system.

    Every `period` seconds it stores the current cloud (3, H, W), label image, depth and
    body poses in the camera frame, keeping the last k + 1 frames; outputs `flow`
    (3, H, W) of the points seen k periods ago (m, camera frame) and `visibility` (H, W
    bool). Until k periods have passed both are zero. `label_bodies[l]` is the body whose
    motion the pixels of label l follow (every body of one label must move rigidly
    together; label 0 = the world, no motion).

    Inputs: point_cloud, label_image (ImageLabel16I), depth_image, body_poses
    (std::vector<RigidTransform>, world frame), X_WC (RigidTransform).
    """

    def __init__(self, info: CameraInfo, k: int, period: float, label_bodies: list[int]):
        super().__init__()
        self._info, self._k = info, k
        self._label_bodies = np.asarray(label_bodies, dtype=np.int64)
        h, w = info.height(), info.width()
        self._cloud, self._labels, self._poses, self._X_WC = _declare_scene_inputs(self, info)
        self._depth = self.DeclareAbstractInputPort(
            "depth_image", AbstractValue.Make(ImageDepth32F(w, h))
        )
        self._history = self.DeclareAbstractState(AbstractValue.Make([]))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._store)
        self.DeclareAbstractOutputPort(
            "flow",
            lambda: AbstractValue.Make(np.zeros((3, h, w), np.float32)),
            lambda context, output: output.set_value(self._calc(context)[0]),
            prerequisites_of_calc={self.abstract_state_ticket(self._history)},
        )
        self.DeclareAbstractOutputPort(
            "visibility",
            lambda: AbstractValue.Make(np.zeros((h, w), bool)),
            lambda context, output: output.set_value(self._calc(context)[1]),
            prerequisites_of_calc={self.abstract_state_ticket(self._history)},
        )

    def _store(self, context, state):
        labels = np.array(self._labels.Eval(context).data[..., 0], dtype=np.int64)
        frame = (
            np.array(self._cloud.Eval(context)),
            self._label_bodies[labels],
            np.array(self._depth.Eval(context).data[..., 0]),
            poses_in_camera(self._X_WC.Eval(context), self._poses.Eval(context)),
        )
        history = list(context.get_abstract_state(self._history).get_value())
        history = (history + [frame])[-(self._k + 1) :]
        state.get_mutable_abstract_state(self._history).set_value(history)

    def _calc(self, context):
        history = context.get_abstract_state(self._history).get_value()
        h, w = self._info.height(), self._info.width()
        if len(history) <= self._k:
            return np.zeros((3, h, w), np.float32), np.zeros((h, w), bool)
        (cloud, bodies, _, X_t), (_, bodies_tk, depth_tk, X_tk) = history[0], history[-1]
        flow = rigid_flow(cloud, bodies, X_t, X_tk)
        return flow, visibility(cloud, bodies, flow, depth_tk, bodies_tk, self._info)


class GoalAssociation(LeafSystem):
    """The simulator's data association between the current cloud and a goal scene
    (thesis Algorithm 1 needs it; a real robot would not have it).

    Output `target_points` (3, H, W), camera frame, m: where each current point is when the
    robot is at the goal, x_goal = X_CL(goal) · X_CL(now)⁻¹ · x for a pixel of link label
    l (background and invalid pixels: unchanged). The goal's link poses live in the
    context (`set_goal`); until set, the goal is the current scene.

    Inputs: point_cloud, label_image (link labels), body_poses (world), X_WC.
    """

    def __init__(self, info: CameraInfo, label_bodies: list[int]):
        super().__init__()
        self._label_bodies = np.asarray(label_bodies, dtype=np.int64)
        h, w = info.height(), info.width()
        self._cloud, self._labels, self._poses, self._X_WC = _declare_scene_inputs(self, info)
        self._goal = self.DeclareAbstractState(AbstractValue.Make(np.zeros((0, 4, 4))))
        self.DeclareAbstractOutputPort(
            "target_points",
            lambda: AbstractValue.Make(np.zeros((3, h, w), np.float32)),
            self._calc_target,
        )

    def link_poses(self, X_WC: RigidTransform, body_poses: list[RigidTransform]) -> np.ndarray:
        """(L, 4, 4) X_CL of the body each label follows (label 0: the world)."""
        return poses_in_camera(X_WC, body_poses)[self._label_bodies]

    def set_goal(self, context, X_CL_goal: np.ndarray) -> None:
        """Sets the goal's link poses in the camera frame, (L, 4, 4) (see link_poses)."""
        goal = np.asarray(X_CL_goal, float)
        if goal.shape != (len(self._label_bodies), 4, 4):
            raise ValueError(f"goal link poses must be {(len(self._label_bodies), 4, 4)}")
        context.get_mutable_abstract_state(self._goal).set_value(goal)

    def _calc_target(self, context, output):
        cloud = self._cloud.Eval(context)
        now = self.link_poses(self._X_WC.Eval(context), self._poses.Eval(context))
        goal = context.get_abstract_state(self._goal).get_value()
        if len(goal) == 0:
            goal = now
        labels = np.asarray(self._labels.Eval(context).data[..., 0], dtype=np.int64)
        output.set_value(cloud + rigid_flow(cloud, labels, now, goal))


def label_bodies(plant, labelled_joints: list[str]) -> list[int]:
    """The body index each link label follows: 0 (the world) for label 0, the child body
    of labelled_joints[l-1] for label l."""
    return [0] + [int(plant.GetJointByName(name).child_body().index()) for name in labelled_joints]


def _connect_camera_inputs(builder, station, system, camera: str, ports: list[str]) -> None:
    sources = {
        "point_cloud": f"{camera}.point_cloud",
        "label_image": f"{camera}.label_image",
        "depth_image": f"{camera}.depth_image",
        "body_poses": "body_poses",
        "X_WC": f"{camera}.X_WC",
    }
    for port in ports:
        builder.Connect(station.GetOutputPort(sources[port]), system.GetInputPort(port))


def add_flow_ground_truth(builder, station, scenario, camera: str, k: int, period: float):
    """Adds a FlowGroundTruth named `<camera>.flow_ground_truth` fed by the station's
    camera and body poses; label l follows the child body of scenario.labelled_joints[l-1]."""
    plant = station.GetSubsystemByName("plant")
    info = station.GetSubsystemByName(f"{camera}.point_cloud").camera_info
    bodies = label_bodies(plant, scenario.labelled_joints)
    system = builder.AddSystem(FlowGroundTruth(info, k, period, bodies))
    system.set_name(f"{camera}.flow_ground_truth")
    ports = ["point_cloud", "label_image", "depth_image", "body_poses", "X_WC"]
    _connect_camera_inputs(builder, station, system, camera, ports)
    return system


def add_goal_association(builder, station, scenario, camera: str) -> GoalAssociation:
    """Adds a GoalAssociation named `<camera>.goal_association` fed by the station."""
    plant = station.GetSubsystemByName("plant")
    info = station.GetSubsystemByName(f"{camera}.point_cloud").camera_info
    system = builder.AddSystem(GoalAssociation(info, label_bodies(plant, scenario.labelled_joints)))
    system.set_name(f"{camera}.goal_association")
    ports = ["point_cloud", "label_image", "body_poses", "X_WC"]
    _connect_camera_inputs(builder, station, system, camera, ports)
    return system
