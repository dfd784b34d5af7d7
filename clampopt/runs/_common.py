"""Helpers shared by the run modules: option errors, registry choices, defaults of a case."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clampopt.model.case import Case
from clampopt.registry import Registry, UnknownChoiceError


class OptionError(ValueError):
    """A bad option of a run; the message names the option, the value and what is allowed."""


class OptionChoiceError(UnknownChoiceError, OptionError):
    """An unknown registry name given for ``option``."""


def choice(registry: Registry, value: str, option: str) -> str:
    """``value`` checked against ``registry`` (aliases allowed); returns the registered name.

    Raises :class:`OptionChoiceError` (an :class:`UnknownChoiceError` and :class:`OptionError`) whose
    message reads ``<option> 'value': use one of a, b``.
    """
    try:
        return registry.canonical(value)
    except UnknownChoiceError as exc:
        raise OptionChoiceError(option, value, exc.names) from None


def resolve_pass(case: Case, which: int | str) -> int:
    """``'first'``, ``'last'`` or a 1-based number -> pass index (:class:`OptionError`)."""
    try:
        return case.resolve_pass(which)
    except ValueError as exc:  # the library names the field ('pass ...'), the CLI its option
        raise OptionError(f"--{exc}") from None


def clamp_forces(case: Case, clamp_forces_n=None) -> np.ndarray:
    """The clamp forces in N as an array; ``None``: the configuration's nominal forces."""
    if clamp_forces_n is None:
        return case.fixture.nominal_clamp_forces_n.copy()
    forces = np.asarray(clamp_forces_n, dtype=float)
    n = case.fixture.n_clamps
    if forces.shape != (n,) or np.any(~np.isfinite(forces)) or np.any(forces <= 0):
        raise OptionError(f"clamp forces {forces.tolist()}: expected {n} positive forces in N "
                          f"(clamps {', '.join(case.fixture.clamp_names)})")
    return forces


def workpiece_model(case: Case, model: str | None) -> str:
    """The workpiece model (``None``: the configuration's), checked against the registry."""
    from clampopt.registry import WORKPIECE_MODELS

    return choice(WORKPIECE_MODELS, model or case.workpiece_model, "--model")


def plot_base(path: str | Path, default_name: str) -> Path:
    """The result-file path the plots are named after: ``path`` itself, or
    ``path/default_name`` when ``path`` is an existing folder."""
    p = Path(path)
    return p / default_name if p.is_dir() else p


def plot_path(base: Path, command: str, name: str) -> Path:
    """Where the plot ``name`` (its name next to the command's default result file
    ``<command>.h5``) of the result file ``base`` goes: the one rule for every command's
    ``-o``. Next to the default result file the plot keeps its name; next to any other
    ``NAME.h5`` the command's name in the plot's name becomes ``NAME`` (``static.png`` ->
    ``NAME.png``, ``modal_participation.png`` -> ``NAME_participation.png``) and a name without
    it is prefixed (``cutting_force.png`` -> ``NAME_cutting_force.png``), so two result files in
    one folder never share a plot."""
    base = Path(base)
    if base.stem == command:
        return base.with_name(name)
    if name == f"{command}.png":
        return base.with_suffix(".png")
    if name.startswith(command + "_"):
        return base.with_name(base.stem + name[len(command):])
    return base.with_name(f"{base.stem}_{name}")


def forces_text(forces, fmt: str = ".0f") -> str:
    """``'6830, 4330'`` for plot titles."""
    return ", ".join(f"{v:{fmt}}" for v in forces)


#: limiting "contacts" that are not contacts: the verdict names the check alone
NOT_A_CONTACT = ("restraint", "workpiece", "cutter-workpiece", "static equilibrium")
CHECK_WORDS = {"slip": "local slip"}  # how a deciding check reads in a verdict line


def limiting_text(check: str, contact: str) -> str:
    """'lift-off at L2', 'restraint (whole fixture)', 'nonlinear drift (workpiece)'."""
    check = CHECK_WORDS.get(check, check)
    if contact == "restraint":
        return f"{check} (the fixture as a whole)"
    if contact in NOT_A_CONTACT:
        return f"{check} ({contact})"
    return f"{check} at {contact}"


def verdict_text(margins) -> str:
    """'STABLE (nonlinear criterion); limiting: nonlinear separation margin at L2, utilisation
    0.999': the verdict in words, for tables and plot titles."""
    word = "STABLE" if margins.stable else "UNSTABLE"
    text = (f"{word} ({margins.criterion} criterion); limiting: "
            f"{limiting_text(margins.limiting_check, margins.limiting_contact)}, utilisation {margins.utilization:.3f}")
    rho = getattr(margins, "chatter_spectral_radius", float("nan"))
    if getattr(margins, "chatter_stable", None) is not None and margins.limiting_check != "chatter":
        text += f"; chatter rho {rho:.3f}" + ("" if getattr(margins, "chatter_decides", True) else " (not deciding)")
    return text


def headline(case: Case, pass_index: int | None, what: str, clamp_forces_n=None, criterion: str | None = None) -> str:
    """Plot title: 'pocket, pass 1 (level 1, stripe 1): <what>; clamps C1 6830 N, C2 4330 N;
    nonlinear criterion'."""
    parts = [case.stem]
    if pass_index:
        parts[0] += f", pass {pass_index} ({case.workpiece.tool_path.pass_label(pass_index)})"
    text = f"{parts[0]}: {what}"
    if clamp_forces_n is not None:
        text += "; clamps " + ", ".join(f"{n} {f:.0f} N" for n, f in zip(case.fixture.clamp_names, clamp_forces_n))
    if criterion:
        text += f"; {criterion} criterion"
    return text
