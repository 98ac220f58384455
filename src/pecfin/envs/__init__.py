"""Gymnasium environments of the robot (needs the ``pecfin[rl]`` extra; docs/control.md).

Importing this package registers ``pecfin/Heading-v0`` and ``pecfin/GoToGoal-v0``::

    import gymnasium as gym
    import pecfin.envs
    env = gym.make("pecfin/Heading-v0")

:class:`FishVectorEnv` runs many fish per call on the compiled batch path.
"""
try:
    import gymnasium as _gym
except ImportError as exc:          # pragma: no cover - the extra is missing
    raise ImportError("pecfin.envs needs Gymnasium: pip install 'pecfin[rl]'") from exc

from pecfin.envs.fish import (FishEnv, FishVectorEnv, GoToGoalEnv, HeadingEnv, Reward,
                              normalized)

__all__ = ["FishEnv", "FishVectorEnv", "GoToGoalEnv", "HeadingEnv", "Reward", "normalized"]

for _id, _entry in (("pecfin/Heading-v0", "pecfin.envs.fish:HeadingEnv"),
                    ("pecfin/GoToGoal-v0", "pecfin.envs.fish:GoToGoalEnv")):
    if _id not in _gym.registry:
        _gym.register(id=_id, entry_point=_entry)
