"""Studies: ``python -m pih_drake.study`` runs the paper's online learning and its companions.

See ``docs/study.md``. Modules: ``config`` (the typed study config), ``rundir`` (crash-safe run
directories), ``runner`` (the resumable loops), ``executors`` (local processes, Dask),
``simulators`` (drake and surrogate backends), ``finish``/``plots`` (tables, figures,
report), ``replay`` and ``exporting``.
"""
