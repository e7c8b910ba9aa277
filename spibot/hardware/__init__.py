"""spibot.hardware package."""
