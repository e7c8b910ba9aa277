"""Replay of a logged mission: the world rebuilt from the log's scenario and seed, posed from
its `/sim/state` messages, drawn to an mp4 or shown in MuJoCo's viewer.

Modules: `state` (one logged state), `logged` (reading a log.mcap), `scene` (the picture
model and posing it), `views` (cameras and the one offscreen renderer), `render` (replay to a
video), `viewer` (the passive viewer). The mission's live video (`spibot.experiments.video`)
uses the same scene and views on copies of the running world's state.
"""
