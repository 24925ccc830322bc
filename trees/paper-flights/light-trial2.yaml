# light trial 2 (light/trial2): the script's constants reproduce all 119 decisions; only window 10 and 490-500 mm do
# (how: trees/paper-flights/README.md)
window: 10
obst_threshold: 0.5
