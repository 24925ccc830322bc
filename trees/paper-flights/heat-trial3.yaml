# heat trial 3 (temp/controller/trial3): window 8-10 and 350-390 mm reproduce all 51 decisions; 10 is the window the team's notes say trials 1 and 3 were flown with
# (how: trees/paper-flights/README.md)
window: 10
obst_threshold: 0.35
settle_time: 3.0
