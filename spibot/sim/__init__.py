"""spibot.sim package."""
