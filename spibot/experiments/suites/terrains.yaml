# Terrains suite: one entry per terrain, equal shares, nominal noise; for per-terrain success
# and ground-time figures of one planner (issue 5: >= 20 seeds per terrain -> --n 100).
name: terrains
description: "flat, pontoon, grass, coastal_mats, ship_deck (SS3); equal shares."
default_n: 25
entries:
  - scenario: flat
  - scenario: pontoon
  - scenario: grass
  - scenario: coastal_mats
  - scenario: ship_deck
