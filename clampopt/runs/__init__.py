"""One library call per CLI command, each returning a result object that writes and plots itself.

=============  =============================================  ==================
command        call                                           result
=============  =============================================  ==================
``static``     :func:`clampopt.runs.static.run_static`         :class:`StaticRun`
``modal``      :func:`clampopt.runs.modal.run_modal`           :class:`ModalRun`
``simulate``   :func:`clampopt.runs.simulate.run_simulate`     :class:`SimulateRun`
``stability``  :func:`clampopt.runs.stability.run_stability`   :class:`StabilityRun`
``optimize``   :func:`clampopt.runs.optimize.run_optimize`     :class:`OptimizeRun`
               (:func:`~clampopt.runs.optimize.run_optimize_passes` for several passes)
``schedule``   :func:`clampopt.runs.schedule.run_schedule`     :class:`ScheduleRun`
``toolpath``   :func:`clampopt.runs.toolpath.run_toolpath`     :class:`ToolpathRun`
               (:func:`~clampopt.runs.toolpath.export_gcode`: the stripes as G-code)
=============  =============================================  ==================

Each call takes a loaded :class:`~clampopt.model.case.Case` and plain arguments (pass index
or ``'first'``/``'last'``, clamp forces in N, options); bad options raise
:class:`~clampopt.runs._common.OptionError` (a ``ValueError`` naming the option), a fixture
that cannot hold the workpiece statically raises
:class:`~clampopt.model.statics.StaticInfeasibleError`. Every result has
``default_path(results_dir)``, ``write(path)`` (the HDF5 layout of ``clampopt.io.results``)
and ``plot(path)`` (the PNGs next to the result file, or in a folder). ``clampopt.api``
re-exports all of them.
"""
