# Faults suite (issue 15, docs/faults.md): every fault type of spibot.world.fault_catalog on
# the paper's three sites (pontoon, grass, coastal_mats) and, for the drone-side faults, the
# ship deck too. --n N runs N missions per fault type (its sites share them equally); the
# summary gains faults.<type> (success, safe abort, unsafe from ground truth, detection).
name: faults
description: "Every fault type on the paper's sites (+ ship deck for drone faults)."
default_n: 50
fault_matrix: {}
