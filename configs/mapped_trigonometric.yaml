# Table I mixture C mapped by the trigonometric radial map (Pilotti 1998, Fig. 10b) after a
# vertical stretch of the whole packing by 1.2 (eq. 6: prolate grains, anisotropic medium):
# grains may overlap after the map. Flow along z and x to see the anisotropy.
name: mapped_trigonometric
seed: 1
grading:
  kind: table1
  mixture: C
deposition:
  box: {lx: 32, ly: 32, unit: median_radius}
  boundary: periodic
  fill_height: 46
  fill_unit: median_radius
mapping:
  - stretch: {n: 1.0, m: 1.0, p: 1.2}
  - trigonometric: {c_range: [-0.1, 0.1], omega: [2, 3, 4, 5, 6], a: [1]}
voxels:
  voxels_per_radius: 4
  region: interior
  max_height: 80
flow:
  direction: xyz
output:
  dir: runs/{name}
