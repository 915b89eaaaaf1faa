# Table I mixture D with every grain inflated by 1.15 about its centre, to mimic pressure
# solution (Pilotti 1998, Fig. 10a): porosity ~0.15, some pores isolated.
name: inflated
seed: 1
grading:
  kind: table1
  mixture: D
deposition:
  box: {lx: 32, ly: 32, unit: median_radius}
  boundary: periodic
  fill_height: 46
  fill_unit: median_radius
mapping:
  - inflate: {factor: 1.15}
voxels:
  voxels_per_radius: 4
  region: interior
  max_height: 80
flow:
  direction: z
output:
  dir: runs/{name}
