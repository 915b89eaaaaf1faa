# Tiny study for the tests and a first try: 2 points x 2 seeds of quick.yaml (seconds each).
name: tiny
base: ../quick.yaml          # relative to this file
vary:
  grid:
    grading.sigma: [0.15, 0.25]
seeds: 2                     # seeds 1, 2 (counted from the base seed)
until: flow
output: runs/studies/{name}
