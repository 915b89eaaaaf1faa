# Fractal (Turcotte) grading, Pilotti (1998) eq. (9): n = 1, Rmax/rmin = 10 (Table III
# conditions), end to end. Periodic box 6 Rmax wide, filled to 12 Rmax; flow on the interior
# plug at a fixed voxel size (40 um = rmin / 2.5) so that all six n share one resolution.
name: fractal_n1
seed: 1
grading:
  kind: fractal
  r_min: 1.0e-4
  r_max: 1.0e-3
  n: 1
deposition:
  box: {lx: 0.006, ly: 0.006}
  boundary: periodic
  fill_height: 0.012
voxels:
  voxel_size: 4.0e-5
  region: interior
  max_height: 96
flow:
  direction: z
output:
  dir: runs/{name}
