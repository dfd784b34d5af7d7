"""``report``: one self-contained HTML file for a fixture design review, written from the
HDF5 result files alone (so it can be made on another machine than the one that computed them).

It reads the study folder ``<results>/<stem>/``: every ``pass-<k>/optimize.h5`` of the passes
asked for, ``schedule.h5`` and ``modal_sweep.h5`` when present, and any ``static.h5``,
``stability.h5``, ``modal.h5`` and ``simulate.h5`` next to the optimize results. Every figure is
redrawn from the arrays in those files with :mod:`clampopt.io.plots` and embedded as a base64
``data:`` URI; the page needs no network and runs one small inline script that marks the page
rendered once every image has decoded (the browser test reads it).
"""

from __future__ import annotations

import base64
import html
import tempfile
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import h5py
import numpy as np
import yaml

from clampopt import __version__
from clampopt.io import plots
from clampopt.io.atomic import atomic_path
from clampopt.registry import CRITERIA
from clampopt.runs._common import OptionError, limiting_text
from clampopt.runs.report_margins import margins_section

PASS_FILES = ("optimize", "static", "stability", "modal", "simulate")


def _s(ds) -> str:
    v = ds[()]
    return v.decode() if isinstance(v, bytes) else str(v)


def _a(ds) -> np.ndarray:
    return np.asarray(ds[()])


@dataclass
class PassFiles:
    """The result files found for one pass."""

    pass_index: int
    paths: dict = field(default_factory=dict)  # command -> Path


@dataclass(frozen=True)
class ReportRun:
    """The report of a study folder: its HTML text and what it was made from."""

    study_dir: Path
    html: str
    sources: tuple  # the HDF5 files read
    key_numbers: dict  # data-key -> value shown (what the browser test compares)

    def default_path(self) -> Path:
        return self.study_dir / "report.html"

    def write(self, path: str | Path) -> Path:
        with atomic_path(path, suffix=".html.tmp") as tmp:
            Path(tmp).write_text(self.html, encoding="utf-8")
        return Path(path)


def find_pass_files(study_dir: Path, passes: list[int] | None = None) -> list[PassFiles]:
    """Every ``pass-<k>`` folder of ``study_dir`` (only ``passes`` when given) with its files."""
    out = []
    for d in sorted(study_dir.glob("pass-[0-9]*")):
        try:
            k = int(d.name.split("-", 1)[1])
        except ValueError:
            continue
        if passes is not None and k not in passes:
            continue
        pf = PassFiles(k, {c: d / f"{c}.h5" for c in PASS_FILES if (d / f"{c}.h5").exists()})
        if pf.paths:
            out.append(pf)
    return out


class _Figures:
    """Draws figures into a temporary folder and returns them as ``<img>`` tags."""

    def __init__(self, folder: Path):
        self.folder, self.n = folder, 0

    def img(self, draw, alt: str) -> str:
        self.n += 1
        path = self.folder / f"fig{self.n}.png"
        draw(path)
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        return f'<figure><img alt="{html.escape(alt)}" src="data:image/png;base64,{data}"></figure>'


def _table(headers, rows, keys=None) -> str:
    """An HTML table; ``keys[r][c]`` (or None) becomes the cell's ``data-key``."""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in headers)
    body = []
    for r, row in enumerate(rows):
        cells = []
        for c, v in enumerate(row):
            key = keys[r][c] if keys is not None and keys[r] is not None else None
            attr = f' data-key="{html.escape(key)}"' if key else ""
            cells.append(f"<td{attr}>{html.escape(str(v))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _forces(values) -> str:
    return ", ".join(f"{v:.0f}" for v in values)


class _Margins:
    """The ``/stability`` group read back with the attribute names of
    :class:`clampopt.checks.stability.Margins` that the plots use."""

    def __init__(self, g):
        self.liftoff_m = _a(g["liftoff_m"])
        self.slip_n = _a(g["slip_n"])
        self.restraint_along_pass = _a(g["restraint_along_pass"])
        self.liftoff_ratio_along_pass = _a(g["liftoff_ratio_along_pass"]) if "liftoff_ratio_along_pass" in g else None
        self.criterion = _s(g["criterion"])
        self.stable = bool(g["stable"][()])
        self.limiting_check = _s(g["limiting_check"])
        self.limiting_contact = _s(g["limiting_contact"])
        self.utilization = float(g["utilization"][()])
        self.clamp_forces_n = _a(g["clamp_forces_n"])
        tool = _a(g["tool_position_m"])
        # older files have no front_m: the tool's travel from the pass start instead
        self.front_mm = _a(g["front_m"]) * 1e3 if "front_m" in g else np.linalg.norm(tool - tool[0], axis=1) * 1e3
        self.tool_position_m = tool

    @property
    def verdict(self) -> str:
        word = "STABLE" if self.stable else "UNSTABLE"
        return (f"{word} ({self.criterion} criterion); limiting: "
                f"{limiting_text(self.limiting_check, self.limiting_contact)}, utilisation {self.utilization:.3f}")


def _nonlinear_along(g, m: _Margins):
    if g is None:
        return None
    idx = _a(g["position_index"]).astype(int)
    return plots.NonlinearAlongPass(m.front_mm[idx], _a(g["min_normal_force_n"]), _a(g["stable_at"]).astype(bool))


def _config_summary(text: str) -> list[tuple[str, str]]:
    """A few lines of what the configuration describes (from ``config_yaml`` in the file)."""
    try:
        d = yaml.safe_load(text) or {}
    except yaml.YAMLError:
        return [("configuration", "(not readable)")]
    out = []

    def get(*keys):
        v = d
        for k in keys:
            if not isinstance(v, dict) or k not in v:
                return None
            v = v[k]
        return v

    for label, keys in (("description", ("description",)), ("workpiece model", ("workpiece", "model")),
                        ("workpiece block (mm)", ("workpiece", "block")),
                        ("workpiece material", ("workpiece", "material", "name")),
                        ("fixture material", ("fixture", "material", "name")),
                        ("friction coefficient", ("fixture", "friction_coefficient")),
                        ("tool diameter (mm)", ("tool", "diameter_mm")), ("flutes", ("tool", "flutes")),
                        ("spindle speed (rpm)", ("cutting", "spindle_speed_rpm")),
                        ("axial depth (mm)", ("cutting", "axial_depth_mm")),
                        ("feed rate (mm/s)", ("cutting", "feed_rate_mm_per_s")), ("milling", ("cutting", "milling")),
                        ("pocket (mm)", ("tool_path", "pocket")),
                        ("depth per level (mm)", ("tool_path", "depth_per_level_mm")),
                        ("radial step (mm)", ("tool_path", "radial_step_mm")),
                        ("criterion", ("analysis", "criterion")), ("contact yield", ("fixture", "contact_yield")),
                        ("nominal clamp forces (N)", ("fixture", "clamp_forces_n"))):
        v = get(*keys)
        if v is not None:
            out.append((label, yaml.safe_dump(v, default_flow_style=True, width=200).strip().removesuffix("...").strip()
                        if isinstance(v, (dict, list)) else str(v)))
    return out


CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;margin:2em auto;max-width:1200px;
color:#1f2328;line-height:1.45;padding:0 1em}
h1{font-size:1.6em;margin-bottom:0.2em}h2{border-bottom:1px solid #d0d7de;padding-bottom:0.2em;margin-top:1.8em}
table{border-collapse:collapse;margin:0.6em 0;font-size:0.9em}th,td{border:1px solid #d0d7de;padding:3px 8px;
text-align:right}th{background:#f6f8fa}td:first-child,th:first-child{text-align:left}
figure{margin:0.8em 0}img{max-width:100%;height:auto;border:1px solid #eee}
.ok{color:#1a7f37;font-weight:600}.bad{color:#b42318;font-weight:600}.warn{background:#fff8c5;border:1px solid
#d4a72c;padding:0.5em 1em;border-radius:6px}.meta td{text-align:left}details{margin:0.5em 0}
"""

SCRIPT = """
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var bad = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); });
  document.body.setAttribute('data-images', String(imgs.length));
  document.body.setAttribute('data-rendered', bad.length === 0 ? 'ok' : 'broken:' + bad.length);
});
"""


def run_report(study_dir: str | Path, passes: list[int] | None = None, figure_passes: int = 2) -> ReportRun:
    """The HTML report of ``study_dir`` (``<results>/<stem>``), for ``passes`` (default: every
    pass with results). Per-pass figures are drawn for the first and last pass reported
    (``figure_passes`` = 2) — tables cover them all. Raises :class:`OptionError` when the folder
    holds no result file."""
    study_dir = Path(study_dir)
    found = find_pass_files(study_dir, passes)
    schedule_path, sweep_path = study_dir / "schedule.h5", study_dir / "modal_sweep.h5"
    if not found and not schedule_path.exists() and not sweep_path.exists():
        raise OptionError(f"report: no result files under {study_dir} (run `clampopt optimize` and "
                          "`clampopt schedule` first)")
    sources = [p for pf in found for p in pf.paths.values()]
    sources += [p for p in (schedule_path, sweep_path) if p.exists()]
    keys: dict[str, str] = {}
    with tempfile.TemporaryDirectory(prefix="clampopt-report-") as tmp:
        figs = _Figures(Path(tmp))
        body = _Builder(figs, keys)
        body.header(study_dir, sources)
        if schedule_path.exists():
            body.schedule(schedule_path)
        opt = [pf for pf in found if "optimize" in pf.paths]
        if opt:
            body.verdicts(opt)
            text, data, warn = margins_section(opt, _table)
            body.parts.append(text)
            body.keys.update(data)
            body.warn.extend(warn)
            chosen = opt if len(opt) <= figure_passes else [opt[0], opt[-1]]
            for pf in chosen:
                body.pass_figures(pf)
        others = [pf for pf in found if set(pf.paths) - {"optimize"}]
        for pf in others:
            body.other_files(pf)
        if sweep_path.exists():
            body.modal_sweep(sweep_path)
        body.warnings()
        text = body.html()
    return ReportRun(study_dir, text, tuple(sources), keys)


class _Builder:
    """The sections of the report, in order."""

    def __init__(self, figs: _Figures, keys: dict):
        self.figs, self.keys, self.parts, self.warn = figs, keys, [], []
        self.stem, self.names, self.clamp_names, self.stripes = "", [], [], 0

    def key(self, name: str, text: str) -> str:
        self.keys[name] = text
        return text

    # ---------------------------------------------------------------------------- header
    def header(self, study_dir: Path, sources) -> None:
        first = sources[0]
        with h5py.File(first, "r") as f:
            a = f.attrs
            self.names = [n.decode() if isinstance(n, bytes) else n for n in f["contacts/names"][()]]
            kinds = [k.decode() if isinstance(k, bytes) else k for k in f["contacts/kind"][()]]
            self.clamp_names = [n for n, k in zip(self.names, kinds) if k == "clamp"]
            config_text = str(a.get("config_yaml", ""))
            warning = str(a.get("warning", ""))
            meta = [("configuration", str(a.get("config_source", ""))),
                    ("configuration SHA-256 (text)", str(a.get("config_sha256", ""))),
                    ("input configuration SHA-256 (content)", str(a.get("input_config_sha256", "—") or "—")),
                    ("computed by clampopt", str(a.get("clampopt_version", ""))),
                    ("result schema", str(a.get("schema_version", ""))),
                    ("report made by clampopt", __version__),
                    ("report made (UTC)", datetime.now(timezone.utc).isoformat(timespec="seconds")),
                    ("result files read", str(len(sources)))]
            contacts = [[n, k, ", ".join(f"{v * 1e3:.0f}" for v in pos), ", ".join(f"{v:+.0f}" for v in nrm),
                         f"{py:.0f}", f"{mu:.2f}"]
                        for n, k, pos, nrm, py, mu in zip(self.names, kinds, f["contacts/position_m"][()],
                                                          f["contacts/normal"][()], f["contacts/yield_force_n"][()],
                                                          f["contacts/friction_coefficient"][()])]
        self.stem = study_dir.name
        if warning:  # analysis.chatter: report: said before anything else
            self.parts.append(f'<div class="warn" data-key="chatter-off"><b>Warning:</b> {html.escape(warning)}</div>')
            self.warn.append(warning)
        self.parts.append(f"<h1>Clamping-force study: {html.escape(self.stem)}</h1>"
                          f"<p>Minimum clamp forces that keep the workpiece on its locators, pass by pass "
                          f"(clampopt; model in docs/model.md). Written from the HDF5 result files in "
                          f"<code>{html.escape(str(study_dir))}</code> alone.</p>")
        self.parts.append("<h2>What was analysed</h2>" + _table(["item", "value"], meta).replace("<table>",
                                                                                                 '<table class="meta">'))
        self.parts.append(_table(["setting", "value"], _config_summary(config_text)).replace("<table>",
                                                                                             '<table class="meta">'))
        self.parts.append("<p>Contacts (workpiece frame; locators first):</p>" +
                          _table(["contact", "kind", "position (mm)", "inward normal", "yield limit P_y (N)",
                                  "friction μ"], contacts))
        self.parts.append(f"<details><summary>Full configuration (from the result file)</summary><pre>"
                          f"{html.escape(config_text)}</pre></details>")

    # -------------------------------------------------------------------------- schedule
    def schedule(self, path: Path) -> None:
        with h5py.File(path, "r") as f:
            g = f["schedule"]
            k = _a(g["pass_index"]).astype(int)
            forces = _a(g["clamp_forces_n"])
            stable = _a(g["stable"]).astype(bool)
            names = [n.decode() if isinstance(n, bytes) else n for n in g["clamp_names"][()]]
            lim_c = [x.decode() if isinstance(x, bytes) else x for x in g["limiting_contact"][()]]
            lim_k = [x.decode() if isinstance(x, bytes) else x for x in g["limiting_check"][()]]
            level = _a(g["level"]).astype(int)
            lower = _a(g["clamp_lower_bound_n"]) if "clamp_lower_bound_n" in g else None
            upper = _a(g["clamp_upper_bound_n"]) if "clamp_upper_bound_n" in g else None
            criterion, method = _s(g["criterion"]), _s(g["method"])
            self.stripes = stripes_per_level(k, level)
            extra = [plots.Series("step schedule", k, _a(g[name]), {"lw": 2.4, "alpha": 0.55})
                     for name in g if name.startswith("step_") and g[name].shape == forces.shape]
            shop = {}
            for part in ("steps", "constant"):
                if part in g:
                    h = g[part]
                    shop[part] = [(int(a), int(b), _a(fc), bool(ok), int(r)) for a, b, fc, ok, r in
                                  zip(_a(h["first_pass"]), _a(h["last_pass"]), _a(h["clamp_forces_n"]),
                                      _a(h["verified"]), _a(h["raises"]))]
            if "constant" in shop:
                extra.append(plots.Series("constant forces", k, np.broadcast_to(shop["constant"][0][2], forces.shape),
                                          {"lw": 1.2, "ls": "-.", "drawstyle": "default"}))
        n_ok = int(stable.sum())
        self.key("schedule-stable", f"{n_ok} of {len(k)}")
        head = (f"<h2>Clamping schedule</h2><p>{len(k)} passes ({_ranges(k)}), {method} search, {criterion} "
                f"criterion: <span class=\"{'ok' if n_ok == len(k) else 'bad'}\" data-key=\"schedule-stable\">"
                f"{n_ok} of {len(k)}</span> passes stable. ‖F_c‖ from "
                f"<span data-key=\"schedule-norm-first\">{self.key('schedule-norm-first', f'{np.linalg.norm(forces[0]):.0f}')}</span>"
                f" N (pass {k[0]}) to <span data-key=\"schedule-norm-last\">"
                f"{self.key('schedule-norm-last', f'{np.linalg.norm(forces[-1]):.0f}')}</span> N (pass {k[-1]}).</p>")
        img = self.figs.img(lambda p: plots.schedule(p, k, forces, names, self.stripes, stable, lower, upper, extra,
                                                     f"{self.stem}: minimum clamp forces pass by pass ({method}, "
                                                     f"{criterion} criterion)"), "clamping schedule")
        levels = sorted(set(level.tolist()))
        lv_rows = []
        for lv in levels:
            sel = level == lv
            norm = np.linalg.norm(forces[sel], axis=1)
            lv_rows.append([str(lv), _ranges(k[sel]), _forces(forces[sel].mean(axis=0)), f"{norm.min():.0f}",
                            f"{norm.max():.0f}", f"{int(stable[sel].sum())}/{int(sel.sum())}"])
        rows = [[str(kk), str(lv), _forces(fc), f"{np.linalg.norm(fc):.0f}", "yes" if ok else "NO",
                 limiting_text(ck, cc)] for kk, lv, fc, ok, cc, ck in zip(k, level, forces, stable, lim_c, lim_k)]
        cn = ", ".join(names)
        self.parts.append(head + img + "<p>Per level:</p>" +
                          _table(["level", "passes", f"mean [{cn}] (N)", "min ‖F_c‖ (N)", "max ‖F_c‖ (N)", "stable"],
                                 lv_rows) +
                          "<details><summary>Every pass</summary>" +
                          _table(["pass", "level", f"[{cn}] (N)", "‖F_c‖ (N)", "stable", "limiting"], rows) +
                          "</details>")
        if shop:
            srows = [[f"{i}" if part == "steps" else "constant", f"{a}-{b}", _forces(fc), f"{np.linalg.norm(fc):.0f}",
                      ("holds at every pass" + (f" (raised {r} × 5 %)" if r else "")) if ok else "NOT verified"]
                     for part in ("steps", "constant") for i, (a, b, fc, ok, r) in enumerate(shop.get(part, []), 1)]
            self.parts.append("<p>Forces to set on the machine: the step schedule and the constant forces, each "
                              "checked under the criterion at every pass it covers:</p>" +
                              _table(["step", "passes", f"[{cn}] (N)", "‖F_c‖ (N)", "verification"], srows))
            bad = [r for r in srows if r[-1] == "NOT verified"]
            if bad:
                self.warn.append(f"{len(bad)} steps of the shop-floor schedule are not verified: passes "
                                 + ", ".join(r[1] for r in bad))
        if extra:
            self.parts.append("<p>Also drawn: " + ", ".join(html.escape(s.label) for s in extra) + ".</p>")
        if n_ok < len(k):
            self.warn.append(f"{len(k) - n_ok} passes of the schedule have no stable clamp forces: "
                             f"{_ranges(k[~stable])}")

    # -------------------------------------------------------------------------- verdicts
    def verdicts(self, opt: list[PassFiles]) -> None:
        rows, keys = [], []
        for pf in opt:
            with h5py.File(pf.paths["optimize"], "r") as f:
                o, st = f["optimize"], f["stability"]
                m = _Margins(st)
                fc = _a(o["clamp_forces_n"])
                norm = float(o["norm_n"][()])
                stable = bool(o["stable"][()])
                cert = o.get("nonlinear")
                holds = (f"{int(_a(cert['stable_at']).sum())}/{len(_a(cert['stable_at']))}" if cert is not None
                         else "—")
                below = (f"{float(cert['below_scale'][()]):g}× fails at position {int(cert['below_fails_at'][()])}"
                         if cert is not None and "below_scale" in cert and int(cert["below_fails_at"][()]) >= 0
                         else "—")
                rho = float(st["chatter_spectral_radius"][()]) if "chatter_spectral_radius" in st else float("nan")
                lim = o.get("chatter_limit")
                ratio = float(lim["depth_ratio"][()]) if lim is not None else float("nan")
                advice = _s(lim["advice"]) if lim is not None and not stable else ""
                yu = _a(o["yield_utilization"]) if "yield_utilization" in o else _a(st["yield_utilization"])
                lifted = [n for n, b in zip(self.names, _a(st["static_lifted"]).astype(bool)) if b]
                crit = _s(o["criterion"])
            k = pf.pass_index
            rows.append([str(k), _forces(fc), f"{norm:.0f}", "STABLE" if stable else "UNSTABLE", crit,
                         limiting_text(m.limiting_check, m.limiting_contact), f"{m.utilization:.3f}", holds, below,
                         f"{rho:.3f}" if np.isfinite(rho) else "not evaluated",
                         f"{ratio:.2f}" if np.isfinite(ratio) else "—", f"{np.nanmax(yu):.1f}"])
            keys.append([None, f"pass-{k}-forces", f"pass-{k}-norm", f"pass-{k}-verdict", None, None, None,
                         f"pass-{k}-holds", None, f"pass-{k}-chatter", f"pass-{k}-depth-ratio", f"pass-{k}-yield"])
            for key, v in zip(keys[-1], rows[-1]):
                if key:
                    self.keys[key] = v
            if np.nanmax(yu) > 1:
                over = [n for n, u in zip(self.names, yu) if u > 1]
                self.warn.append(f"pass {k}: contact yield exceeded at {', '.join(over)} "
                                 f"(P/P_y up to {np.nanmax(yu):.1f}, eq. (21)): the spherical tips deform plastically")
            if lifted:
                self.warn.append(f"pass {k}: zero preload at {', '.join(lifted)} under clamping alone")
            if not stable and m.limiting_check in ("chatter", "nonlinear chatter"):
                self.warn.append(f"pass {k}: the cut CHATTERS for every clamp force within the bounds (spectral "
                                 f"radius {rho:.3f}): unstable" + (f"; {advice}" if advice else ""))
            elif not stable:
                self.warn.append(f"pass {k}: no stable clamp forces found (least-violating candidate reported)")
        cn = ", ".join(self.clamp_names)
        self.parts.append(
            "<h2>Verdict per pass</h2><p>The answer of each pass, the check and contact that limit it (utilisation "
            "1 = on the limit), the nonlinear certificate (positions where the nonlinear contact simulation holds) "
            "and its minimality record, the chatter margin at the answer (ρ, the largest monodromy spectral radius "
            "over the positions that cut: below 1 chatter-free, the margin is 1 − ρ; a_p/a_lim, the axial depth over "
            "the largest chatter-free depth at the spindle speed) and the largest contact yield utilisation "
            "P/P_y.</p>" +
            _table(["pass", f"[{cn}] (N)", "‖F_c‖ (N)", "verdict", "criterion", "limiting", "utilisation",
                    "nonlinear holds at", "minimality", "chatter ρ", "a_p/a_lim", "max P/P_y"], rows, keys))

    def pass_figures(self, pf: PassFiles) -> None:
        k = pf.pass_index
        with h5py.File(pf.paths["optimize"], "r") as f:
            m = _Margins(f["stability"])
            nl = _nonlinear_along(f["optimize"].get("nonlinear") or f["optimize"].get("verify"), m)
            o = f["optimize"]
            hist = _a(o["history/gbest_norm_n"])
            hist_ok = _a(o["history/gbest_stable"]).astype(bool)
            fc, method, stable = _a(o["clamp_forces_n"]), _s(o["method"]), bool(o["stable"][()])
            upper = float(o["upper_bound_n"][()])
            search = None
            if "nonlinear/search_directions" in o:
                search = plots.DirectionSearch(_a(o["nonlinear/search_directions"]),
                                               _a(o["nonlinear/search_holding_norm_n"]), tuple(self.clamp_names))
        deciding = CRITERIA.get(m.criterion).deciding_checks
        title = f"{self.stem}, pass {k}: checks at the answer; clamps {_named(self.clamp_names, fc)}; " \
                f"{m.criterion} criterion"
        parts = [f"<h2>Pass {k}</h2><p class=\"{'ok' if m.stable else 'bad'}\">{html.escape(m.verdict)}</p>"]
        parts.append(self.figs.img(lambda p: plots.convergence(p, hist, hist_ok, self.clamp_names, fc, method, stable,
                                                               upper, f"{self.stem}, pass {k}: search ({method})",
                                                               search), f"search, pass {k}"))
        parts.append(self.figs.img(lambda p: plots.stability_stems(p, self.names, m, m.front_mm, deciding, title,
                                                                   m.verdict, m.stable), f"checks, pass {k}"))
        parts.append(self.figs.img(lambda p: plots.checks_along_pass(p, self.names, m.front_mm,
                                                                     m.liftoff_ratio_along_pass,
                                                                     m.restraint_along_pass, deciding, nl, title,
                                                                     m.verdict, m.stable),
                                   f"checks along pass {k}"))
        self.parts.append("".join(parts))

    # -------------------------------------------------------------- other per-pass files
    def other_files(self, pf: PassFiles) -> None:
        k, parts = pf.pass_index, [f"<h2>Pass {pf.pass_index}: further analyses</h2>"]
        if "static" in pf.paths:
            with h5py.File(pf.paths["static"], "r") as f:
                s = f["static"]
                c = f["contacts"]
                p_n, q_n = _a(s["normal_force_n"]), _a(s["tangential_force_n"])
                mu, py = _a(c["friction_coefficient"]), _a(c["yield_force_n"])
                zp = _a(s["zero_preload"]).astype(bool) if "zero_preload" in s else None
                fc = _a(s["clamp_forces_n"])
            parts.append(self.figs.img(lambda p: plots.static_forces(
                p, self.names, p_n, q_n, mu, py, f"{self.stem}, pass {k}: static contact forces; clamps "
                                                 f"{_named(self.clamp_names, fc)}", zp), f"static, pass {k}"))
            if zp is not None and np.any(zp):
                self.warn.append(f"pass {k} (static.h5): zero preload at "
                                 f"{', '.join(n for n, z in zip(self.names, zp) if z)}")
        if "stability" in pf.paths:
            with h5py.File(pf.paths["stability"], "r") as f:
                m = _Margins(f["stability"])
                nl = _nonlinear_along(f["stability"].get("nonlinear"), m)
            deciding = CRITERIA.get(m.criterion).deciding_checks
            title = (f"{self.stem}, pass {k}: stability; clamps {_named(self.clamp_names, m.clamp_forces_n)}; "
                     f"{m.criterion} criterion")
            parts.append(f"<p>stability.h5: <span class=\"{'ok' if m.stable else 'bad'}\">"
                         f"{html.escape(m.verdict)}</span></p>")
            parts.append(self.figs.img(lambda p: plots.checks_along_pass(
                p, self.names, m.front_mm, m.liftoff_ratio_along_pass, m.restraint_along_pass, deciding, nl, title,
                m.verdict, m.stable), f"stability along pass {k}"))
        if "modal" in pf.paths:
            with h5py.File(pf.paths["modal"], "r") as f:
                g = f["modal"]
                fr, cp, model = _a(g["frequencies_hz"]), _a(g["contact_participation"]), _s(g["model"])
            parts.append("<p>modal.h5 (" + html.escape(model) + " model): natural frequencies " +
                         ", ".join(f"{v:.1f}" for v in fr) + " Hz</p>")
            parts.append(self.figs.img(lambda p: plots.participation(
                p, self.names, fr, cp, f"{self.stem}, pass {k}: contact participation per mode ({model} model)", model),
                f"modal participation, pass {k}"))
        if "simulate" in pf.paths:
            parts.append(self._simulate(pf.paths["simulate"], k))
        if len(parts) > 1:
            self.parts.append("".join(parts))

    def _simulate(self, path: Path, k: int) -> str:
        with h5py.File(path, "r") as f:
            g = f["simulate"]
            d = yaml.safe_load(str(f.attrs.get("config_yaml", ""))) or {}
            rpm = float(d.get("cutting", {}).get("spindle_speed_rpm", np.nan))
            ap_mm = float(d.get("cutting", {}).get("axial_depth_mm", np.nan))
            ap_text = f"a_p {ap_mm:g} mm"
            if not np.isfinite(ap_mm) and "chatter/axial_depth_m" in g:  # a G-code program: its engagement
                ap_mm = float(np.max(g["chatter/axial_depth_m"][()])) * 1e3
                ap_text = f"a_p up to {ap_mm:g} mm (the program's engagement at the checked positions)"
            out = []
            if "chatter" in g:
                rho = float(g["chatter/spectral_radius"][()])
                out.append(f"<p>simulate.h5: chatter spectral radius {rho:.3f} at {rpm:g} rpm, {ap_text} "
                           f"({'chatter-free' if rho < 1 else 'CHATTERS'}; margin 1 − ρ = {1 - rho:.3f})</p>")
            if "lobes" in g:
                lob = g["lobes"]
                speeds = _a(lob["spindle_speed_rpm"])
                curves = {}
                for name in sorted(lob):
                    if name.startswith("critical_depth_m"):
                        suffix = name.removeprefix("critical_depth_m")
                        label = {"": f"pass {k}", "_first": "first pass", "_last": "last pass"}.get(suffix, suffix)
                        kinds = [x.decode() if isinstance(x, bytes) else x for x in lob[f"kind{suffix}"][()]]
                        curves[label] = (_a(lob[name]), kinds)
                depth = curves[f"pass {k}"][0]
                i_op = int(np.argmin(np.abs(speeds - rpm)))
                if np.isfinite(depth[i_op]):
                    out.append(f"<p>Chatter margin in depth at the operating speed: critical depth "
                               f"{depth[i_op] * 1e3:.1f} mm against a_p {ap_mm:g} mm, a factor "
                               f"{depth[i_op] * 1e3 / ap_mm:.1f}.</p>")
                out.append(self.figs.img(lambda p: plots.lobes(p, speeds, curves, rpm, ap_mm * 1e-3, (),
                                                               headline=f"{self.stem}: stability lobes (pass {k})"),
                                         f"lobes, pass {k}"))
            if "nonlinear" in g:
                nl = g["nonlinear"]
                ok = _a(nl["stable_at"]).astype(bool)
                out.append(f"<p>Nonlinear contact check (simulate.h5): holds at {int(ok.sum())} of {len(ok)} "
                           f"positions.</p>")
        return "".join(out)

    def modal_sweep(self, path: Path) -> None:
        with h5py.File(path, "r") as f:
            g = f["modal/sweep"]
            k, fr, ft = _a(g["pass_index"]), _a(g["frequencies_hz"]), float(g["tooth_frequency_hz"][()])
            fc = _a(f["static/clamp_forces_n"]) if "static/clamp_forces_n" in f else None
        near = np.abs(fr[:, 0] / ft - np.round(fr[:, 0] / ft))
        self.parts.append(
            f"<h2>Modal sweep</h2><p>Rigid fixture modes of every pass at clamp forces "
            f"{_named(self.clamp_names, fc) if fc is not None else '?'}: mode 1 from {fr[0, 0]:.1f} Hz (pass "
            f"{k[0]}) to {fr[-1, 0]:.1f} Hz (pass {k[-1]}); tooth-passing frequency {ft:.1f} Hz (mode 1 within "
            f"{100 * near.min() * ft / fr[np.argmin(near), 0]:.0f} % of a harmonic at pass {k[np.argmin(near)]}).</p>" +
            self.figs.img(lambda p: plots.modal_sweep(p, k, fr, ft, self.stripes,
                                                      f"{self.stem}: rigid fixture modes against pass"), "modal sweep"))

    def warnings(self) -> None:
        items = "".join(f"<li>{html.escape(w)}</li>" for w in self.warn) or "<li>none</li>"
        self.parts.append(f'<h2>Warnings</h2><div class="warn"><ul data-key="warnings">{items}</ul></div>')
        self.keys["warnings"] = str(len(self.warn))

    def html(self) -> str:
        return ("<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">"
                "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
                f"<title>clampopt report: {html.escape(self.stem)}</title><style>{CSS}</style></head>"
                f"<body>{''.join(self.parts)}<script>{SCRIPT}</script></body></html>")


def stripes_per_level(pass_index, level) -> int:
    """The number of passes a level has, from pass numbers and their levels (level-major
    numbering: level ``(k - 1) // n + 1``); 0 when the passes span one level only."""
    k, lv = np.asarray(pass_index, int), np.asarray(level, int)
    if lv.max(initial=1) == lv.min(initial=1):
        return 0
    for n in range(1, int(k.max()) + 1):
        if np.all((k - 1) // n + 1 == lv):
            return n
    return 0


def _named(names, forces) -> str:
    return ", ".join(f"{n} {v:.0f} N" for n, v in zip(names, forces))


def _ranges(passes) -> str:
    from clampopt.runs.schedule import ranges_text

    return ranges_text([int(p) for p in passes])
