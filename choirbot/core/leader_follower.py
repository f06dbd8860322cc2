"""Leader-follower (Robotarium's ``leader_follower``), plain numpy.

The leader drives to its waypoints one after the other with a saturated proportional
position controller (Robotarium's ``create_si_position_controller``) and stops at the
last; the followers run the distance-based formation law
(:func:`choirbot.core.formation.formation_velocity`) on their edges, the leader's
included, so they trail it at their distances.
"""

from __future__ import annotations

import numpy as np

from choirbot.core.formation import edge_errors


def waypoint_velocity(p: np.ndarray, waypoint: np.ndarray, gain: float, max_speed: float) -> np.ndarray:
    """``gain * (waypoint - p)``, scaled down to ``max_speed`` (m/s) when faster."""
    u = gain * (np.asarray(waypoint, dtype=float) - p)
    speed = float(np.linalg.norm(u))
    return u * (max_speed / speed) if speed > max_speed else u


def next_waypoint(index: int, p: np.ndarray, waypoints: np.ndarray, close_enough: float) -> int:
    """The waypoint to head for: the next one once within ``close_enough`` (m) of the
    current one, and the last one for good."""
    if index < len(waypoints) - 1 and np.linalg.norm(waypoints[index] - p) < close_enough:
        return index + 1
    return index


def leader_follower_errors(positions: np.ndarray, distances: np.ndarray, leader: int, goal: np.ndarray) -> np.ndarray:
    """The absolute edge-length errors (m, in the order of
    :func:`choirbot.core.graphs.edges`), then the leader's distance to its last waypoint
    ``goal``: all under a tolerance once the leader has arrived and the followers have
    taken their places."""
    arrival = np.linalg.norm(positions[leader] - np.asarray(goal, dtype=float)[: positions.shape[1]])
    return np.append(np.abs(edge_errors(positions, distances)), arrival)
