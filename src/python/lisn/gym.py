# SPDX-License-Identifier: Apache-2.0
"""A thin Gymnasium adapter, registered as "lisn/LISN-v0" when gymnasium is importable (it is
not a Debian package, so LISN does not depend on it):

    import gymnasium, lisn
    env = gymnasium.make("lisn/LISN-v0", task="follow_doctor", observe=["scan"])

Observation space: a Dict of the observed arrays; action space: Box([-v, -omega], [v, omega])
from the robot's limits. A None action is not a Box sample: use lisn.Env directly for the
navigator mode.
"""

try:
    import gymnasium
    import numpy as np
except ImportError:  # no gymnasium: lisn.Env has the same API
    gymnasium = None

ID = "lisn/LISN-v0"

if gymnasium is not None:
    from gymnasium import spaces

    class GymEnv(gymnasium.Env):
        metadata = {"render_modes": ["rgb_array"]}

        def __init__(self, render_mode=None, **kwargs):
            from . import Env

            self.env = Env(**kwargs)
            self.render_mode = render_mode
            obs, _ = self.env.reset(seed=0)
            v, omega = self.env.max_speed
            self.action_space = spaces.Box(np.array([-v, -omega]), np.array([v, omega]), dtype=np.float64)
            box = {}
            for key, value in obs.items():
                if key == "people":  # one row per person: as many rows as the scene has people
                    box[key] = spaces.Sequence(spaces.Box(-np.inf, np.inf, shape=(7,), dtype=np.float64))
                elif isinstance(value, np.ndarray):
                    low, high = (0, 255) if value.dtype == np.uint8 else (-np.inf, np.inf)
                    box[key] = spaces.Box(low, high, shape=value.shape, dtype=value.dtype)
            box["time"] = spaces.Box(0.0, np.inf, shape=(), dtype=np.float64)
            box["instruction"] = spaces.Text(max_length=4096)
            self.observation_space = spaces.Dict(box)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            return self.env.reset(seed=seed, options=options)

        def step(self, action):
            return self.env.step(action)

        def render(self):
            return self.env.render()

    if ID not in gymnasium.registry:
        gymnasium.register(id=ID, entry_point=GymEnv)
