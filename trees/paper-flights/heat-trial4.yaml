# heat trial 4 (temp/controller/trial4): the script's constants reproduce all 13 decisions
# (how: trees/paper-flights/README.md)
window: 30
obst_threshold: 0.35
settle_time: 3.0
