# Fractal (Turcotte) grading, Pilotti (1998) eq. (9), n = 1.6, Rmax/rmin = 10 (Fig. 3c).
name: fractal_n1.6_ratio10
seed: 1
grading:
  kind: fractal
  r_min: 1.0e-4
  r_max: 1.0e-3
  n: 1.6
deposition:
  box: {lx: 0.006, ly: 0.006}
  boundary: periodic
  n_grains: 200000
output:
  dir: runs/{name}
