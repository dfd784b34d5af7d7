"""The report's section on margins and the uncertainty set (docs/robustness.md): per pass
that has them, the cutting-force factor, the clamp-drop factor, the most sensitive input and
whether the answer holds over an uncertainty set, with its worst case."""

from __future__ import annotations

import html

import h5py
import numpy as np

from clampopt.study.margins import STEP


def _s(ds) -> str:
    v = ds[()]
    return v.decode() if isinstance(v, bytes) else str(v)


def margins_section(pass_files, table) -> tuple[str, dict[str, str], list[str]]:
    """(html, data keys, warnings); empty html when no pass carries margins or a set.
    ``table(headers, rows, keys)``: the report's table builder."""
    rows, keys, warn = [], [], []
    for pf in pass_files:
        with h5py.File(pf.paths["optimize"], "r") as f:
            o = f["optimize"]
            m, r = o.get("margins"), o.get("robust")
            if m is None and r is None:
                continue
            k = pf.pass_index
            cut = drop = sens = "—"
            if m is not None:
                capped = bool(m["cutting_force_capped"][()])
                cut = ("≥ " if capped else "") + f"{float(m['cutting_force_factor'][()]):.3f}"
                drop = f"{float(m['clamp_drop_factor'][()]):.3f}"
                if "sensitivity" in m:
                    names = [n.decode() if isinstance(n, bytes) else str(n) for n in m["sensitivity_inputs"][()]]
                    vals = np.asarray(m["sensitivity"][()], float)
                    i = int(np.argmax(np.abs(vals)))
                    sens = (f"{names[i]} {vals[i]:+.2f}" if np.isfinite(vals[i])
                            else f"{names[i]}: +{100 * STEP:g} % holds at no force")
            over = worst = "—"
            if r is not None:
                verified = bool(r["verified"][()])
                over = f"holds ({len(r['scenarios'][()])} scenarios)" if verified else "NOT verified"
                worst = _s(r["worst_scenario_text"])
                if not verified:
                    warn.append(f"pass {k}: the answer is not verified over the uncertainty set: {_s(r['message'])}")
        rows.append([str(k), cut, drop, sens, over, worst])
        keys.append([None, f"pass-{k}-cutting-factor", f"pass-{k}-drop-factor", f"pass-{k}-sensitive",
                     f"pass-{k}-over-set", None])
    if not rows:
        return "", {}, []
    data = {key: v for kr, vr in zip(keys, rows) for key, v in zip(kr, vr) if key}
    text = ("<h2>Margins and uncertain inputs</h2><p>How far each answer is from failing under its deciding "
            "criterion on the nominal inputs (the cutting force may grow by the cutting-force factor, the clamp "
            "forces may drop to the clamp-drop factor), the input it is most sensitive to (% of ‖F‖ per % of the "
            "input), and, with an uncertainty set, whether it holds over the set and the worst case found "
            "(docs/robustness.md).</p>"
            + table(["pass", "cutting-force factor", "clamp-drop factor", "most sensitive input",
                     "over the uncertainty set", "worst case"], rows, keys))
    return text, data, [html.unescape(w) for w in warn]
