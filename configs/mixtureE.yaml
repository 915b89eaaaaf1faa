# Table I mixture E of Pilotti (1998) (Dexter & Tanner 1972), in a periodic box.
# Box 24 median radii wide (12 median diameters; periodic lateral boundaries, so no wall
# effect), enough grains for a bed ~3x as high as wide.
name: mixtureE
seed: 1
grading:
  kind: table1
  mixture: E
deposition:
  box: {lx: 24, ly: 24, unit: median_radius}
  boundary: periodic
  n_grains: 40000
voxels:
  voxels_per_radius: 6      # of the median radius
  region: interior          # 5 median diameters from floor and free top
  max_size: 160             # cap per axis (memory/time of the flow stage)
flow:
  direction: z
  tau: 1.0
output:
  dir: runs/{name}
