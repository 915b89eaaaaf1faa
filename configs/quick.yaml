# Tiny end-to-end run for tests and a first try (seconds after compilation).
name: quick
seed: 1
grading:
  kind: lognormal
  median: 1.0e-3    # m
  sigma: 0.2
  r_min: 0.6e-3
  r_max: 1.6e-3
deposition:
  box: {lx: 10, ly: 10, unit: median_radius}
  boundary: periodic
  fill_height: 34
  fill_unit: median_radius
  progress: false
voxels:
  voxels_per_radius: 3
  region: interior
  max_height: 30
flow:
  direction: z
  tol: 1.0e-5
  progress: false
output:
  dir: runs/{name}
