"""Synthetic tap tests of known modes (docs/measured.md, *Example data*): the receptance of
real modes, measured as an impact test is: a hammer pulse with a double hit (a second,
weaker impact ``tau`` later, whose spectrum ``1 + a exp(-j w tau)`` nearly vanishes at
``(2k + 1) / (2 tau)``), noise on the force and response channels, and the H1 estimate
``X F* / |F|^2`` averaged over a few hits. Seeded: the same files every time.

``python -m clampopt.frf.synthetic DIR`` writes the examples ``DIR/tool-x.uff`` (UFF 58,
accelerance in g/N, ASCII), ``DIR/tool-y.frf`` (CutPro-style text, receptance in m/N) and
``DIR/slot-forces.csv`` (mean forces of slot cuts at five feeds per tooth, twice each, from
the pocket's cutting coefficients with 5 N of dynamometer noise)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from clampopt.frf.data import G_M_PER_S2, from_receptance

#: the examples' modes: (natural frequency Hz, stiffness N/m, damping ratio)
EXAMPLE_MODES = {
    "x": ((1180.0, 4.8e7, 0.045), (2950.0, 2.1e8, 0.030)),
    "y": ((1230.0, 5.3e7, 0.050), (3100.0, 2.4e8, 0.028)),
}
SEED = 20261224


def receptance(frequency_hz, modes) -> np.ndarray:
    """``sum_r 1 / (k_r (1 - (f/f_r)^2 + 2 j zeta_r f/f_r))`` (m/N)."""
    f = np.asarray(frequency_hz, float)
    return sum(1.0 / (k * (1 - (f / fn) ** 2 + 2j * z * f / fn)) for fn, k, z in modes)


def tap_test(modes, f_max_hz: float = 5000.0, df_hz: float = 2.5, hits: int = 5, noise: float = 0.03,
             double_hit: tuple[float, float] = (0.5, 1.3e-3), seed: int = SEED) -> tuple[np.ndarray, np.ndarray]:
    """(frequency Hz, H1 receptance m/N) of an averaged impact test of ``modes``: each hit a
    half-sine pulse of 0.15 ms with its double hit, force noise and response noise of
    ``noise`` times each channel's RMS."""
    rng = np.random.default_rng(seed)
    f = np.arange(0.0, f_max_hz + df_hz / 2, df_hz)
    w = 2 * np.pi * f
    h = receptance(f, modes)
    t_p = 0.15e-3
    den = 1 - (w * t_p / np.pi) ** 2  # the half-sine's spectrum, |cos(w t/2) / (1 - (w t / pi)^2)|
    pulse = np.where(np.abs(den) > 1e-9, np.abs(np.cos(w * t_p / 2) / np.where(den == 0, 1, den)), np.pi / 4)
    a, tau = double_hit
    sxf, sff = np.zeros_like(f, complex), np.zeros_like(f)
    for _ in range(hits):
        force = 100.0 * pulse * (1 + a * np.exp(-1j * w * tau)) * np.exp(-1j * w * rng.uniform(0, 1e-4))
        x = h * force
        nf = noise * np.sqrt(np.mean(np.abs(force) ** 2)) * (rng.normal(size=f.size) + 1j * rng.normal(size=f.size))
        nx = noise * np.sqrt(np.mean(np.abs(x) ** 2)) * (rng.normal(size=f.size) + 1j * rng.normal(size=f.size))
        fm, xm = force + nf / np.sqrt(2), x + nx / np.sqrt(2)
        sxf += xm * np.conj(fm)
        sff += np.abs(fm) ** 2
    return f, sxf / sff


def write_uff(path, frequency_hz, values, units_num: str, direction: int, label: str, binary: bool = False) -> None:
    """One UFF 58 dataset (FRF; ``binary``: 58b) through pyuff's writer: ``values`` in
    ``units_num`` per newton, response and reference at node 1 in ``direction`` (1 x, 2 y, 3 z)."""
    import pyuff

    spec = {"m": 8, "m/s": 11, "g": 12, "m/s^2": 12}[units_num]
    f = np.asarray(frequency_hz, float)
    ds = pyuff.prepare_58(binary=int(binary), id1=label, id2="clampopt synthetic tap test", id3="", id4="", id5="",
                          func_type=4, ver_num=0, load_case_id=0, rsp_ent_name="tool", rsp_node=1,
                          rsp_dir=direction, ref_ent_name="tool", ref_node=1, ref_dir=direction, ord_data_type=5,
                          num_pts=len(f), abscissa_spacing=1, abscissa_min=float(f[0]),
                          abscissa_inc=float(f[1] - f[0]), z_axis_value=0.0, abscissa_spec_data_type=18,
                          abscissa_len_unit_exp=0, abscissa_force_unit_exp=0, abscissa_temp_unit_exp=0,
                          abscissa_axis_units_lab="Hz", ordinate_spec_data_type=spec, ordinate_len_unit_exp=1,
                          ordinate_force_unit_exp=0, ordinate_temp_unit_exp=0, ordinate_axis_units_lab=units_num,
                          orddenom_spec_data_type=13, orddenom_len_unit_exp=0, orddenom_force_unit_exp=1,
                          orddenom_temp_unit_exp=0, orddenom_axis_units_lab="N", z_axis_spec_data_type=0,
                          z_axis_len_unit_exp=0, z_axis_force_unit_exp=0, z_axis_temp_unit_exp=0,
                          z_axis_axis_units_lab="", data=np.asarray(values, complex), x=f)
    Path(path).unlink(missing_ok=True)
    pyuff.UFF(str(path)).write_sets(ds, mode="add")


def write_text(path, frequency_hz, receptance_m_per_n, direction: str) -> None:
    """CutPro-style text: a header, then ``Freq Hz  Real m/N  Imag m/N`` a line."""
    lines = [f"# clampopt synthetic tap test, tool tip, direction {direction}",
             "Freq Hz\tReal m/N\tImag m/N"]
    lines += [f"{fi:.4f}\t{h.real:.8e}\t{h.imag:.8e}" for fi, h in zip(frequency_hz, receptance_m_per_n)]
    Path(path).write_text("\n".join(lines) + "\n")


#: the examples' cutting coefficients (SI: Pa, N/m; the pocket's Al 7075 survey values) and slot test
EXAMPLE_COEFFICIENTS = dict(k_tc=767e6, k_rc=168.8e6, k_ac=222e6, k_te=27.7e3, k_re=26.6e3, k_ae=0.7e3)
EXAMPLE_SLOT = dict(flutes=4, diameter_mm=25.0, axial_depth_mm=3.0)


def dynamometer_forces(coefficients: dict, flutes: int, diameter_mm: float, axial_depth_mm: float,
                       feeds_mm, radial_depth_mm: float | None = None, down: bool = True, noise_n: float = 5.0,
                       repeats: int = 2, seed: int = SEED, angles: int = 720) -> np.ndarray:
    """(n, 4) rows ``feed_per_tooth_mm, fx_n, fy_n, fz_n``: the time average over a tooth
    period of the instantaneous force on the tool (``tool_force_reference`` at ``angles``
    angles: a force jump at the arc ends costs O(1/angles) of the mean), each
    feed cut ``repeats`` times with a dynamometer noise of ``noise_n`` (N, normal) on each mean."""
    from clampopt.kernels.cutting import ToolParams, tool_force_reference
    from clampopt.model.cutting import engagement_angles

    rng = np.random.default_rng(seed)
    d = diameter_mm * 1e-3
    arcs = np.array([engagement_angles((radial_depth_mm or diameter_mm) * 1e-3, d, down)])
    phi = np.linspace(0.0, 2 * np.pi / flutes, int(angles), endpoint=False)
    rows = []
    for c in feeds_mm:
        tool = ToolParams(c * 1e-3, flutes, np.array([axial_depth_mm * 1e-3]), np.zeros(1), arcs, np.zeros(flutes),
                          coefficients["k_tc"], coefficients["k_rc"], coefficients["k_ac"], coefficients["k_te"],
                          coefficients["k_re"], coefficients["k_ae"], True)
        mean = tool_force_reference(tool, phi).mean(axis=0)
        for _ in range(repeats):
            rows.append([c, *(mean + rng.normal(0.0, noise_n, 3))])
    return np.array(rows)


def write_forces(path, rows) -> None:
    """The CSV ``clampopt fit-coefficients`` reads."""
    lines = ["feed_per_tooth_mm,fx_n,fy_n,fz_n"] + [",".join(f"{v:.6g}" for v in r) for r in rows]
    Path(path).write_text("\n".join(lines) + "\n")


def write_examples(folder) -> list[Path]:
    """The examples (module docstring): x as accelerance in g/N (UFF), y as receptance (text)."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    f, hx = tap_test(EXAMPLE_MODES["x"], seed=SEED)
    ax_g = from_receptance(f, hx, "accelerance") / G_M_PER_S2
    write_uff(out / "tool-x.uff", f[1:], ax_g[1:], "g", 1, "tool tip x/x")  # no 0 Hz line in an accelerance
    f, hy = tap_test(EXAMPLE_MODES["y"], seed=SEED + 1)
    write_text(out / "tool-y.frf", f[1:], hy[1:], "y")
    rows = dynamometer_forces(EXAMPLE_COEFFICIENTS, feeds_mm=(0.05, 0.1, 0.15, 0.2, 0.25), **EXAMPLE_SLOT)
    write_forces(out / "slot-forces.csv", rows)
    return [out / "tool-x.uff", out / "tool-y.frf", out / "slot-forces.csv"]


if __name__ == "__main__":
    for p in write_examples(sys.argv[1] if len(sys.argv) > 1 else "configs/measured"):
        print(f"wrote {p}")
