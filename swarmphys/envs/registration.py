"""Gymnasium ids of the built-in scenarios, registered on import of
:mod:`swarmphys.envs`: ``gym.make("swarmphys/square9-v0")`` is
``SwarmEnv("square9")`` with a spec (so ``check_env`` can remake it in every render
mode); a ``/`` in a built-in's name becomes ``-`` (``swarmphys/paper-square9_kinematic-v0``,
Gymnasium ids allow no ``/`` in a name). Keyword arguments of ``gym.make`` go to
`SwarmEnv`; ``gym.make_vec(id, num_envs=B,
vectorization_mode="vector_entry_point")`` gives a
`SwarmVectorEnv`."""

from __future__ import annotations

import gymnasium

from swarmphys.spec import catalog

NAMESPACE = "swarmphys"


def env_id(name: str) -> str:
    """The Gymnasium id of built-in scenario ``name``."""
    return f"{NAMESPACE}/{name.replace('/', '-')}-v0"


def register_builtins() -> list[str]:
    """Register every built-in scenario's id (again: a no-op); returns the ids."""
    ids = []
    for name in catalog.names():
        i = env_id(name)
        if i not in gymnasium.registry:
            gymnasium.register(id=i, entry_point="swarmphys.envs.gym:SwarmEnv",
                               vector_entry_point="swarmphys.envs.vector:SwarmVectorEnv",
                               kwargs={"scenario": name}, nondeterministic=False)
        ids.append(i)
    return ids
