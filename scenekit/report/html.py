"""``OUT/report.html`` (one self-contained file: images inlined as base64, no scripts) + ``report.json``.

Everything is read back from the run folder written by :func:`scenekit.pipeline.run`, so a
report can be rebuilt from a finished run alone.
"""

from __future__ import annotations

import base64
import datetime as dt
import html
import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, Protocol

from scenekit._version import __version__

if TYPE_CHECKING:
    from scenekit.report.ground_truth import FidelitySkip
    from scenekit.rt.config import SimulationConfig


class PipelineConfig(Protocol):
    """What the report reads of the run's :class:`scenekit.pipeline.PipelineConfig` (the
    report sits below the pipeline and never imports it)."""

    @property
    def simulate(self) -> SimulationConfig: ...
    @property
    def fidelity(self) -> Any: ...
    def model_dump(self, *, mode: Literal["json", "python"] | str = ...) -> dict[str, Any]: ...


__all__ = ["build_report", "write_report"]

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:0 auto;max-width:1100px;
padding:1.2em;color:#222;line-height:1.4}
h1{font-size:1.6em;margin-bottom:.2em}h2{border-bottom:1px solid #ddd;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}
td,th{border:1px solid #ccc;padding:.25em .6em;text-align:left;vertical-align:top}
th{background:#f3f3f3}td.num{text-align:right;font-variant-numeric:tabular-nums}
.figs{display:flex;flex-wrap:wrap;gap:1em}.figs figure{margin:0;max-width:100%}
figure img{max-width:100%;border:1px solid #eee}figcaption{font-size:.85em;color:#555}
.ok{color:#17702b;font-weight:600}.bad{color:#b00020;font-weight:600}.muted{color:#777}
.warn{color:#8a5a00;font-weight:600}
code{background:#f6f6f6;padding:0 .2em}
.skip{border-left:4px solid #c08a00;background:#fff8e6;padding:.4em .8em;margin:.6em 0}
.skip ul{margin:.2em 0 .2em 1.2em;padding:0}
"""


def _esc(x: Any) -> str:
    return html.escape(str(x), quote=True)


def _fmt(x: Any, nd: int = 3) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return f"{x:.{nd}g}" if abs(x) >= 1e4 or (x != 0 and abs(x) < 1e-3) else f"{x:.{nd}f}"
    return str(x)


def _img(data: bytes | None, caption: str, width: int | None = None) -> str:
    if not data:
        return ""
    b64 = base64.b64encode(data).decode("ascii")
    style = f' style="max-width:{width}px"' if width else ""
    return (
        f'<figure{style}><img alt="{_esc(caption)}" src="data:image/png;base64,{b64}">'
        f"<figcaption>{_esc(caption)}</figcaption></figure>"
    )


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _read_bytes(path: Path) -> bytes | None:
    try:
        return path.read_bytes()
    except OSError:
        return None


def _table(rows: list[list[Any]], header: list[str] | None = None) -> str:
    out = ["<table>"]
    if header:
        out.append("<tr>" + "".join(f"<th>{_esc(h)}</th>" for h in header) + "</tr>")
    for r in rows:
        cells = []
        for c in r:
            cls = ' class="num"' if isinstance(c, int | float) and not isinstance(c, bool) else ""
            cells.append(f"<td{cls}>{_esc(_fmt(c))}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</table>")
    return "".join(out)


def _kv(d: dict[str, Any]) -> str:
    return _table([[k, v] for k, v in d.items()])


# name -> (metrics section, key, threshold, "lt" | "ge")
TARGETS: dict[str, tuple[str, str, float, str]] = {
    "path_gain_rmse_db_below_3": ("path_gain_db", "rmse", 3.0, "lt"),
    "top1_at_least_0.80": ("beams", "top1", 0.80, "ge"),
    "top_k_at_least_0.95": ("beams", "top_k", 0.95, "ge"),
}


def targets(metrics: dict[str, Any] | None) -> dict[str, bool | None]:
    """The issue's fidelity targets: met (True), missed (False) or not measurable (None)."""
    out: dict[str, bool | None] = {}
    for name, (section, key, threshold, how) in TARGETS.items():
        value = ((metrics or {}).get(section) or {}).get(key)
        if value is None:
            out[name] = None
        else:
            out[name] = float(value) < threshold if how == "lt" else float(value) >= threshold
    return out


def _mark(ok: bool | None, text: str) -> str:
    if ok is None:
        return text
    return f"{text} ({'met' if ok else 'missed'})"


def _thickness_from(mat: dict[str, Any], evidence: dict[str, Any]) -> str:
    """'measured' when the simulated slab is the thickness measured (from both faces or the
    openings' reveals)."""
    t, m = mat.get("thickness_m"), evidence.get("thickness_m")
    if t is None:
        return ""
    measured = bool(evidence.get("both_faces") or evidence.get("thickness_from"))
    if measured and m is not None and abs(float(t) - float(m)) < 5e-4:
        return "measured"
    return "rule" if m is None or not measured else f"rule (measured {m:.3f})"


def _materials(scene_json: Any) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    for o in (scene_json or {}).get("objects", []):
        mat = o.get("material") or {}
        prov = o.get("provenance") or {}
        rows.append(
            {
                "object": o.get("name"),
                "category": o.get("category"),
                "material": mat.get("itu_type") or mat.get("kind"),
                "thickness_m": mat.get("thickness_m"),
                "thickness_from": _thickness_from(mat, o.get("evidence") or {}),
                "decided_by": prov.get("decided_by"),
                "rule": prov.get("rule"),
            }
        )
    return rows


def _provenance(run_dir: Path) -> dict[str, Any]:
    try:
        import scenekit.dataset

        with scenekit.dataset.open(run_dir) as ds:
            return {k: v for k, v in ds.attrs.items() if k != "config_json"}
    except Exception:  # an unreadable dataset leaves the section empty, never the report
        return {}


def _plan(scene_dir: Path, z_m: float) -> Any:
    from scenekit.fidelity import _plan_of

    return _plan_of(scene_dir, z_m)


def _plausibility_section(findings: list[dict[str, Any]]) -> str:
    """The failed plausibility checks (RC###) as the lint section shows its findings."""
    errors = sum(f.get("level") == "error" for f in findings)
    warnings = sum(f.get("level") == "warning" for f in findings)
    cls = "bad" if errors else "warn"
    return (
        '<section id="plausibility"><h2>Reconstruction plausibility</h2>'
        f'<p class="{cls}">{errors} errors, {warnings} warnings: the reconstruction failed '
        f"{len(findings)} plausibility check(s); read the numbers below with that in mind "
        "(<code>[reconstruct.plausibility]</code> sets their levels)</p>"
        + _table(
            [
                [f.get("code", ""), f.get("level", ""), f.get("title", ""), f.get("message", "")]
                for f in findings
            ],
            ["code", "severity", "check", "message"],
        )
        + "</section>"
    )


def _skip_section(skip: FidelitySkip) -> str:
    """Why fidelity was skipped: what ``ground_truth/`` holds, what is missing, how to add it."""
    items = "".join(f"<li><code>{_esc(x)}</code></li>" for x in skip.found)
    found = (
        f"<p>found in the bundle:</p><ul>{items}</ul>"
        if skip.found
        else "<p>found in the bundle: no <code>ground_truth/</code> folder</p>"
    )
    missing = ", ".join(f"<code>{_esc(m)}</code>" for m in skip.missing)
    return (
        '<div class="skip" id="fidelity-skipped">'
        f'<p class="warn">fidelity skipped: {_esc(skip.reason)}</p>'
        + found
        + (f"<p>missing: {missing}</p>" if missing else "")
        + f"<p>how to provide it: {_esc(skip.hint)}</p></div>"
    )


def _transmitters(config: PipelineConfig) -> list[tuple[str, tuple[float, float, float]]]:
    return [
        (t.name, (float(t.position_m[0]), float(t.position_m[1]), float(t.position_m[2])))
        for t in config.simulate.transmitters
    ]


def _twin_section(out: Path, config: PipelineConfig) -> str:
    """Cutaway (oblique, ceilings and nearest walls removed) and top view of the twin, with paths."""
    from scenekit.report.twin_view import cutaway_png, load_twin, read_paths, top_view_png

    parts = ['<section id="twin"><h2>The twin</h2>']
    try:
        objects = load_twin(out / "twin")
    except Exception:  # an unreadable twin leaves the section empty, never the report
        objects = []
    if not objects:
        parts.append('<p class="muted">no twin scene in the run folder</p></section>')
        return "".join(parts)
    paths = read_paths(out / "dataset", dict(_transmitters(config)))
    parts.append(
        f'<p class="muted">{len(objects)} objects coloured by ITU material; the strongest '
        f"paths (up to 6 each) of {len(paths.picked_rx)} receivers from the first "
        "transmitter, coloured by power</p>"
    )
    parts.append('<div class="figs">')
    parts.append(
        _img(
            cutaway_png(objects, paths),
            "cutaway from above: ceilings and the walls nearest the camera removed",
            900,
        )
    )
    parts.append(_img(top_view_png(objects, paths), "top view (orthographic)", 900))
    parts.append("</div></section>")
    return "".join(parts)


def _radio_map_section(out: Path, config: PipelineConfig, plan: Any, gt_dataset: Path) -> str:
    """Each radio map of the run per transmitter; fidelity runs add the GT map and the difference."""
    from scenekit.report.radio_maps import radio_map_figures

    gt = gt_dataset if (gt_dataset / "manifest.csv").is_file() else None
    plan_gt = None
    if gt is not None:
        heights = [float(r.positions()[0, 2]) for r in config.simulate.receivers]
        plan_gt = _plan(out / "ground_truth" / "scene", heights[0] if heights else 1.2)
    figures = radio_map_figures(
        out / "dataset",
        gt,
        transmitters=_transmitters(config),
        plan_twin=plan,
        plan_gt=plan_gt,
        frequency_hz=config.simulate.frequency_hz,
    )
    parts = ['<section id="radio-maps"><h2>Radio maps</h2>']
    if not figures:
        parts.append('<p class="muted">the run computed no radio maps (simulate.radio_maps)</p>')
    rows = []
    for f in figures:
        what = "twin | ground truth | difference" if f.stats is not None else "twin"
        parts.append(_img(f.png, f"radio map {f.name} from {f.tx}: {what} (path gain [dB])"))
        if f.stats is not None:
            rows.append(
                [
                    f.name,
                    f.tx,
                    f.stats.cells,
                    f.stats.rmse_db,
                    f.stats.mean_db,
                    f.stats.cells_one_run_only,
                ]
            )
    if rows:
        parts.append(
            _table(
                rows,
                [
                    "map",
                    "tx",
                    "cells (both)",
                    "RMS twin - GT [dB]",
                    "mean twin - GT [dB]",
                    "cells with energy in one run only",
                ],
            )
        )
    parts.append("</section>")
    return "".join(parts)


@dataclass(frozen=True)
class _Run:
    """What the report reads back from a run folder, once."""

    out: Path
    bundle: Path
    recon: dict[str, Any]  # reconstruct/report.json ({} when missing)
    plausibility: list[dict[str, Any]]  # the failed plausibility checks
    lint: dict[str, Any]  # lint.json ({} when missing)
    fid: Any  # fidelity/fidelity.json (None when missing)
    stamps: dict[str, Any]  # stage name -> stamp
    materials: list[dict[str, Any]]
    provenance: dict[str, Any]
    plan: Any  # the twin's plan at the first receiver height
    skip: FidelitySkip | None  # why fidelity was skipped (None: it ran)
    now: str  # UTC time stamp of the report

    @property
    def dataset(self) -> Path:
        return self.out / "dataset"

    @property
    def gt_dataset(self) -> Path:
        return self.out / "ground_truth" / "dataset"


def _read_run(out: Path, bundle: Path, config: PipelineConfig) -> _Run:
    """Read the run folder ``out`` (and, when fidelity did not run, what the bundle lacks)."""
    from scenekit.report.ground_truth import fidelity_skip

    recon = _read_json(out / "reconstruct" / "report.json") or {}
    plausibility = [f for f in recon.get("plausibility") or [] if isinstance(f, dict)]
    # and the pipeline's own check of the transmitters against the twin's ceilings (RC011)
    plausibility += [
        f for f in _read_json(out / "transmitter_checks.json") or [] if isinstance(f, dict)
    ]
    twin_scene = _read_json(out / "twin" / "scene.json")
    lint = _read_json(out / "lint.json") or {}
    fid = _read_json(out / "fidelity" / "fidelity.json")
    stamps = {p.stem: _read_json(p) for p in sorted((out / "stamps").glob("*.json"))}
    materials = _materials(twin_scene)
    provenance = _provenance(out / "dataset")
    heights = [float(r.positions()[0, 2]) for r in config.simulate.receivers]
    plan = _plan(out / "twin", heights[0] if heights else 1.2)
    skip = None if fid else fidelity_skip(bundle, enabled=config.fidelity.enabled)
    now = dt.datetime.now(dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    return _Run(
        out=out,
        bundle=bundle,
        recon=recon,
        plausibility=plausibility,
        lint=lint,
        fid=fid,
        stamps=stamps,
        materials=materials,
        provenance=provenance,
        plan=plan,
        skip=skip,
        now=now,
    )


def _report_doc(run: _Run, config: PipelineConfig, timings_s: dict[str, float]) -> dict[str, Any]:
    """The JSON document (``report.json``) of the run."""
    recon, fid, skip = run.recon, run.fid, run.skip
    return {
        "schema_version": 1,
        "created_utc": run.now,
        "scenekit_version": __version__,
        "bundle": str(run.bundle),
        "run_dir": str(run.out),
        "timings_s": timings_s,
        "stages": {
            k: {"key": v.get("key"), "seconds": v.get("seconds")}
            for k, v in run.stamps.items()
            if v
        },
        "reconstruction": {
            k: recon.get(k)
            for k in ("points_in", "points_clean", "triangles", "objects", "timings_s", "manhattan")
        }
        | {
            "evaluation": {
                k: v for k, v in (recon.get("evaluation") or {}).items() if k != "plan_png"
            }
        },
        "materials": run.materials,
        "lint": run.lint.get("summary"),
        "dropped_receivers": _read_json(run.out / "dropped_receivers.json") or [],
        "fidelity": (fid or {}).get("metrics"),
        "fidelity_targets": targets((fid or {}).get("metrics")) if fid else None,
        "fidelity_skipped": skip.to_json() if skip else None,
        "plausibility": run.plausibility,
        "provenance": run.provenance,
        "config": config.model_dump(mode="json"),
    }


def _head(run: _Run) -> str:
    """Doctype, title, style sheet and the run's heading line."""
    bundle = run.bundle
    return (
        '<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width,initial-scale=1">'
        f"<title>scenekit run: {_esc(bundle.name)}</title><style>{CSS}</style></head><body>"
        f"<h1>scenekit digital twin: {_esc(bundle.name)}</h1>"
        f'<p class="muted">bundle <code>{_esc(bundle)}</code> &middot; run <code>{_esc(run.out)}</code>'
        f" &middot; {run.now} &middot; scenekit {_esc(__version__)}</p>"
    )


def _fidelity_rows(m: dict[str, Any]) -> list[list[Any]]:
    """The fidelity metrics table: metric, value, target (met / missed)."""
    pg, ds_, los, beams = m["path_gain_db"], m["delay_spread_ns"], m["los"], m["beams"]
    met = targets(m)
    return [
        ["samples", m["samples"], ""],
        ["path-gain RMSE [dB]", pg["rmse"], _mark(met["path_gain_rmse_db_below_3"], "< 3")],
        ["path-gain median |error| [dB]", pg.get("median_abs"), ""],
        ["path-gain |error| 95th percentile [dB]", pg["p95_abs"], ""],
        ["path-gain bias (twin - GT) [dB]", pg["mean"], ""],
        ["samples with a path in one run only", pg["path_only_twin"] + pg["path_only_gt"], ""],
        ["RMS delay-spread RMSE [ns]", ds_["rmse"], ""],
        ["RMS delay-spread |error| 95th percentile [ns]", ds_["p95_abs"], ""],
        ["LoS/NLoS agreement", los["agreement"], ""],
        [
            "best-beam top-1 agreement",
            beams["top1"],
            _mark(met["top1_at_least_0.80"], "≥ 0.80"),
        ],
        [
            f"best-beam top-{beams['k']} agreement",
            beams["top_k"],
            _mark(met["top_k_at_least_0.95"], "≥ 0.95"),
        ],
        ["beam-selection loss, mean [dB]", beams["loss_db_mean"], ""],
        ["beam-selection loss, 95th percentile [dB]", beams["loss_db_p95"], ""],
    ]


def _fidelity_section(run: _Run) -> str:
    """Twin vs ground truth: metrics and figures, or why fidelity was skipped."""
    parts = ["<h2>Twin fidelity (twin vs ground truth)</h2>"]
    if run.fid:
        fidelity = run.out / "fidelity"
        parts.append(_table(_fidelity_rows(run.fid["metrics"]), ["metric", "value", "target"]))
        parts.append('<div class="figs">')
        parts.append(_img(_read_bytes(fidelity / "scatter.png"), "path gain per sample"))
        parts.append(_img(_read_bytes(fidelity / "error_map.png"), "error map"))
        parts.append("</div>")
    elif run.skip is not None:
        parts.append(_skip_section(run.skip))
    return "".join(parts)


def _reconstruction_summary(recon: dict[str, Any]) -> dict[str, Any]:
    """Point, object and triangle counts; trajectory and structure errors when evaluated [m]."""
    ev = recon.get("evaluation") or {}
    summary = {
        "points in": recon.get("points_in"),
        "points after cleaning": recon.get("points_clean"),
        "objects": recon.get("objects"),
        "triangles": recon.get("triangles"),
        "Manhattan walls": recon.get("manhattan"),
    }
    traj = ev.get("trajectory") or {}
    if traj:
        summary["trajectory ATE RMSE [m]"] = traj.get("ate_rmse_m")
        summary["odometry ATE RMSE [m]"] = traj.get("ate_rmse_odometry_m")
    struct = ev.get("structure_vs_gt_scene") or {}
    if struct:
        summary["structure chamfer vs GT [m]"] = struct.get("chamfer_m")
        summary["structure F-score @5 cm"] = struct.get("fscore@5cm")
    return summary


def _reconstruction_section(run: _Run) -> str:
    """The plan view, the reconstruction's summary and its object counts vs ground truth."""
    recon = run.recon
    parts = ["<h2>Reconstruction</h2>"]
    ev = recon.get("evaluation") or {}
    parts.append('<div class="figs">')
    parts.append(
        _img(
            _read_bytes(run.out / "reconstruct" / "plan.png"),
            "plan view: twin, trajectory, GT",
            640,
        )
    )
    parts.append("</div>")
    parts.append(_kv(_reconstruction_summary(recon)))
    counts = ev.get("object_counts") or {}
    if counts:
        parts.append(
            _table(
                [[c, v.get("reconstructed"), v.get("ground_truth")] for c, v in counts.items()],
                ["class", "objects (twin)", "objects (GT)"],
            )
        )
    return "".join(parts)


def _materials_section(materials: list[dict[str, Any]]) -> str:
    """Every twin object's ITU material, thickness and the rule that decided it."""
    return "<h2>Materials</h2>" + _table(
        [
            [
                r["object"],
                r["category"],
                r["material"],
                r["thickness_m"],
                r["thickness_from"],
                r["decided_by"],
                r["rule"],
            ]
            for r in materials
        ],
        [
            "object",
            "category",
            "ITU material",
            "thickness [m]",
            "thickness from",
            "decided by",
            "rule",
        ],
    )


def _lint_section(lint: dict[str, Any], frequency_hz: float) -> str:
    """The twin's lint summary at the run's frequency [Hz] and its first 50 findings."""
    parts = ["<h2>Lint</h2>"]
    ls = lint.get("summary") or {}
    cls = "ok" if not ls.get("errors") else "bad"
    parts.append(
        f'<p class="{cls}">{_esc(ls.get("errors", 0))} errors, {_esc(ls.get("warnings", 0))} warnings, '
        f"{_esc(ls.get('notes', 0))} notes at {_esc(_fmt(frequency_hz / 1e9))} GHz</p>"
    )
    findings = lint.get("findings") or []
    if findings:
        parts.append(
            _table(
                [
                    [
                        f["code"],
                        f["severity"],
                        f["message"],
                        f"{Path(f['path']).name}:{f['start']['line']}",
                    ]
                    for f in findings[:50]
                ],
                ["code", "severity", "message", "where"],
            )
        )
    return "".join(parts)


def _dropped_receivers(out: Path) -> str:
    """The receivers dropped from both simulations (the first 30), or "" when none were."""
    dropped = _read_json(out / "dropped_receivers.json") or []
    if not dropped:
        return ""
    return (
        f"<p>{len(dropped)} receivers were dropped from both simulations: they lie inside a "
        "closed object of the twin or of the ground truth (<code>devices.drop_inside</code>).</p>"
    ) + _table(
        [
            [
                d["set"],
                d["index"],
                ", ".join(f"{x:.2f}" for x in d["position_m"]),
                d["inside"],
            ]
            for d in dropped[:30]
        ],
        ["set", "index", "position [m]", "inside"],
    )


def _dataset_section(run: _Run, cir_receivers: int) -> str:
    """Dropped receivers, power-delay profiles of ``cir_receivers`` and best-beam labels."""
    from scenekit.report.plots import beam_map_png, pdp_png

    dataset = run.dataset
    parts = ["<h2>Channel dataset</h2>", _dropped_receivers(run.out)]
    parts.append('<div class="figs">')
    if (dataset / "manifest.csv").is_file():
        parts.append(
            _img(pdp_png(dataset, cir_receivers), "CIR / power-delay profiles (twin)", 640)
        )
        parts.append(_img(beam_map_png(dataset, run.plan), "best-beam labels (twin)", 640))
    parts.append("</div>")
    return "".join(parts)


def _timings_section(timings_s: dict[str, float], recon: dict[str, Any]) -> str:
    """Seconds per pipeline stage (and total), then per reconstruct step [s]."""
    parts = ["<h2>Timings</h2>"]
    parts.append(
        _table(
            [[k, round(v, 2)] for k, v in timings_s.items()]
            + [["total", round(sum(timings_s.values()), 2)]],
            ["stage", "seconds (when last computed)"],
        )
    )
    if recon.get("timings_s"):
        parts.append(
            _table(
                [[k, round(float(v), 2)] for k, v in recon["timings_s"].items()],
                ["reconstruct step", "seconds"],
            )
        )
    return "".join(parts)


def _provenance_section(run: _Run) -> str:
    """The dataset's provenance attributes, the bundle and each stage's cache key."""
    prov = dict(run.provenance)
    prov["bundle"] = str(run.bundle)
    prov["stage keys"] = ", ".join(
        f"{k}={str((v or {}).get('key', ''))[:12]}" for k, v in run.stamps.items()
    )
    return "<h2>Provenance</h2>" + _kv(prov)


def build_report(
    out: Path,
    *,
    bundle: Path,
    config: PipelineConfig,
    timings_s: dict[str, float],
    cir_receivers: int = 4,
) -> tuple[str, dict[str, Any]]:
    """The HTML text and the JSON document of the run folder ``out``."""
    run = _read_run(Path(out), bundle, config)
    doc = _report_doc(run, config, timings_s)
    parts = [
        _head(run),
        # failed plausibility checks before anything else: they say whether to trust the rest
        _plausibility_section(run.plausibility) if run.plausibility else "",
        # fidelity first: the question a twin user asks
        _fidelity_section(run),
        # the twin itself, then the radio maps it gives
        _twin_section(run.out, config),
        _radio_map_section(run.out, config, run.plan, run.gt_dataset),
        _reconstruction_section(run),
        _materials_section(run.materials),
        _lint_section(run.lint, config.simulate.frequency_hz),
        _dataset_section(run, cir_receivers),
        _timings_section(timings_s, run.recon),
        _provenance_section(run),
        "</body></html>\n",
    ]
    return "".join(parts), doc


def write_report(
    out: Path,
    *,
    bundle: Path,
    config: PipelineConfig,
    timings_s: dict[str, float],
    cir_receivers: int = 4,
) -> tuple[Path, Path]:
    """Write ``out/report.html`` and ``out/report.json`` atomically; returns both paths."""
    from scenekit.atomic import write_text_atomic

    text, doc = build_report(
        out, bundle=bundle, config=config, timings_s=timings_s, cir_receivers=cir_receivers
    )
    json_path, html_path = Path(out) / "report.json", Path(out) / "report.html"
    write_text_atomic(json_path, json.dumps(doc, indent=1, default=str) + "\n")
    write_text_atomic(html_path, text)
    return html_path, json_path
