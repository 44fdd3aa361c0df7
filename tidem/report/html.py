"""A self-contained run report: one HTML file (images and animations inlined as data
URIs, no server, no network) with the results (curves, envelope) first, then the case
and sample, the analyses' band widths, the pictures and animations, and the warnings
found in the run."""
from __future__ import annotations

import base64
import html
import json
from pathlib import Path

from geometry.sample import void_ratio_missed
from tidem.io.atomic import atomic_write_text

MIME = {".png": "image/png", ".gif": "image/gif"}


OVERLAP_WARNING = 0.10  # of the smaller radius: beyond it the contacts are too soft for the stress (the
# largest of a few thousand contacts lies 10-30 times the mean, 4 sigma / E: docs/tutorial/2-your-own-box.md)


def warnings_of(summary: dict) -> list[str]:
    """What a reader should know before trusting the numbers, from summary.json."""
    found = []
    sample = summary.get("sample", {})
    if sample and void_ratio_missed(sample):
        found.append(void_ratio_missed(sample))
    for test in summary.get("tests", []):
        where = f"{test['sigma_n'] / 1e3:g} kPa"
        if (test.get("servo_error_max") or 0) > 1e-2:
            found.append(f"{where}: the servo error reached {test['servo_error_max']:.1e} of the normal stress")
        if (test.get("largest_overlap") or 0) > OVERLAP_WARNING:
            found.append(f"{where}: two spheres overlap by {100 * test['largest_overlap']:.1f} % of a radius at the end "
                         f"of the shear: the contacts are soft for this stress (raise [soil] young_mpa)")
        if (test.get("inertial_number") or 0) > 1e-3:
            found.append(f"{where}: inertial number {test['inertial_number']:.1e} > 1e-3, not quasi-static")
        if (test.get("box_force_disagreement_mean") or 0) > 0.05:
            found.append(f"{where}: the upper and lower box forces differ by "
                         f"{100 * test['box_force_disagreement_mean']:.1f} % on average")
        analysis = test.get("analysis") or {}
        for zone in ("rotation_zone_width", "dilation_zone_width"):
            if analysis and analysis.get(zone) is None:
                found.append(f"{where}: no {zone.replace('_width', '').replace('_', ' ')} was found")
    env = summary.get("envelope")
    if env and env.get("points", 0) < 3:
        found.append(f"the envelope rests on {env['points']} normal stresses: its r2 says nothing")
    return found


def inline_image(path: Path, alt: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    return f'<figure><img alt="{html.escape(alt)}" src="data:{MIME[path.suffix]};base64,{data}"/>' \
           f'<figcaption>{html.escape(alt)}</figcaption></figure>'


def html_table(rows: list[list], header: list[str]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


RESULT_COLUMNS = ["normal stress (kPa)", "peak (kPa)", "strain at peak", "residual (kPa)", "max dilation (mm)"]


def _mm(value) -> str:
    return "-" if value is None else f"{1e3 * value:.0f}"


STYLE = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
         "table{border-collapse:collapse;margin:6px 0}td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}"
         "figure{display:inline-block;margin:8px;vertical-align:top}img{max-width:520px}"
         "figcaption{text-align:center}")


def page(title: str, parts: list[str]) -> str:
    """A whole HTML page of the parts (HTML fragments), styled inline."""
    return (f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{STYLE}</style></head><body>\n" + "\n".join(parts) + "\n</body></html>\n")


def used_sections(settings: dict) -> dict:
    """The case's sections that shaped the run: [rock] only where it has rock blocks
    (content > 0) or a packing file with clumps, [sample] only where it names a packing file."""
    rock = settings.get("rock") or {}
    source = settings.get("sample") or {}
    unused = set()
    if not source.get("file"):
        unused.add("sample")
        if not rock.get("content"):
            unused.add("rock")
    return {name: keys for name, keys in settings.items() if isinstance(keys, dict) and name not in unused}


def case_section(summary: dict) -> list[str]:
    """The case (every key of the sections it uses, as run) and the sample's state."""
    rows = [[section, key, json.dumps(value) if isinstance(value, list) else value]
            for section, keys in used_sections(summary.get("settings", {})).items()
            for key, value in keys.items()]
    parts = ["<h2>Case and sample</h2>", html_table(rows, ["section", "key", "value"])]
    sample = summary.get("sample")
    if sample:
        compaction = sample.get("compaction") or {}
        target = sample.get("void_ratio_target")
        state = [["spheres", sample.get("spheres")], ["soil spheres", sample.get("soil_spheres")],
                 ["rock spheres", sample.get("rock_spheres")], ["rock blocks", sample.get("blocks")],
                 ["void ratio reached", f"{sample['void_ratio']:.3f}"],
                 ["void ratio target", "none (a given packing)" if target is None else target],
                 ["coordination number", f"{compaction.get('coordination_number', float('nan')):.2f}"]]
        if sample.get("blocks"):
            state.append(["rock content", f"{100 * sample['rock_content']:.2f} %"])
        if compaction.get("file"):
            state.append(["packing file", compaction["file"]])
            pressed = compaction.get("wall_press") or {}
            if pressed.get("spheres"):
                state.append(["pressing into the walls", f"{pressed['spheres']} spheres, by up to "
                                                         f"{100 * pressed['largest']:.2g} % of their radius"])
        parts.append(html_table(state, ["sample", "value"]))
    return parts


def observed_section(rows: list[dict]) -> list[str]:
    """Model minus observed per normal stress, in the feature's unit and in units of the
    model's scatter over its seeds (z; none for a single run)."""
    scale = {"peak": (1e-3, "kPa"), "residual": (1e-3, "kPa"), "cohesion": (1e-3, "kPa"),
             "max_dilation": (1e3, "mm"), "contraction": (1e3, "mm"), "softening": (1.0, "-"),
             "peak_position": (1.0, "of the end strain"), "friction_deg": (1.0, "deg")}
    table = []
    for r in rows:
        factor, unit = scale[r["quantity"]]
        std = "-" if r["model_std"] is None else f"{factor * r['model_std']:.3g}"
        z = "- (one seed: run --seeds N)" if r["z"] is None else f"{r['z']:+.1f}"
        table.append(["envelope" if r["sigma_kpa"] is None else f"{r['sigma_kpa']:g}", r["quantity"], unit,
                      f"{factor * r['model']:.3g}", std, f"{factor * r['observed']:.3g}",
                      f"{factor * r['difference']:+.3g}", z])
    return ["<h3>Model against the observed curves</h3>",
            html_table(table, ["normal stress (kPa)", "quantity", "unit", "model", "model std over seeds",
                               "observed", "model - observed", "z (in model std)"])]


STATE_TOLERANCE = {"void_ratio": 0.02, "height": 0.01}  # absolute; relative (1 %)


def specimen_section(rows: list[dict]) -> list[str]:
    """The observed specimens' stated state (tidem/lab/specimen.py) beside the model's samples:
    the void ratio they were built to and reached (mean and range over the seeds) and their
    height; a sentence names the stresses where the two differ by more than STATE_TOLERANCE."""
    def text(value, form):
        return "-" if value is None else format(value, form)
    table, apart = [], []
    for r in rows:
        spread = ("" if r["model_void_ratio_min"] == r["model_void_ratio_max"] or r["model_void_ratio_min"] is None
                  else f" ({r['model_void_ratio_min']:.3f} to {r['model_void_ratio_max']:.3f})")
        table.append([f"{r['sigma_kpa']:g}", text(r["stated_void_ratio"], ".3f"), text(r["stated_dry_density"], ".0f"),
                      text(r["stated_height"], ".4f"), text(r["model_void_ratio_target"], ".3f"),
                      text(r["model_void_ratio"], ".3f") + spread, text(r["model_height"], ".4f")])
        void_off = (r["stated_void_ratio"] is not None and r["model_void_ratio"] is not None
                    and abs(r["stated_void_ratio"] - r["model_void_ratio"]) > STATE_TOLERANCE["void_ratio"])
        height_off = (r["stated_height"] is not None and r["model_height"] is not None
                      and abs(r["stated_height"] - r["model_height"]) > STATE_TOLERANCE["height"] * r["stated_height"])
        if void_off or height_off:
            apart.append(f"{r['sigma_kpa']:g}")
    note = (f"<p>The model's specimens differ from the stated state at {', '.join(apart)} kPa (void ratio by more "
            f"than {STATE_TOLERANCE['void_ratio']}, height by more than {100 * STATE_TOLERANCE['height']:g} %): a void "
            "ratio below the densest the preparation reaches even without friction cannot be built, and the "
            "other packing seeds reach a state found on the case's own seed within their scatter.</p>"
            if apart else "")
    return ["<h3>Specimen state: stated and modelled</h3>",
            html_table(table, ["normal stress (kPa)", "stated void ratio", "stated dry density (kg/m3)",
                               "stated height (m)", "model built to (soil void ratio)", "model void ratio reached",
                               "model height (m)"]), note]


def _figures(paths: list[Path], *fragments: str) -> list[str]:
    chosen = [p for p in paths if any(f in p.name for f in fragments)]
    return [inline_image(p, p.stem.replace("_", " ")) for p in chosen]


def _titled(title: str, paths: list[Path], *fragments: str) -> list[str]:
    """A section of the figures whose names hold a fragment; nothing where there is none."""
    figures = _figures(paths, *fragments)
    return [f"<h2>{title}</h2>", *figures] if figures else []


def write_report(run_dir: Path, images: list[Path] = (), path: Path | None = None) -> Path:
    """RUN_DIR/report.html (or path) from summary.json, the figures in RUN_DIR/plots and
    the given render images and animations (PNG or GIF): first the results (peaks, curves,
    observed curves if the run had them, the envelope) and what the run skipped, then the
    case and sample, then the analyses in the paper's order (the shear surface, rotation and
    Voronoi volumetric strain, the profiles, the rose diagrams, the animations); last the
    warnings."""
    run_dir = Path(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text())
    tests = summary.get("tests", [])
    results = [[f"{t['sigma_n'] / 1e3:g}", f"{t['peak_shear_stress'] / 1e3:.2f}", f"{t['strain_at_peak']:.3f}",
                f"{t['residual_shear_stress'] / 1e3:.2f}", f"{1e3 * t['max_dilation']:.2f}",
                f"{t.get('servo_error_max') or 0:.1e}", f"{t.get('inertial_number') or 0:.1e}"] for t in tests]
    bands = [[f"{t['sigma_n'] / 1e3:g}", _mm(a.get("rotation_zone_width")), _mm(a.get("dilation_zone_width")),
              f"{1e3 * a['mean_soil_diameter']:.1f}", f"{a['anisotropy_peak_strain']:.3f}",
              f"{1e3 * a['shear_surface']['std_z']:.1f}"]
             for t in tests if (a := t.get("analysis"))]
    plots = sorted((run_dir / "plots").glob("*.png"))
    images = [Path(p) for p in images]
    parts = [f"<h1>tidem run: {html.escape(str(summary.get('case', run_dir.name)))}</h1>",
             "<h2>Results</h2>",
             html_table(results, [*RESULT_COLUMNS, "servo error max", "inertial number"]),
             *_figures(plots, "shear_curves")]
    env = summary.get("envelope")
    if env:
        parts += ["<h2>Mohr-Coulomb envelope</h2>",
                  f"<p>c = {env['cohesion'] / 1e3:.2f} kPa, phi = {env['friction_deg']:.1f} deg "
                  f"(r2 = {env['r2']:.3f}, {env['points']} points)</p>", *_figures(plots, "envelope")]
    if summary.get("observed"):
        parts += observed_section(summary["observed"])
    if summary.get("observed_specimens"):
        parts += specimen_section(summary["observed_specimens"])
    if summary.get("skipped"):
        parts += ["<h2>Not in this report</h2>",
                  "<ul>" + "".join(f"<li>{html.escape(s)}</li>" for s in summary["skipped"]) + "</ul>"]
    parts += case_section(summary)
    parts += _titled("Shear surface", plots, "shear_surface")
    if bands:
        parts += ["<h2>Localization</h2>",
                  html_table(bands, ["normal stress (kPa)", "rotation zone (mm)", "dilation zone (mm)",
                                     "mean soil diameter (mm)", "force anisotropy peak at strain",
                                     "shear surface roughness (mm)"])]
    stills = [p for p in images if p.suffix == ".png"]
    if stills:
        parts += ["<h2>Particle rotation and Voronoi volumetric strain</h2>",
                  *_figures(stills, "_rotation", "_volumetric_strain", "_displacement"),
                  *_figures(stills, "_material", "_block")]
    parts += [*_titled("Volumetric strain profiles", plots, "volumetric_strain"),
              *_titled("Contact-force rose diagrams", plots, "rose"),
              *_titled("Animations", [p for p in images if p.suffix == ".gif"], "")]
    warnings = warnings_of(summary)
    parts += ["<h2>Warnings</h2>",
              "<ul>" + "".join(f"<li>{html.escape(w)}</li>" for w in warnings) + "</ul>" if warnings
              else "<p>none</p>"]
    path = Path(path or run_dir / "report.html")
    atomic_write_text(path, page(f"tidem {run_dir.name}", parts))
    return path
