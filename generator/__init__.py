"""The HINT-Bench lab simulator: world, behaviour agents, sensors, recorder and release writer."""

__version__ = "0.1.0"
