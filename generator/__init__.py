"""The HINT-Bench lab simulator: world, behaviour agents, sensors, recorder and release writer.

Importing the package registers the gymnasium id ``hint/Lab-v0`` (a lazy string entry point:
pymunk and the env module load only when the env is made), so
``gymnasium.make("hint/Lab-v0", intent="adversarial")`` works after ``import generator``.
"""

from schemas.kit.version import package_version

__version__ = package_version()  # from the package metadata (pyproject.toml is the one place it is written)

ENV_ID = "hint/Lab-v0"


def _register_env() -> None:
    try:
        import gymnasium
    except ModuleNotFoundError:  # the core install has no 'sim' extra; hint-gen then says how to get it
        return

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="generator.env:LabEnv", max_episode_steps=None)


_register_env()
