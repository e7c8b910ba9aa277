"""spibot.link package."""
