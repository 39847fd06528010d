# SPDX-License-Identifier: Apache-2.0
"""Example rewards for lisn.Env. The LISN paper defines no reward: it evaluates episodes with
metrics (success, path length, collisions, time in forbidden regions, following). This one is
built from the same quantities, for whoever trains a policy in LISN-Bench's scenes; its terms and
weights are ours, not the paper's.
"""

import math


class SocialNavReward:
    """progress · (metres gained towards the task's target this step)
       − intrusion · (seconds a person was inside the robot's personal zone this step)
       − collision · (new collisions this step)
       + success (once, at the end, when the episode succeeded)

    The target is env.target(): the task's success point (or the goal object or region's
    centre), else the follow subject's current position, else the scenario's goal. The
    personal zone is Hall's 1.2 m, the metrics' proxemic "personal" boundary, measured from
    the robot's centre to the person's.
    """

    def __init__(self, progress=1.0, intrusion=0.5, collision=10.0, success=10.0, personal_zone_m=1.2, dt=0.1):
        self.progress, self.intrusion, self.collision, self.success = progress, intrusion, collision, success
        self.personal_zone_m, self.dt = personal_zone_m, dt
        self.reset()

    def reset(self):
        """Called by lisn.Env at each reset."""
        self._last_distance = None
        self._last_collisions = 0

    def __call__(self, env, obs, info):
        x, y = float(obs["robot"][0]), float(obs["robot"][1])
        reward = 0.0
        target = env.target()
        if target is not None:
            distance = math.hypot(target[0] - x, target[1] - y)
            if self._last_distance is not None:
                reward += self.progress * (self._last_distance - distance)
            self._last_distance = distance
        people = obs["people"] if "people" in obs else env.people()
        for row in people:
            if math.hypot(row[1] - x, row[2] - y) < self.personal_zone_m:
                reward -= self.intrusion * self.dt
        collisions = int(info["collisions"])
        reward -= self.collision * (collisions - self._last_collisions)
        self._last_collisions = collisions
        if info.get("success"):
            reward += self.success
        return reward
