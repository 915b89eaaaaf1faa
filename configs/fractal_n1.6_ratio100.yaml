# Fractal grading with Rmax/rmin = 100: the range of real sediments (DallaGiovanna & Vitali
# 1996) that Pilotti (1998) could not reach for lack of memory.
name: fractal_n1.6_ratio100
seed: 1
grading:
  kind: fractal
  r_min: 1.0e-5
  r_max: 1.0e-3
  n: 1.6
deposition:
  box: {lx: 0.006, ly: 0.006}
  boundary: periodic
  n_grains: 1000000
output:
  dir: runs/{name}
