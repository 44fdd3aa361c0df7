"""A self-contained run report: one HTML file (images and animations inlined as data
URIs, no server, no network) with the case, the curves, the envelope, the analyses'
band widths, the pictures and animations, and the warnings found in the run."""
from __future__ import annotations

import base64
import html
import json
from pathlib import Path

from tidem.io_atomic import atomic_write_text

MIME = {".png": "image/png", ".gif": "image/gif"}


def warnings_of(summary: dict) -> list[str]:
    """What a reader should know before trusting the numbers, from summary.json."""
    found = []
    sample = summary.get("sample", {})
    if sample and sample.get("void_ratio_reached") is False:
        found.append(f"the sample's void ratio {sample.get('void_ratio', float('nan')):.3f} did not reach the "
                     f"target {sample.get('void_ratio_target')}")
    for test in summary.get("tests", []):
        where = f"{test['sigma_n'] / 1e3:g} kPa"
        if (test.get("servo_error_max") or 0) > 1e-2:
            found.append(f"{where}: the servo error reached {test['servo_error_max']:.1e} of the normal stress")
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


def _mm(value) -> str:
    return "-" if value is None else f"{1e3 * value:.0f}"


def write_report(run_dir: Path, images: list[Path] = (), path: Path | None = None) -> Path:
    """RUN_DIR/report.html (or path) from summary.json, the figures in RUN_DIR/plots and
    the given render images and animations (PNG or GIF)."""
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
    env = summary.get("envelope")
    parts = [f"<h1>tidem run: {html.escape(str(summary.get('case', run_dir.name)))}</h1>",
             "<h2>Results</h2>",
             html_table(results, ["normal stress (kPa)", "peak (kPa)", "strain at peak", "residual (kPa)",
                              "max dilation (mm)", "servo error max", "inertial number"])]
    if env:
        parts.append(f"<p>Mohr-Coulomb envelope: c = {env['cohesion'] / 1e3:.2f} kPa, "
                     f"phi = {env['friction_deg']:.1f} deg (r2 = {env['r2']:.3f}, {env['points']} points)</p>")
    if bands:
        parts += ["<h2>Localization</h2>",
                  html_table(bands, ["normal stress (kPa)", "rotation zone (mm)", "dilation zone (mm)",
                                 "mean soil diameter (mm)", "force anisotropy peak at strain",
                                 "shear surface roughness (mm)"])]
    warnings = warnings_of(summary)
    parts += ["<h2>Warnings</h2>",
              "<ul>" + "".join(f"<li>{html.escape(w)}</li>" for w in warnings) + "</ul>" if warnings
              else "<p>none</p>"]
    figures = sorted((run_dir / "plots").glob("*.png")) + [Path(p) for p in images]
    if figures:
        parts += ["<h2>Figures</h2>"] + [inline_image(p, p.stem.replace("_", " ")) for p in figures]
    parts += ["<h2>Case</h2>", f"<pre>{html.escape(json.dumps(summary.get('settings', {}), indent=2))}</pre>"]
    style = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
             "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}"
             "figure{display:inline-block;margin:8px}img{max-width:520px}figcaption{text-align:center}")
    text = (f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>tidem {html.escape(run_dir.name)}</title>"
            f"<style>{style}</style></head><body>\n" + "\n".join(parts) + "\n</body></html>\n")
    path = Path(path or run_dir / "report.html")
    atomic_write_text(path, text)
    return path
