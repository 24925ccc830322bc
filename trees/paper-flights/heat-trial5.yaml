# heat trial 5 (temp/controller/trial5): the script's constants reproduce all 17 decisions
# (how: trees/paper-flights/README.md)
window: 30
obst_threshold: 0.35
settle_time: 3.0
