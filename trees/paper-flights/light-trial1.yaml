# light trial 1 (light/trial1): the script's constants reproduce all 28 decisions
# (how: trees/paper-flights/README.md)
window: 10
obst_threshold: 0.5
