"""Studies: ``python -m pih_drake.study`` runs the paper's online learning and its companions.

See ``docs/study.md``. Modules: ``config`` (the typed study config), ``rundir`` (crash-safe run
directories), ``runner`` (the resumable loops), ``executors`` (local processes, Dask),
``simulators`` (the drake and surrogate backends), ``summary`` (what a run chose: candidates,
re-sampling, chosen set, bad points), ``provenance`` (which code and physics made a run),
``finish``/``report``/``plots`` (tables, figures, report), ``replay`` and ``export_run`` (a
run's chosen set exported for the robot through ``pih_drake.robot.export``).
"""
