"""spibot.robot package."""
