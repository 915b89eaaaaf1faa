"""Permeability-versus-grading studies on dask.distributed (``pipeline sweep``).

A *study* is a base run configuration, the configuration keys to vary (a grid, an explicit
list of points, or both) and the seeds (realisations) per point. Every realisation is one
task that runs the whole pipeline (:func:`sedflow.pipeline.run.run`) in its own folder of the
study folder, so the content-hashed stage cache makes a second invocation free::

    runs/studies/<name>/
      study.json                      the resolved study (base configuration, points, seeds)
      <point-id>/seed-<s>/            packing-*.h5, voxels-*.h5, flow-*.h5, summary.json,
                                      result.json (the realisation's row of the table)
      results.csv, results.parquet    one row per realisation
      aggregate.csv, aggregate.parquet  mean, std, count per point
      plots/k_vs_porosity.png, plots/k_vs_<key>.png

The study file format is documented in ``docs/studies.md``; the example studies are in
``configs/studies/``. Python use::

    from sedflow.pipeline.sweep import load_study, run_study
    study = load_study("configs/studies/tiny.yaml")
    res = run_study(study, workers=2)
    res.table            # pandas.DataFrame, one row per realisation
"""

from __future__ import annotations

from .study.execute import (  # noqa: F401
    StudyResult,
    _compute,
    _dashboard,
    _finished_stages,
    _no_log,
    _plain,
    cores,
    local_cluster,
    metrics_from_summary,
    read_result,
    realise,
    run_study,
    write_json,
)
from .study.keys import (  # noqa: F401
    NOT_VARIED,
    _did_you_mean,
    _get_path,
    _set_path,
    _strip,
    check_key_path,
)
from .study.plots import (  # noqa: F401
    _point_label,
    plot_study,
)

# the study package, split by stage of a study; every name stays importable here
from .study.spec import (  # noqa: F401
    AGGREGATED,
    METRICS,
    RESULT_FILE,
    RESULT_VERSION,
    STUDY_KEYS,
    TAIL,
    UNTIL,
    VARY_KEYS,
    Realisation,
    Study,
    StudyError,
    _base_config,
    _expected_hash,
    _points,
    _quiet,
    _seeds,
    load_study,
    parse_study,
    point_id,
)
from .study.tables import (  # noqa: F401
    _identity,
    _uniform,
    aggregate_table,
    columns,
    kozeny_carman,
    results_table,
    write_tables,
)
