"""The world's own models, pure data and functions: terrains, deck motion, wind, the drone's
perception noise model, fault models and scenarios.

Nothing here runs on the robot or the drone computer; the simulation (`spibot.sim`) compiles
these descriptions into a MuJoCo world and the experiments draw episodes from them.
"""
