# Hard suite: the MBZIRC ship deck at SS3 and SS4 plus a gusty coastal site, with high
# perception noise and latency and ~10 % packet loss on the radio.
# - Deck: ship_deck presets (wind by sea state, high_noise perception preset).
# - Gusts: turbulence intensity 0.25-0.4 (upper end of IEC 61400-1 class A at low wind
#   speeds) instead of the scenarios' 0.1-0.3.
# - Perception: latency 0.25-0.45 s (nominal 0.10-0.25 s) and 20 % frame dropouts
#   (the high_noise preset's value, made explicit so every entry has it).
# - Link: loss_good 0.0946 so that with the default Gilbert-Elliott bursts
#   (bad state 0.37 for ~1 s every ~50 s) the average packet loss is 10 %:
#   (50 x 0.0946 + 1 x 0.37) / 51 = 0.100.
name: hard
description: "Ship deck SS3-SS4, gusts, high perception noise and latency, 10 % packet loss."
default_n: 30
config:
  link:
    loss_good: 0.0946
entries:
  - scenario: ship_deck
    sea_state: SS3
    weight: 2
    scenario_overrides:
      turbulence_intensity: [0.25, 0.4]
    perception:
      latency_s: [0.25, 0.45]
      dropout_prob: 0.2
  - scenario: ship_deck
    sea_state: SS4
    weight: 2
    scenario_overrides:
      turbulence_intensity: [0.25, 0.4]
    perception:
      latency_s: [0.25, 0.45]
      dropout_prob: 0.2
  - scenario: coastal_mats
    label: coastal_mats/gusty
    weight: 1
    scenario_overrides:
      wind_speed_mps: [4.0, 8.0]
      turbulence_intensity: [0.25, 0.4]
      perception_preset: high_noise
    perception:
      latency_s: [0.25, 0.45]
      dropout_prob: 0.2
