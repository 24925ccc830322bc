# heat trial 1 (temp/controller/trial1): only window 10, with a threshold of 450-520 mm, reproduces all 94 decisions (500 mm: the light script's value); runs are followed by the next decision after 1.00 s: no 3 s wait (the seed-data README: it skipped the settle stop)
# (how: trees/paper-flights/README.md)
window: 10
obst_threshold: 0.5
settle_time: 0.0
