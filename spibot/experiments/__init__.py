"""spibot.experiments package."""
