"""spibot.drone package."""
