"""Non-learned controllers: a geometric pusher that proves the task solvable, a privileged team pusher that
knows the weights (what the physics allows), and uniformly random commands.

The pusher and random commands read only what a robot may observe (poses, velocities, goals; never weights)
from a :class:`~tihdp.sim.state.TransportState` and return command indices of :mod:`tihdp.control.commands`.
"""

from __future__ import annotations

import functools
import itertools
import math

import numpy as np
import torch

from tihdp.config.schema import PhysicsConfig, ScriptedPolicyConfig, ScriptedTeamConfig
from tihdp.control.commands import NUM_COMMANDS
from tihdp.control.observation import wrap_angle
from tihdp.sim.robot import chassis
from tihdp.sim.state import TransportState

FORWARD, BACKWARD, STILL = 0, 1, 2  # u_move index
RIGHT, LEFT, STRAIGHT = 0, 1, 2  # u_turn index
HALF_LENGTH = chassis().half_length
STILL_DISTANCE, STILL_ANGLE = 0.004, 0.02  # m, rad per 10 Hz step below which a robot counts as not moving
STUCK_STEPS, ESCAPE_STEPS = 3, 5  # ScriptedTeam: steps without moving before it escapes, and for how long
IDLE = 3 * STILL + STRAIGHT
STEER_DEADBAND = 0.12  # rad: below this heading error the robot drives straight (one 10 Hz turn step is 0.18 rad)


def push_commands(cfg: ScriptedPolicyConfig, disc_radius: float, pose: torch.Tensor, disc: torch.Tensor,
                  goal: torch.Tensor, offset: torch.Tensor,
                  careful: bool = False, hold: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """Drive each robot behind its disc and push it along the disc->goal line, shifted sideways by ``offset``.

    The push line runs from the disc centre towards its goal; a robot with ``offset`` d pushes along the parallel
    line d to its left (two robots abreast take -d and +d). If the robot is not yet behind the disc on that line
    (within ``lateral_tolerance`` of it, on the far side from the goal), it drives to a point ``standoff`` behind
    the disc's rim, passing around the disc when it starts in front of it. Once lined up it drives forward, aiming
    at the disc centre shifted by d. Steering turns in place while the heading error exceeds ``align_tolerance``.

    Args:
        pose: Robot (x, y, yaw). Shape: (..., 3).
        disc: Its disc's centre. Shape: (..., 2).
        goal: That disc's goal. Shape: (..., 2).
        offset: Lateral offset of the robot's push line (m). Shape: (...).
        careful: Two refinements of the plain pusher. A lined-up robot keeps driving forward and steers while it
            pushes, instead of stopping to turn in place (which a disc against its front resists), unless it
            faces more than 90 degrees off. And a robot in front of the disc passes it by two waypoints, beside
            the disc and then beside the lining-up point, so that it neither cuts the rim nor circles the first
            waypoint.
        hold: Optional, the robots lined up at the previous step: they stay lined up while they are behind the
            disc centre and within ``2 * lateral_tolerance`` of the line, so that a push under way is not broken
            off by a small drift. Shape: (...).

    Returns:
        (command index, lined up), both of shape (...).
    """
    pos, yaw = pose[..., :2], pose[..., 2]
    u, u_perp = _push_axes(disc, goal)
    line = disc + offset.unsqueeze(-1) * u_perp  # the point of the disc this robot pushes towards
    rel = pos - disc
    along = (rel * u).sum(-1)
    lateral = (rel * u_perp).sum(-1) - offset

    behind = _standoff_distance(cfg, disc_radius)
    lined_up = (along < -(disc_radius + HALF_LENGTH - 0.02)) & (lateral.abs() < cfg.lateral_tolerance)
    if hold is not None:
        lined_up = lined_up | (hold & (along < -disc_radius) & (lateral.abs() < 2 * cfg.lateral_tolerance))
    in_front = along > -(disc_radius + HALF_LENGTH)
    side = torch.where(offset != 0, torch.sign(offset), torch.where(lateral >= 0, 1.0, -1.0)).unsqueeze(-1)
    approach = line - u * behind
    clear = side * u_perp * (disc_radius + HALF_LENGTH + 0.15)
    if careful:
        detour = line + clear - u * torch.where(along > -0.05, 0.0, behind).unsqueeze(-1)
    else:
        detour = line + clear - u * (disc_radius * 0.5)
    waypoint = torch.where(in_front.unsqueeze(-1), detour, approach)
    waypoint = torch.where(lined_up.unsqueeze(-1), line, waypoint)

    to_wp = waypoint - pos
    heading_error = wrap_angle(torch.atan2(to_wp[..., 1], to_wp[..., 0]) - yaw)
    turn = torch.where(heading_error > STEER_DEADBAND, LEFT, torch.where(heading_error < -STEER_DEADBAND, RIGHT,
                                                                             STRAIGHT))
    must_turn = heading_error.abs() > cfg.align_tolerance
    move = torch.where(must_turn, STILL, FORWARD)
    if careful:
        move = torch.where(lined_up & (heading_error.abs() < math.pi / 2), FORWARD, move)
    return 3 * move + turn, lined_up


def target_push_commands(cfg: ScriptedPolicyConfig, disc_radius: float, state: TransportState,
                         target: torch.Tensor, has_target: torch.Tensor, careful: bool = False) -> torch.Tensor:
    """:func:`push_commands` of every robot for its own target object, with no offset; a robot without a target
    idles. target, has_target: Shapes: (B, N). Returns command indices of shape (B, N)."""
    command, _ = push_commands(cfg, disc_radius, state.robot_pose, _gather(state.object_pos, target),
                               _gather(state.goal_pos, target), torch.zeros_like(state.robot_pose[..., 0]), careful)
    return torch.where(has_target, command, torch.full_like(command, IDLE))


def _push_axes(disc: torch.Tensor, goal: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Unit vector from the disc towards its goal, and that vector turned 90 degrees left. Shapes: (..., 2)."""
    u = goal - disc
    u = u / torch.linalg.vector_norm(u, dim=-1, keepdim=True).clamp(min=1e-6)
    return u, torch.stack([-u[..., 1], u[..., 0]], -1)


def _standoff_distance(cfg: ScriptedPolicyConfig, disc_radius: float) -> float:
    """Centre-to-centre distance behind the disc at which a robot lines up before pushing (m)."""
    return disc_radius + cfg.standoff + HALF_LENGTH


def _gather(values: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """``values[b, index[b, i]]`` for per-object rows. values: (B, M, D); index: (B, N) -> (B, N, D)."""
    return torch.gather(values, 1, index.unsqueeze(-1).expand(-1, -1, values.shape[-1]))


class ScriptedPusher:
    """Each robot goes behind its nearest untransported object and pushes it along the object->goal line
    (:func:`push_commands`, no offset). The robot does not know weights: it keeps pushing a heavy disc, and two
    robots on the same medium disc cooperate only by chance. All robots stop once every object is delivered.
    """

    def __init__(self, cfg: ScriptedPolicyConfig, physics: PhysicsConfig):
        self.cfg = cfg
        self.disc_radius = physics.disc.radius

    def reset(self, env_ids=None, seeds=None) -> None:
        """The pusher keeps no state between steps."""

    def act(self, state: TransportState) -> torch.Tensor:
        """Commands of every robot. Shape: (num_envs, num_robots), long."""
        pos = state.robot_pose[..., :2]
        # nearest undelivered object of each robot
        dist = torch.cdist(pos, state.object_pos)  # (B, N, M)
        dist = dist.masked_fill(state.delivered.unsqueeze(1), float("inf"))
        return target_push_commands(self.cfg, self.disc_radius, state, dist.argmin(-1), torch.isfinite(dist).any(-1))


def team_assignment(distance: np.ndarray, slot_object: np.ndarray, object_slots: np.ndarray) -> np.ndarray:
    """Assign robots to push slots: the most objects fully staffed, then the most of them team objects, then the
    least distance.

    A light object has one slot, a medium object two (left and right); a robot may also stay unassigned. Among
    the assignments that fully staff the most objects, those that staff the most objects with two or more slots
    come first (a team push is the slowest, so it starts first, while a lone robot does the light objects one
    after another), and of those the one with the smallest summed robot-to-slot distance of the robots on staffed
    objects wins. Robots left over then take the nearest free slot, so that they wait at a medium object for a
    partner instead of idling.

    Args:
        distance: Robot to slot distance. Shape: (N, S).
        slot_object: The object of each slot. Shape: (S,).
        object_slots: Number of slots of each object id that has slots (indexed by ``slot_object``).

    Returns:
        The slot of each robot, -1 for none (only when there are fewer slots than robots). Shape: (N,).
    """
    num_robots, num_slots = distance.shape
    if num_slots == 0:
        return np.full(num_robots, -1)
    choice = _assignments(num_robots, num_slots)  # (C, N), num_slots = unassigned
    filled = np.zeros((len(choice), num_slots + 1), dtype=bool)
    np.put_along_axis(filled, choice, True, axis=1)
    filled = filled[:, :num_slots]
    per_object = np.zeros((len(choice), len(object_slots)), dtype=int)
    np.add.at(per_object, (slice(None), slot_object), filled.astype(int))
    staffed_objects = per_object == object_slots
    staffed = staffed_objects.sum(1)
    padded = np.concatenate([distance, np.zeros((num_robots, 1))], 1)
    on_staffed = np.concatenate([staffed_objects[:, slot_object], np.zeros((len(choice), 1), dtype=bool)], 1)
    robot_on_staffed = np.take_along_axis(on_staffed, choice, axis=1)
    cost = np.where(robot_on_staffed, padded[np.arange(num_robots), choice], 0.0).sum(1)
    team_work = (staffed_objects * (object_slots > 1)).sum(1)  # staffed objects that need a team
    best = np.lexsort((cost, -team_work, -staffed))[0]
    slot = np.where(robot_on_staffed[best], choice[best], -1)
    free = [k for k in range(num_slots) if k not in set(slot.tolist())]
    for i in np.argsort(distance.min(1)):  # leftover robots, nearest first, to their nearest free slot
        if slot[i] < 0 and free:
            k = min(free, key=lambda k: distance[i, k])
            slot[i] = k
            free.remove(k)
    return slot


@functools.cache
def _assignments(num_robots: int, num_slots: int) -> np.ndarray:
    """Every map of robots to distinct slots or to ``num_slots`` (unassigned). Shape: (C, num_robots)."""
    rows = [c for c in itertools.product(range(num_slots + 1), repeat=num_robots)
            if len({k for k in c if k < num_slots}) == sum(k < num_slots for k in c)]
    return np.array(rows, dtype=int)


class ScriptedTeam:
    """A privileged team pusher: it reads the weight classes, which no policy of the paper observes.

    One robot per light disc, two abreast per medium disc (push lines ``spacing`` apart), none on heavy discs,
    team discs first (:func:`team_assignment`). The assignment is redone whenever the set of undelivered
    transportable discs changes, and kept in between. With ``wait``, a robot lined up at a medium disc drives only
    once its partner is lined up too, so the two push in step. Pushing uses :func:`push_commands` with
    ``careful`` and ``hold``; a robot that has not moved for ``STUCK_STEPS`` steps while told to (a chassis
    jammed against a disc or another robot), and whose partner on a team disc has not moved either, drives straight
    away from the nearest body for ``ESCAPE_STEPS``.
    It measures what the physics allows when allocation and pushing are both solved by hand; it is a
    reference, not a method.
    """

    def __init__(self, cfg: ScriptedTeamConfig, physics: PhysicsConfig):
        self.cfg = cfg
        self.disc_radius = physics.disc.radius
        self.remaining: torch.Tensor | None = None  # (B, M) the undelivered transportable discs of the assignment
        self.target: torch.Tensor | None = None  # (B, N) object id, -1 none
        self.offset: torch.Tensor | None = None  # (B, N) lateral offset of the push line
        self.partner: torch.Tensor | None = None  # (B, N) the robot abreast, -1 none
        self.team: torch.Tensor | None = None  # (B, N) the robot's disc needs a team
        self.last_pose: torch.Tensor | None = None  # (B, N, 3) at the previous step
        self.lined_up: torch.Tensor | None = None  # (B, N) lined up at the previous step
        self.last_command: torch.Tensor | None = None  # (B, N)
        self.stuck: torch.Tensor | None = None  # (B, N) steps without moving while told to
        self.escaping: torch.Tensor | None = None  # (B, N) steps of escape left

    def reset(self, env_ids=None, seeds=None) -> None:
        """Forget the assignment and the driving state of the given envs (all when None)."""
        if env_ids is None:
            self.remaining = self.lined_up = self.last_pose = None
            return
        ids = torch.as_tensor(env_ids)
        if self.remaining is not None:
            self.remaining[ids] = -1  # never equal to a real mask: reassign at the next step
        if self.last_command is not None:
            self.last_command[ids] = IDLE  # a new episode: no stuck count carries over
            self.escaping[ids] = 0
        if self.lined_up is not None:
            self.lined_up[ids] = False

    def act(self, state: TransportState) -> torch.Tensor:
        """Commands of every robot. Shape: (num_envs, num_robots), long."""
        self.assign(state)
        wait = self.team if self.cfg.wait else torch.zeros_like(self.team)
        return self.drive(state, self.target, self.offset, wait, self.partner)

    def assign(self, state: TransportState) -> None:
        """Redo the assignment (``target``, ``offset``, ``partner``, ``team``) of every env whose set of undelivered
        transportable discs changed since the last call."""
        num_envs, num_robots = state.robot_pose.shape[:2]
        remaining = ((state.object_class < 2) & ~state.delivered).long()
        if self.remaining is None or self.remaining.shape != remaining.shape:
            self.remaining = torch.full_like(remaining, -1)
            self.target = torch.full((num_envs, num_robots), -1, dtype=torch.long)
            self.offset = torch.zeros(num_envs, num_robots)
            self.partner = torch.full((num_envs, num_robots), -1, dtype=torch.long)
            self.team = torch.zeros(num_envs, num_robots, dtype=torch.bool)
        for e in torch.nonzero((self.remaining != remaining).any(-1)).flatten().tolist():
            self._assign(state, e, remaining[e])
        self.remaining = remaining.clone()

    def drive(self, state: TransportState, target: torch.Tensor, offset: torch.Tensor, wait: torch.Tensor,
              partner: torch.Tensor) -> torch.Tensor:
        """Commands that push each robot's ``target`` disc (-1: none, the robot stands) along its line ``offset``
        to the side, given any assignment.

        Args:
            target, offset: Shape: (num_envs, num_robots).
            wait: Robots that, once lined up, hold still until their ``partner`` is lined up too.
            partner: The robot abreast, -1 none. Shape: (num_envs, num_robots).
        """
        if self.lined_up is None or self.lined_up.shape != target.shape:
            self.lined_up = torch.zeros_like(target, dtype=torch.bool)
        has = target >= 0
        target = target.clamp(min=0)
        command, lined_up = push_commands(self.cfg, self.disc_radius, state.robot_pose,
                                          _gather(state.object_pos, target), _gather(state.goal_pos, target),
                                          offset, careful=True, hold=self.lined_up)
        self.lined_up = lined_up
        partner_ready = torch.gather(lined_up, 1, partner.clamp(min=0)) & (partner >= 0)
        command = torch.where(lined_up & wait & ~partner_ready, torch.full_like(command, IDLE), command)
        command = torch.where(has, command, torch.full_like(command, IDLE))
        # a robot that did not move for STUCK_STEPS steps while told to drives straight away from the nearest
        # body for ESCAPE_STEPS steps
        if self.last_pose is not None and self.last_pose.shape == state.robot_pose.shape:
            delta = state.robot_pose - self.last_pose
            moved = (torch.linalg.vector_norm(delta[..., :2], dim=-1) > STILL_DISTANCE) | \
                (wrap_angle(delta[..., 2]).abs() > STILL_ANGLE)
            # a robot pressed against a team disc waits while its partner still comes up: neither escapes alone
            moved = moved | (torch.gather(moved, 1, partner.clamp(min=0)) & (partner >= 0))
            self.stuck = torch.where(moved | (self.last_command == IDLE), 0, self.stuck + 1)
        else:
            self.stuck = torch.zeros_like(command)
            self.escaping = torch.zeros_like(command)
        self.escaping = torch.where(self.stuck >= STUCK_STEPS, ESCAPE_STEPS, (self.escaping - 1).clamp(min=0))
        self.stuck = torch.where(self.stuck >= STUCK_STEPS, 0, self.stuck)
        command = torch.where(self.escaping > 0, self._escape(state), command)
        self.last_pose, self.last_command = state.robot_pose.clone(), command
        return command

    def _escape(self, state: TransportState) -> torch.Tensor:
        """Straight back where the nearest body (disc rim or other robot) is in front, else straight forward."""
        pos, yaw = state.robot_pose[..., :2], state.robot_pose[..., 2]
        num_robots = pos.shape[1]
        bodies = torch.cat([state.object_pos, pos], 1)  # (B, M + N, 2)
        gap = torch.cdist(pos, bodies)
        gap[..., : state.object_pos.shape[1]] -= self.disc_radius
        gap[..., state.object_pos.shape[1]:] += torch.eye(num_robots) * 1e3  # not itself
        rel = _gather(bodies, gap.argmin(-1)) - pos
        ahead = rel[..., 0] * torch.cos(yaw) + rel[..., 1] * torch.sin(yaw)
        return torch.where(ahead > 0, 3 * BACKWARD + STRAIGHT, 3 * FORWARD + STRAIGHT)

    def _assign(self, state: TransportState, env: int, remaining: torch.Tensor) -> None:
        half = self.cfg.spacing / 2
        slot_object, slot_offset = [], []
        for j in torch.nonzero(remaining).flatten().tolist():
            offsets = (0.0,) if int(state.object_class[env, j]) == 0 else (-half, half)
            slot_object += [j] * len(offsets)
            slot_offset += offsets
        slot_object_t = torch.tensor(slot_object, dtype=torch.long)
        disc, goal = state.object_pos[env, slot_object_t], state.goal_pos[env, slot_object_t]
        u, u_perp = _push_axes(disc, goal)
        behind = _standoff_distance(self.cfg, self.disc_radius)
        spot = disc + torch.tensor(slot_offset).unsqueeze(-1) * u_perp - u * behind  # (S, 2) where each slot starts
        num_robots = len(state.robot_pose[env])
        distance = torch.cdist(state.robot_pose[env, :, :2], spot).numpy() if slot_object else np.zeros((0, 0))
        distance = distance.reshape(num_robots, len(slot_object))
        ids = sorted(set(slot_object))
        dense = np.array([ids.index(j) for j in slot_object], dtype=int)
        counts = np.array([slot_object.count(j) for j in ids], dtype=int)
        slot = team_assignment(distance, dense, counts)
        self.target[env] = torch.tensor([slot_object[k] if k >= 0 else -1 for k in slot.tolist()])
        self.offset[env] = torch.tensor([slot_offset[k] if k >= 0 else 0.0 for k in slot.tolist()])
        self.team[env] = torch.tensor([k >= 0 and counts[dense[k]] > 1 for k in slot.tolist()])
        partner = [-1] * len(slot)
        for i, k in enumerate(slot.tolist()):
            for i2, k2 in enumerate(slot.tolist()):
                if i != i2 and k >= 0 and k2 >= 0 and slot_object[k] == slot_object[k2]:
                    partner[i] = i2
        self.partner[env] = torch.tensor(partner)


class RandomCommands:
    """Uniformly random commands among the 9; each env draws from a generator seeded with its episode's seed,
    so an episode's commands follow from its seed alone, whatever else runs beside it."""

    def __init__(self, seed: int = 0):
        self.seed = seed
        self.generators: list[torch.Generator] = []

    def reset(self, env_ids=None, seeds=None) -> None:
        """Reseed the given envs (``seeds[k]`` for ``env_ids[k]``)."""
        if env_ids is None:
            return
        ids = [int(i) for i in torch.as_tensor(env_ids).flatten()]
        seeds = [self.seed + i for i in ids] if seeds is None else list(seeds)
        while len(self.generators) <= max(ids):
            self.generators.append(torch.Generator().manual_seed(self.seed + len(self.generators)))
        for i, s in zip(ids, seeds, strict=True):
            self.generators[i].manual_seed(int(s))

    def act(self, state: TransportState) -> torch.Tensor:
        """Commands of every robot. Shape: (num_envs, num_robots), long."""
        num_envs, num_robots = state.robot_pose.shape[:2]
        if len(self.generators) < num_envs:
            self.reset(torch.arange(len(self.generators), num_envs))
        return torch.stack([torch.randint(0, NUM_COMMANDS, (num_robots,), generator=self.generators[e])
                            for e in range(num_envs)])
