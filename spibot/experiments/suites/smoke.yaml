# Smoke suite: a handful of short missions for CI and for checking a setup end to end.
# Flat floor (no wind: the easiest case, any failure is a bug) and the pontoon and grass
# sites; one landing attempt and a shorter clock keep each mission under ~1 min of sim time.
name: smoke
description: "CI smoke: short missions on flat, pontoon and grass (1 attempt, 90 s cap)."
default_n: 3
config:
  max_sim_time_s: 90.0
  drone:
    max_attempts: 1
    mission_time_limit_s: 75.0
    ground_timeout_s: 45.0
entries:
  - scenario: flat
  - scenario: pontoon
  - scenario: grass
