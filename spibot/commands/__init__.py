"""spibot.commands package."""
