# Table I of Pilotti (1998): mixtures A-F (Dexter & Tanner 1972), 4 realisations each, end to
# end (packing, voxels, LBM permeability along z). 24 realisations; one realisation of mixture D
# takes ~1 min 45 s on one core (docs/pipeline.md), so ~45 min on 2 cores, ~6 min on 16.
#   pipeline sweep configs/studies/table1_mixtures.yaml [--workers N | --scheduler tcp://HOST:PORT]
name: table1_mixtures
base: ../mixtureA.yaml        # relative to this file; the mixture is the varied key
vary:
  grid:
    grading.mixture: [A, B, C, D, E, F]
seeds: 4                      # seeds 1, 2, 3, 4 (counted from the base seed)
until: flow
output: runs/studies/{name}
