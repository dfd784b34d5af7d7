"""Workpiece models (registry :data:`clampopt.registry.WORKPIECE_MODELS`): the seam between a
workpiece model and the checks is :meth:`pass_setup`, the clamp-force independent set-up of a
pass in the model's generalised coordinates (:class:`clampopt.model.response.PassSetup`).

``rigid``: the 6-DOF rigid body on its contact springs (docs/model.md Section 4), with the
workpiece's local compliance ``k_w`` in series. ``flexible``: the hexahedral finite-element
workpiece on the same contact springs, reduced for the decision (``clampopt.fe.decision``,
docs/model.md 4.5); the mesh carries the workpiece's compliance (no ``k_w``).
"""

from __future__ import annotations

from clampopt.registry import WORKPIECE_MODELS


@WORKPIECE_MODELS.register("rigid", "rigid body on the contact springs (6 DOF)")
class Rigid:
    name = "rigid"

    @staticmethod
    def pass_setup(case, pass_index: int, **options):
        from clampopt.model.response import pass_setup

        return pass_setup(case, pass_index, **options)


@WORKPIECE_MODELS.register("flexible", "hexahedral finite elements on the contact springs")
class Flexible:
    name = "flexible"

    @staticmethod
    def pass_setup(case, pass_index: int, **options):
        from clampopt.fe.decision import flexible_pass_setup

        return flexible_pass_setup(case, pass_index, **options)


def decision_setup(case, pass_index: int, **options):
    """The pass set-up of the checks for ``case``'s workpiece model."""
    return WORKPIECE_MODELS.get(case.workpiece_model).pass_setup(case, pass_index, **options)
