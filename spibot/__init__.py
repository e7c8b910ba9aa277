"""spibot: the SPIBOT drone-tethered hexapod gripper - robot stack, drone mission, link, sim."""

import os

# MuJoCo picks its OpenGL backend when it is first imported: default to headless EGL (the
# mission video renders offscreen); a user with a display may set MUJOCO_GL=glfw.
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"


def _register_gymnasium_envs() -> None:
    # `spibot/Retrieve-v0` (spibot.learning). Gymnasium ships with the simulation extras only:
    # the lean robot/drone installs have none, and lose nothing.
    try:
        from spibot.learning import register_envs

        register_envs()
    except ImportError:
        pass


_register_gymnasium_envs()
