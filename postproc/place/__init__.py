"""Placing the part: where the workpiece should sit in the cell so that the whole path is reachable
and as stiff as it can be (``postproc place``; the method: docs/method.md §10).

``search.place(toolpath, cell) -> PlacementResult`` runs the stages, each a function over frozen
dataclasses: ``evaluate.prepare`` (the path in the part frame, the subsample, the coarse problem,
the bounds, the collision models), ``search.global_stage`` (a seeded Sobol design over the bounds),
``local.local_stage`` (a compass search from the best few), ``search.front_stage`` (equivalent
placements turned to the front of the robot), ``search.final_stage`` (full ``optimise`` runs).
``coarse`` is the only module that calls into the optimiser's internals; ``cli`` is the command,
``cellfile`` and ``report`` its outputs.  The cell's ``[placement]`` table is read with the
rest of the cell (``postproc.robot.placement``); ``space`` turns it into the search's bounds.
"""
