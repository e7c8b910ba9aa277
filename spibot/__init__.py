"""spibot: the SPIBOT drone-tethered hexapod gripper - robot stack, drone mission, link, sim."""

__version__ = "0.1.0"
