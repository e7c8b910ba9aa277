"""spibot.logs package."""
