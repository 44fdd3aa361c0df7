"""The diagnosis report: figures (where the gap lies, the ranking of effects, observed and
model curves before and after adding the effects) and one self-contained HTML page."""
from __future__ import annotations

import html
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from tidem.gap.power import POWER, nameable_text, power_text  # noqa: E402
from tidem.io.atomic import atomic_write_text  # noqa: E402
from tidem.report.html import html_table, inline_image, specimen_section  # noqa: E402
from tidem.report.plots import save_figure  # noqa: E402


def where_figure(table: pd.DataFrame, path: Path, rows: int = 15) -> Path:
    """Horizontal bars of the largest gaps in scatter units."""
    top = table.head(rows).iloc[::-1]
    labels = [f"{f} @ {s:g} kPa" if pd.notna(s) else f for f, s in zip(top["feature"], top["sigma_kpa"])]
    fig, ax = plt.subplots(figsize=(6.5, 0.3 * len(top) + 1.2))
    ax.barh(labels, top["z"], color=["tab:red" if z > 0 else "tab:blue" for z in top["z"]])
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("gap (observed - model) in units of the model's scatter")
    ax.set_title("where the gap lies")
    save_figure(fig, path)
    plt.close(fig)
    return path


def ranking_figure(ranking: list[dict], min_explained: float, path: Path) -> Path:
    """Explained fractions of the gap, predicted from the signatures and confirmed by simulation."""
    names = [r["effect"] for r in ranking]
    fig, ax = plt.subplots(figsize=(6.5, 0.35 * len(names) + 1.2))
    y = range(len(names))
    ax.barh([i + 0.2 for i in y], [r["predicted_explained_fraction"] for r in ranking], height=0.4,
            label="predicted (signature)", color="tab:gray")
    ax.barh([i - 0.2 for i in y], [r["explained_fraction"] if r["confirmed"] else 0 for r in ranking], height=0.4,
            label="confirmed (re-run)", color="tab:green")
    ax.set_yticks(list(y), names)
    ax.invert_yaxis()
    ax.axvline(min_explained, color="k", ls="--", lw=0.8, label="verdict threshold")
    ax.set_xlim(min(-0.1, ax.get_xlim()[0]), 1.05)
    ax.set_xlabel("share of the calibration gap explained")
    ax.legend(loc="lower right", fontsize=8)
    save_figure(fig, path)
    plt.close(fig)
    return path


def curves_figure(observed: dict, per_seed: list[dict], with_effects: dict, holdout: list[float],
                  path: Path) -> Path:
    """Per normal stress: observed (dots), the model at each seed (grey), the model with each
    confirmed effect at its fitted strength (base seed, coloured)."""
    sigmas = sorted(observed)
    fig, axes = plt.subplots(2, len(sigmas), figsize=(4 * len(sigmas), 6), sharex=True, squeeze=False)
    for j, s in enumerate(sigmas):
        top, bottom = axes[0, j], axes[1, j]
        for k, curves in enumerate(per_seed):
            c = curves[s]
            top.plot(c["shear_strain"], c["shear_stress"] / 1e3, color="0.6", lw=1, label="model, seeds" if k == 0 else None)
            bottom.plot(c["shear_strain"], 1e3 * c["normal_disp"], color="0.6", lw=1)
        for name, curves in with_effects.items():
            c = curves[s]
            top.plot(c["shear_strain"], c["shear_stress"] / 1e3, lw=1.5, label=f"model + {name}")
            bottom.plot(c["shear_strain"], 1e3 * c["normal_disp"], lw=1.5)
        o = observed[s]
        top.plot(o["shear_strain"], o["shear_stress"] / 1e3, "k.", ms=3, label="observed")
        if "normal_disp" in o:
            bottom.plot(o["shear_strain"], 1e3 * o["normal_disp"], "k.", ms=3)
        top.set_title(f"{s:g} kPa" + (" (held out)" if s in holdout else ""))
        top.set_ylabel("shear stress (kPa)")
        bottom.set_ylabel("normal displacement (mm)")
        bottom.set_xlabel("shear strain")
    axes[0, 0].legend(fontsize=7)
    save_figure(fig, path)
    plt.close(fig)
    return path


def evidence_section(diagnosis: dict) -> list[str]:
    """The matched tests and the leading effect's separation from its alternatives (HTML)."""
    tests, parts = diagnosis.get("tests") or {}, []
    if tests:
        rows = [[name, f"{t['along']:.2f}", f"{t['spread']:.2f}", f"{t['statistic']:.2f}", f"{t['critical']:.2f}",
                 ", ".join(f"{v:.2f}" for v in t["null_statistics"]), "yes" if t["passed"] else "no"]
                for name, t in tests.items()]
        first = next(iter(tests.values()))
        over = diagnosis["null_exceedances"]
        parts.append(f"<h2>The test for each effect (the gap along its own signature over the seeds' spread "
                     f"there, false-alarm rate {first['false_alarm']:g} over the effects, {first['seeds']} seeds)</h2>"
                     + html_table(rows, ["effect", "gap along it", "seeds' spread", "statistic", "critical",
                                         "seeds' nulls", "passed"])
                     + f"<p>{over['exceeding']} of the seeds' {over['of']} null statistics exceed their critical "
                       f"value ({first['null_critical']:.2f}: each rests on one seed fewer; it states "
                       f"{over['stated_rate_per_test']:.3g} per test for a Gaussian scatter).</p>")
    sep = diagnosis.get("separation")
    if sep:
        rows = [[a["alternative"], a["kind"], f"{a['strength']:.4g}", f"{a['explained_fraction']:.2f}",
                 f"{a['loss_difference']:+.2f}", f"{a['spread']:.2f}", f"{a['scaled_loss_difference']:+.2f}",
                 f"{a['when_true_critical']:.2f} ({len(a['when_true'])} runs)" if "when_true" in a else "-",
                 "yes" if a["separable"] else "no"] for a in sep["alternatives"]]
        edge = " Its fit sits at the top of its range: the strength is a lower bound." if sep["at_edge"] else ""
        parts.append(f"<h2>Told apart from the alternatives? ({html.escape(sep['effect'])})</h2>"
                     + html_table(rows, ["alternative", "kind", "fitted strength", "share", "loss difference",
                                         "seeds' spread S along it", "difference / S^2",
                                         "critical when it is the truth", "separable"])
                     + f"<p>Separable when the alternative's loss exceeds the effect's by {sep['separation']:.2f} "
                       f"or more, in units of the seeds' scatter along the direction that tells the two "
                       f"apart, and, for a probe, by more than the critical value of the differences its own "
                       f"runs give when each is taken as the observation (their mean plus Cantelli's k "
                       f"standard deviations, at least their largest).{edge}</p>")
    return parts


POWER_COLUMNS = ["effect", "strength", "of its range", "gap index at the range's top", "part it moves most",
                 f"its own test passes with {100 * POWER:.0f} % chance", "named with confidence from"]


def power_rows(diagnosis: dict) -> list[list[str]]:
    """The report's power table (tidem/gap/power.py), a row of POWER_COLUMNS per effect."""
    return [[name, "-" if p["detectable_strength"] is None else f"{p['detectable_strength']:.4g}",
             "not within the range" if p["fraction_of_range"] is None else f"{100 * p['fraction_of_range']:.0f} %",
             f"{p['gap_index_at_top']:.2f}", (diagnosis.get("acts_on", {}).get(name) or {}).get("part") or "-",
             power_text(p) if "test_strength_for_power" in p else "-",
             nameable_text(p) if "nameable_strength" in p else "-"]
            for name, p in diagnosis.get("power", {}).items()]


def write_diagnosis_report(out: Path, diagnosis: dict, table: pd.DataFrame, observed: dict, per_seed: list[dict],
                           with_effects: dict) -> Path:
    """OUT/where.png, OUT/ranking.png, OUT/curves.png and OUT/report.html."""
    images = [where_figure(table, out / "where.png"),
              ranking_figure(diagnosis["ranking"], diagnosis["min_explained"], out / "ranking.png"),
              curves_figure(observed, per_seed, with_effects, diagnosis["holdout_sigmas_kpa"], out / "curves.png")]
    rank_rows = [[r["effect"], f"{r['strength']:.4g} {r['unit']}", f"{r['predicted_explained_fraction']:.2f}",
                  f"{r['explained_fraction']:.2f}" if r["confirmed"] else "-"] for r in diagnosis["ranking"]]
    hold_rows = [[h["feature"], f"{h['z_before']:+.2f}", "-" if h["z_after"] is None else f"{h['z_after']:+.2f}"]
                 for h in diagnosis["holdout_features"]]
    where_rows = [[r["feature"], "-" if pd.isna(r["sigma_kpa"]) else f"{r['sigma_kpa']:g}", r["part"],
                   f"{r['observed']:.4g}", f"{r['model']:.4g}", r["unit"], f"{r['z']:+.2f}"]
                  for r in table.head(15).to_dict("records")]
    effects = [r["effect"] for r in diagnosis["ranking"]]
    part_rows = [[r["part"], "all" if r["sigma_kpa"] is None else f"{r['sigma_kpa']:g}", f"{r['gap_index']:.2f}"]
                 + ["-" if r["explained"][e] is None else f"{r['explained'][e]:.2f}" for e in effects]
                 for r in diagnosis.get("by_part", [])]
    extra = "".join(evidence_section(diagnosis))
    if diagnosis.get("nuisance"):
        n = diagnosis["nuisance"]
        extra += ("<h2>Nuisance parameters, fitted first</h2>" + html_table(
            [[k, f"{p['value']:.4g}", f"{p['std']:.2g}", f"{p['bounds'][0]:g} to {p['bounds'][1]:g}"]
             for k, p in n["parameters"].items()], ["parameter", "fitted", "std", "range"])
            + f"<p>{n['runs']} runs, on {n['calibration_sigmas_kpa']} kPa; every model run below uses them.</p>")
    if diagnosis.get("pair"):
        p = diagnosis["pair"]
        extra += (f"<h2>Pair</h2><p>{html.escape(' + '.join(p['effects']))} at {p['strengths'][0]:.4g} "
                  f"{html.escape(p['units'][0])} and {p['strengths'][1]:.4g} {html.escape(p['units'][1])}: "
                  f"predicted share {p['predicted_explained_fraction']:.2f}, confirmed {p['explained_fraction']:.2f}</p>")
    body = (f"<h1>Sim-to-real gap diagnosis</h1><p><b>Verdict: {html.escape(diagnosis['verdict'])}</b>: "
            f"{html.escape(diagnosis.get('verdict_text', ''))}. "
            f"Gap index on the calibration normal stresses {diagnosis['gap_calibration']:.2f} (significant from "
            f"{diagnosis['significance_threshold']:.2f}: {diagnosis['significant_gap']:g} or the largest gap a "
            f"model seed makes against the others, {', '.join(f'{g:.2f}' for g in diagnosis['seed_null_gaps'])}); "
            f"on the held-out {diagnosis['holdout_sigmas_kpa']} kPa "
            f"{diagnosis['gap_before']:.2f} before, {diagnosis['gap_after']:.2f} after "
            f"(shrinkage {100 * diagnosis['shrinkage']:.0f} %). Over the shape features alone (softening, peak "
            f"position, contraction) {diagnosis['shape_gap_calibration']:.2f}, significant from "
            f"{diagnosis['shape_significance_threshold']:.2f}. {diagnosis['simulations']} simulations.</p>"
            + "".join(f"<p>The curves: {html.escape(s)}.</p>" for s in diagnosis["shape"]) +
            f"<p>{html.escape(diagnosis['definition'])}.</p>"
            "<h2>Where</h2>" + html_table(where_rows, ["feature", "kPa", "part", "observed", "model", "unit", "z"])
            + "<h2>Which</h2>" + html_table(rank_rows, ["effect", "fitted strength", "predicted share", "confirmed share"])
            + "<h2>Which part (share of each part's gap at each effect's strength; - : no gap there)</h2>"
            + html_table(part_rows, ["part", "kPa", "gap index", *effects])
            + extra
            + "".join(specimen_section(diagnosis["specimens"]))
            + "<h2>How far (held out)</h2>" + html_table(hold_rows, ["feature", "z before", "z after"])
            + "<h2>Power: the smallest strength told from the packing scatter at this size and seed count</h2>"
            + html_table(power_rows(diagnosis), POWER_COLUMNS)
            + "".join(inline_image(p, p.stem) for p in images))
    page = f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>gap diagnosis</title></head><body>{body}</body></html>"
    atomic_write_text(out / "report.html", page)
    return out / "report.html"
