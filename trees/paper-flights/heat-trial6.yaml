# heat trial 6 (temp/controller/trial6): the script's constants reproduce all 45 decisions
# (how: trees/paper-flights/README.md)
window: 30
obst_threshold: 0.35
settle_time: 3.0
