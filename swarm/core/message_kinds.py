"""Every key kind of ``swarm.core.keys`` (but ``alive``, a liveliness token with no payload) and
the schema of its payload: how a generic tool decodes whatever it receives on a key it parsed."""

from __future__ import annotations

from swarm.core.host_messages import HostStatus
from swarm.core.messages import (
    Beacon,
    Command,
    CommandAck,
    Log,
    NavigatorPlan,
    Odom,
    PoseBeacon,
    PoseGlobal,
    Projection,
    Recall,
    Status,
    SwarmState,
    Symbol,
    TaskReport,
    Track,
    Viz,
)
from swarm.core.schema import Schema
from swarm.core.sim_messages import CameraFrame, Encoders, SimLighting, Truth, WheelCommand
from swarm.core.site_messages import PoseSite, SiteLearned, SiteRecognition

SCHEMA_BY_KIND: dict[str, type[Schema]] = {
    "robot_pose_beacon": PoseBeacon,
    "robot_pose_in": PoseBeacon,
    "robot_pose_global": PoseGlobal,
    "robot_odom": Odom,
    "robot_viz": Viz,
    "robot_log": Log,
    "robot_symbol": Symbol,
    "robot_cmd": Command,
    "robot_ack": CommandAck,
    "robot_status": Status,
    "sim_status": Status,
    "router_status": Status,
    "host_status": HostStatus,
    "navigator_status": Status,
    "observer_status": Status,
    "beacon": Beacon,
    "observer_track": Track,
    "sim_truth": Truth,
    "sim_camera": CameraFrame,
    "sim_overhead": CameraFrame,
    "sim_wheels": WheelCommand,
    "sim_encoders": Encoders,
    "state": SwarmState,
    "navigator_served": SwarmState,
    "robot_site": SiteRecognition,
    "robot_pose_site": PoseSite,
    "robot_site_learn": SiteLearned,
    "sim_lighting": SimLighting,
    "sim_projector": Projection,
    "navigator_beacon": Beacon,
    "navigator_viz": Viz,
    "navigator_plan": NavigatorPlan,
    "robot_task": TaskReport,
    "navigator_recall": Recall,
}
