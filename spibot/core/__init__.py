"""Pure core: action selection, planners, estimation, gait and models. No I/O, no MuJoCo."""
