"""Success, collision and hand-object contact, read from PyBullet contact points after a step."""

from __future__ import annotations

from dataclasses import dataclass

from pybullet_utils.bullet_client import BulletClient

from worker.sim.robot import Robot

TOUCH_DISTANCE = 0.0  # m; a contact point at or below this distance (touching or penetrating) counts


@dataclass(frozen=True)
class Contacts:
    """Who touches whom this step."""

    hand_groups: frozenset[str]  # hand parts (palm, thumb, index, ...) touching the object
    robot_table: bool  # any robot link (base excluded) touching the table
    arm_object: bool  # an arm link (not the hand) touching the object
    object_table: bool  # the object resting on / touching the table


@dataclass(frozen=True)
class Events:
    """The eq. 5 events of one step (see docs/sim.md for the exact definitions)."""

    success: bool
    collision: bool
    contact: bool  # hand touched the object during an episode that ends now without success
    touching: bool  # hand touches the object at this step
    lifted: bool


def read_contacts(client: BulletClient, robot: Robot, obj: int, table: int) -> Contacts:
    groups, robot_table, arm_object = set(), False, False
    for pt in client.getContactPoints(bodyA=robot.body):
        if pt[8] > TOUCH_DISTANCE:
            continue
        other, link = pt[2], pt[3]
        if other == table and link >= 0:
            robot_table = True
        elif other == obj:
            group = robot.group_of_link.get(link)
            if group is None:
                arm_object = True
            else:
                groups.add(group)
    object_table = any(pt[8] <= TOUCH_DISTANCE for pt in client.getContactPoints(bodyA=obj, bodyB=table))
    return Contacts(frozenset(groups), robot_table, arm_object, object_table)


def detect_events(
    contacts: Contacts,
    lift: float,
    lift_height: float,
    touched_before: bool,
    last_step: bool,
    collision_ends: bool,
    min_groups: int = 2,
) -> Events:
    """Success: lifted by ``lift_height`` off the table in a grasp of >= ``min_groups`` hand parts.

    Collision: the robot touches the table, or an arm link (not the hand) touches the object.
    Contact: the hand touched the object at some step, and the episode ends now without success.
    """
    touching = bool(contacts.hand_groups)
    lifted = lift >= lift_height and not contacts.object_table
    success = lifted and len(contacts.hand_groups) >= min_groups
    collision = contacts.robot_table or contacts.arm_object
    episode_ends = success or last_step or (collision and collision_ends)
    contact = (touched_before or touching) and episode_ends and not success
    return Events(bool(success), bool(collision), bool(contact), touching, bool(lifted))
