"""Learning interfaces: the ground phase as a Gymnasium environment (`spibot/Retrieve-v0`)."""

ENV_ID = "spibot/Retrieve-v0"


def register_envs() -> None:
    """Register `spibot/Retrieve-v0` with Gymnasium (idempotent; needs gymnasium installed)."""
    from gymnasium.envs.registration import register, registry

    if ENV_ID not in registry:
        register(
            id=ENV_ID,
            entry_point="spibot.learning.retrieve_env:RetrieveEnv",
            max_episode_steps=None,  # the environment truncates on simulated time itself
        )
