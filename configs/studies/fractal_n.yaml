# Fractal (Turcotte) gradings, Pilotti (1998) eq. (9), n in {0.5 ... 3} at Rmax/rmin = 10,
# 4 realisations per n. The voxel size is fixed in metres (2.5 voxels across the smallest
# radius) so every point has the same resolution; the box is in metres so that it holds the
# largest grains (6 Rmax wide).
name: fractal_n
config:
  name: fractal
  seed: 1
  grading:
    kind: fractal
    r_min: 1.0e-4             # m
    r_max: 1.0e-3             # m: Rmax/rmin = 10
    n: 1.6                    # varied below
  deposition:
    box: {lx: 6.0e-3, ly: 6.0e-3, unit: m}
    boundary: periodic
    fill_height: 1.0e-2       # m: the interior plug (5 median diameters off floor and top)
    fill_unit: m              #    is then >= 60 voxels (2.4 mm) high for every n
  voxels:
    voxel_size: 4.0e-5        # m: 2.5 voxels across r_min, 150 voxels across the box
    region: interior
    max_height: 60            # voxels along z (2.4 mm)
  flow:
    direction: z
    tol: 1.0e-6
vary:
  grid:
    grading.n: [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
seeds: 4
until: flow
output: runs/studies/{name}
