# Tiny end-to-end run for tests and a first try (a few seconds after compilation).
name: quick
seed: 1
grading:
  kind: lognormal
  median: 1.0e-3    # m
  sigma: 0.2
deposition:
  box: {lx: 12, ly: 12, unit: median_radius}
  boundary: periodic
  n_grains: 2500
voxels:
  voxels_per_radius: 4
  region: interior
flow:
  direction: z
  tol: 1.0e-5
output:
  dir: runs/{name}
