"""Permeability-versus-grading studies, by stage: :mod:`.spec` (study files), :mod:`.execute`
(Dask), :mod:`.tables`, :mod:`.plots`; ``sedflow.pipeline.sweep`` re-exports every name."""
