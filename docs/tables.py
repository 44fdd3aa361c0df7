"""The result tables of the README and docs/, written from the result files: rerunning
``python docs/tables.py`` after a measurement is how the tables are updated (``--check``
only says which files would change, and fails if any would).

Result files (each carries the "measured" stamp of tidem/io/stamp.py: version, date, machine):
- ``docs/results/<case>-seeds.json``: summary.json of ``tidem run CASE --seeds N``;
- ``docs/results/crosscheck-<case>.json``: comparison.json of ``tidem crosscheck yade``;
- ``docs/results/validate-<engine>-<case>.json``: validation.json of ``tidem gap validate``;
- ``docs/results/box-size-<case>.json``: box_size.json of ``tidem study box-size``;
- ``docs/results/false-alarm-<case>.json``: ``benchmarks/gap_false_alarm.py``;
- ``benchmarks/results/suite.json``: ``benchmarks/suite.py``;
- ``benchmarks/results/ensemble_run*.json``: ``benchmarks/ensemble_run.py``.

A table sits in a Markdown file between ``<!-- table NAME -->`` and ``<!-- end NAME -->``;
everything between is replaced.
"""
from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path

from tidem.gap.parts import PART_ORDER
from tidem.gap.power import POWER, blocking_text, pass_chance

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "docs" / "results"
SUITE = ROOT / "benchmarks" / "results" / "suite.json"
SOIL_SRM_PAIRS = (("soil-quick", "srm-quick"), ("soil-mid", "srm-mid"))  # the cases run over several packings


def seed_cases() -> list[str]:
    """The cases of SOIL_SRM_PAIRS with a result file, in that order."""
    return [case for pair in SOIL_SRM_PAIRS for case in pair if (RESULTS / f"{case}-seeds.json").exists()]


def load(path: Path) -> dict:
    """A result file; ValueError when it lacks its "measured" stamp."""
    data = json.loads(path.read_text())
    if "measured" not in data:
        raise ValueError(f"{path}: no 'measured' stamp (version, date): re-measure it with this version")
    return data


def stamp(data: dict) -> str:
    m = data["measured"]
    return f"{m['date']}, tidem {m['version']}, {m['cpus']} CPUs"


def pm(mean, std, scale: float = 1.0, digits: int = 2) -> str:
    """'mean +- std' scaled, '-' for a missing mean."""
    if mean is None:
        return "-"
    return f"{scale * mean:.{digits}f}" + ("" if std is None else f" +- {scale * std:.{digits}f}")


def joined(values) -> str:
    return " / ".join(values)


def seeds(case: str) -> dict:
    return load(RESULTS / f"{case}-seeds.json")


def _sigmas(summary: dict) -> str:
    return joined(f"{t['sigma_n'] / 1e3:g}" for t in summary["tests"])


def _envelope(env: dict) -> str:
    c_lo, c_hi = env["cohesion_ci95"]
    p_lo, p_hi = env["friction_deg_ci95"]
    return (f"c = {env['cohesion'] / 1e3:.1f} kPa [{c_lo / 1e3:.1f}, {c_hi / 1e3:.1f}], phi = "
            f"{env['friction_deg']:.1f} deg [{p_lo:.1f}, {p_hi:.1f}]")


def _sample(summary: dict) -> str:
    spheres = [r["sample"]["spheres"] for r in summary["runs"]]
    voids = [r["sample"]["void_ratio"] for r in summary["runs"]]
    blocks = [r["sample"]["blocks"] for r in summary["runs"]]
    text = f"{min(spheres):,}-{max(spheres):,} spheres, e = {min(voids):.2f}-{max(voids):.2f}"
    return text + (f", {min(blocks)}-{max(blocks)} blocks" if max(blocks) else "")


def results_table() -> str:
    """docs/validation/README.md: a row per recorded study (the quick cases over their packings,
    the speed rows, the whole test in both engines, the box size, the gap diagnosis's validations)."""
    rows = ["| what | measured | result |", "|---|---|---|"]
    for case in seed_cases():
        s = seeds(case)
        peaks = joined(pm(t["peak_shear_stress_mean"], t["peak_shear_stress_std"], 1e-3, 1) for t in s["tests"])
        rows.append(f"| {case}, {len(s['seeds'])} packings ({_sample(s)}) | {stamp(s)} | peaks {peaks} kPa at "
                    f"{_sigmas(s)} kPa (mean +- std); {_envelope(s['envelope'])} (95 % intervals) |")
    suite = load(SUITE)
    if "shear_tests" in suite:
        tests = suite["shear_tests"]
        boxes = joined(f"{t_box(t):g}" for t in tests["rows"])
        sizes = joined(f"{t['n_particles']:,}" for t in tests["rows"])
        whole = joined(f"{t['test_ratio']:.1f}x" + (f" ({t['test_ratio_cached_kernels']:.1f}x with its kernels cached)"
                                                     if "test_ratio_cached_kernels" in t else "")
                       for t in tests["rows"])
        shear = joined(f"{t['shear_ratio']:.1f}x" for t in tests["rows"])
        rows.append(f"| speed, the direct shear test in both engines on the same sample (`benchmarks/suite.py`, "
                    f"soil-quick in boxes of {boxes} m, {sizes} spheres, {tests['threads']} threads both) | "
                    f"{stamp(tests)} | whole test {whole} YADE's speed; shear phase {shear} |")
    for path in sorted(SUITE.parent.glob("shear_test_*.json")):  # single direct shear tests outside the suite run
        t = load(path)
        rows.append(f"| speed, the direct shear test in both engines on the same sample (`benchmarks/shear_test.py`, "
                    f"soil-quick in a box of {t_box(t):g} m, {t['n_particles']:,} spheres, sheared to "
                    f"{100 * t['shear_strain_end']:g} %, {t['threads']} threads both) | {stamp(t)} | whole test "
                    f"{t['test_ratio']:.1f}x" + (f" ({t['test_ratio_cached_kernels']:.1f}x with its kernels cached)"
                                                  if "test_ratio_cached_kernels" in t else "")
                    + f" YADE's speed; shear phase {t['shear_ratio']:.1f}x |")
    for path in sorted(SUITE.parent.glob("ensemble_run*.json")):
        e = load(path)
        pairs = "; ".join(f"{'first run' if k == 0 else 'kernels cached'} {r['plain_s']:.1f} s one simulation "
                          f"per stress, {r['ensemble_s']:.1f} s as one ensemble ({r['plain_s'] / r['ensemble_s']:.2f}x)"
                          for k, r in enumerate(e["runs"]))
        same = "the same curves byte for byte" if all(r["same_curves"] for r in e["runs"]) else "CURVES DIFFER"
        rows.append(f"| speed, the whole run of {e['case']} ({len(e['normal_stresses_kpa'])} normal stresses, "
                    f"{e['spheres']:,} spheres, `run --no-render`), one simulation per stress against one ensemble "
                    f"(`benchmarks/ensemble_run.py`) | {stamp(e)} | {pairs}; {same} |")
    for scene in ("compact block, generator order", "compact block, shuffled"):
        chosen = [r for r in suite["packings"] if r["scene"] == scene and r["ratio"]]
        if chosen:
            sizes = joined(f"{r['n_particles']:,}" for r in chosen)
            ratios = joined(f"{r['ratio']:.1f}x" for r in chosen)
            rows.append(f"| speed, {scene}, {sizes} spheres (`benchmarks/suite.py`, {suite['threads']} threads "
                        f"both) | {stamp(suite)} | {ratios} YADE's particle-steps/s |")
    for path in sorted(RESULTS.glob("crosscheck-*.json")):
        c = load(path)
        seconds = {r["sigma_kpa"]: r for r in c["rows"] if r["quantity"] == "seconds"}
        peaks = [r for r in c["rows"] if r["quantity"] == "peak_shear_stress"]
        ratio = joined(f"{seconds[s]['yade'] / seconds[s]['tidem']:.1f}x" for s in seconds)
        sigmas = joined(f"{s:g}" for s in seconds)
        tidem_s, yade_s = (joined(f"{seconds[s][engine]:.1f}" for s in seconds) for engine in ("tidem", "yade"))
        within = max(abs(100 * r["yade_vs_tidem"]) for r in peaks)
        rows.append(f"| speed, the whole direct shear test in both engines (`crosscheck yade`, {c['case']}, "
                    f"{sigmas} kPa, same sample) | {stamp(c)} | tidem {tidem_s} s, YADE {yade_s} s: {ratio}; "
                    f"peaks within {within:.1f} % |")
    for path in sorted(RESULTS.glob("box-size-*.json")):
        b = load(path)
        sizes = joined(f"{r['diameters']:g}" for r in b["rows"])
        phis = joined(_interval(r["friction_deg"], r["friction_deg_ci95"], 1.0, 1) for r in b["rows"])
        cs = joined(f"{r['cohesion'] / 1e3:.1f}" for r in b["rows"])
        rows.append(f"| box-size study, {b['case']} (`study box-size`, boxes of {sizes} mean diameters, "
                    f"{joined(str(r['seeds']) for r in b['rows'])} packings) | {stamp(b)} | phi {phis} deg "
                    f"(95 %), c {cs} kPa: docs/validation/direct-shear.md |")
    builds = RESULTS / "sample-builds.json"
    if builds.exists():
        for r in load(builds)["rows"]:
            rows.append(f"| sample build, {r['case']} ({r['method']}, `benchmarks/sample_build.py`) | {stamp(r)} | "
                        f"{_built(r)} in {r['build_seconds'] / 60:.1f} min, {r['steps']:,} steps |")
    for path in sorted(RESULTS.glob("validate-*.json")):
        v = load(path)
        right = sum(t["correct"] for t in v["twins"])
        named = [t["twin"] for t in v["twins"] if t["correct"] and t["twin"] == t["verdict"]]
        hedged = [t["twin"] for t in v["twins"] if t.get("consistent_with")]
        wrong = sum(not t["correct"] and not t.get("consistent_with")
                    and t["verdict"] not in ("no significant gap", "unexplained") for t in v["twins"])
        score = (f"ranking only: {_ranked_first(v)} registered effects ranked first" if _ranking_only(v) else
                 f"{right} of {len(v['twins'])} right (named: {', '.join(named) or 'none'}; "
                 f"a name not separable from others: {', '.join(hedged) or 'none'}; given a wrong name: {wrong})"
                 + (f"; registered effects named or first in the part they act on: {v['named_or_first_in_part']} "
                    f"of {v['registered_twins']} (by chance: an effect is first in its part on "
                    f"{_share(v['chance_first_in_part'])} of the twins without it)"
                    if v.get("first_in_part_when_absent") and v.get("registered_twins") else ""))
        rows.append(f"| gap diagnosis, withheld-effect validation on twins made by {v.get('engine', 'tidem')} "
                    f"({v['case']}, {_registered(v)}, {v['seeds']} seeds{_test_of(v)}) | {stamp(v)} | {score}; "
                    f"which effects this sample "
                    f"size can show at all: the power table in docs/validation/gap-diagnosis.md |")
    for path in sorted(RESULTS.glob("power-*.json")):
        b = load(path)
        seen = [n for n, p in b["power"].items() if p["detectable_strength"] is not None]
        tested = [n for n, p in b["power"].items() if p["detectable_strength"] is None and p.get("test_detectable_strength")]
        named = [n for n, p in b["power"].items() if p.get("nameable_strength") is not None]
        rows.append(f"| gap diagnosis, the power at {b['spheres'][0]:,}-{b['spheres'][1]:,} spheres ({b['case']}, "
                    f"{len(b['power'])} effects, {len(b['seeds'])} seeds) | {stamp(b)} | told from the packing scatter "
                    f"within their ranges: {', '.join(seen) or 'none'}; by their own test only: "
                    f"{', '.join(tested) or 'none'}; named with confidence (registered alternatives): "
                    f"{', '.join(named) or 'none'} (docs/validation/gap-diagnosis.md) |")
    for path in sorted(RESULTS.glob("twin-power-*.json")):
        b = load(path)
        chance = "" if b["predicted_chance"] is None else f" (the power table's chance {_share(b['predicted_chance'])})"
        rows.append(f"| gap diagnosis, how often an effect's own test sees it ({b['case']}, {b['effect']} at "
                    f"{b['strength']:g}, twins made by {b['engine']} on {b['of']} packings, {b['seeds']} seeds) | "
                    f"{stamp(b)} | passed on {b['passed']} of {b['of']}{chance} (docs/validation/gap-diagnosis.md) |")
    return "\n".join(rows)


def _dates(datas: list[dict]) -> str:
    days = sorted({d["measured"]["date"] for d in datas})
    return days[0] if len(days) == 1 else f"{days[0]} to {days[-1]}"


def headlines() -> str:
    """The README's headline results, a line each, with the record it comes from."""
    lines = []
    quick = [c for c in ("soil-quick", "srm-quick") if (RESULTS / f"{c}-seeds.json").exists()]
    if quick:
        parts = []
        for case in quick:
            s = seeds(case)
            peaks = joined(pm(t["peak_shear_stress_mean"], t["peak_shear_stress_std"], 1e-3, 1) for t in s["tests"])
            parts.append(f"{case} peaks {peaks} kPa at {_sigmas(s)} kPa")
        lines.append(f"- The quick cases over {len(seeds(quick[0])['seeds'])} packings each: {'; '.join(parts)} "
                     f"(mean +- std; {_dates([seeds(c) for c in quick])}): "
                     "[direct shear records](docs/validation/direct-shear.md).")
    checks = [load(p) for p in sorted(RESULTS.glob("crosscheck-*.json"))]
    if checks:
        parts = []
        for c in checks:
            seconds = [r for r in c["rows"] if r["quantity"] == "seconds"]
            within = max(abs(100 * r["yade_vs_tidem"]) for r in c["rows"] if r["quantity"] == "peak_shear_stress")
            ratios = [r["yade"] / r["tidem"] for r in seconds]
            parts.append(f"{c['case']} peaks within {within:.1f} %, YADE {min(ratios):.1f}-{max(ratios):.1f}x "
                         f"tidem's time")
        lines.append(f"- tidem against YADE on the same sample, the whole direct shear test: {'; '.join(parts)} "
                     f"({_dates(checks)}): [cross-check records](docs/validation/crosscheck.md).")
    suite = load(SUITE)
    if "shear_tests" in suite:
        tests = suite["shear_tests"]
        rows = "; ".join(f"{t['n_particles']:,} spheres {t['test_ratio']:.1f}x" for t in tests["rows"])
        lines.append(f"- Speed, the whole direct shear test beside YADE in the same run ({tests['threads']} threads "
                     f"both): {rows} YADE's speed ({_dates([tests])}): [benchmarks](benchmarks/README.md).")
    validations = [load(p) for p in sorted(RESULTS.glob("validate-*.json"))]
    scored = [v for v in validations if not _ranking_only(v)]
    if scored:
        parts = []
        for engine in ("tidem", "yade"):
            mine = [v for v in scored if v.get("engine", "tidem") == engine]
            if mine:
                right = sum(t["correct"] for v in mine for t in v["twins"])
                wrong = sum(not t["correct"] and not t.get("consistent_with")
                            and t["verdict"] not in ("no significant gap", "unexplained") for v in mine for t in v["twins"])
                parts.append(f"twins made by {engine}: {right} of {sum(len(v['twins']) for v in mine)} right, "
                             f"{wrong} given a wrong name, over {len(mine)} validations")
        lines.append(f"- The gap diagnosis on twins of known truth (the paper's protocol): {'; '.join(parts)} "
                     f"({_dates(scored)}): [gap diagnosis records](docs/validation/gap-diagnosis.md).")
    for path in sorted(RESULTS.glob("box-size-*.json")):
        b = load(path)
        first, last = b["rows"][0], b["rows"][-1]
        lines.append(f"- The box size sets the strength ({b['case']}): phi {first['friction_deg']:.1f} deg at "
                     f"{first['diameters']:g} mean diameters, {last['friction_deg']:.1f} deg at {last['diameters']:g} "
                     f"({_dates([b])}): [direct shear records](docs/validation/direct-shear.md).")
    return "\n".join(lines)


def _built(r: dict) -> str:
    """What a build made: spheres, blocks, the density and rock content it reached."""
    what = f"{r['spheres']:,} spheres"
    if r["blocks"]:
        return (f"{what} ({r['rock_spheres']:,} in {r['blocks']} blocks), rock content {100 * r['rock_content']:.1f} %, "
                f"e {r['void_ratio']:.3f} (soil matrix {r['soil_matrix_void_ratio']:.3f}, asked "
                f"{r['void_ratio_target']:g})")
    return f"{what}, e {r['void_ratio']:.3f} (asked {r['void_ratio_target']:g})"


def sample_builds_table() -> str:
    """docs/guide/samples.md: the recorded sample builds (benchmarks/sample_build.py --record)."""
    rows = ["| case | preparation | built | steps | sample height (m) | coordination | build time | measured |",
            "|---|---|---|---|---|---|---|---|"]
    for r in load(RESULTS / "sample-builds.json")["rows"]:
        rows.append(f"| {r['case']} | {r['method']}, {r['passes']} pass{'es' if r['passes'] != 1 else ''} | {_built(r)} | "
                    f"{r['steps']:,} | {r['sample_height']:.3f} | {r['coordination_number']:.2f} | "
                    f"{r['build_seconds'] / 60:.1f} min | {stamp(r)} |")
    return "\n".join(rows)


def quick_cases_table() -> str:
    """docs/guide/running.md: per quick case and normal stress, the results over the packings."""
    rows = ["| case | measured | normal stress (kPa) | peak (kPa) | strain at peak | residual (kPa) | "
            "max dilation (mm) | envelope (95 % intervals) |", "|---|---|---|---|---|---|---|---|"]
    for case in seed_cases():
        s = seeds(case)
        for k, t in enumerate(s["tests"]):
            head = (f"{case}, {len(s['seeds'])} packings ({_sample(s)})", stamp(s)) if k == 0 else ("", "")
            env = _envelope(s["envelope"]) if k == 0 else ""
            rows.append(f"| {head[0]} | {head[1]} | {t['sigma_n'] / 1e3:g} | "
                        f"{pm(t['peak_shear_stress_mean'], t['peak_shear_stress_std'], 1e-3)} | "
                        f"{pm(t['strain_at_peak_mean'], t['strain_at_peak_std'], 1, 3)} | "
                        f"{pm(t['residual_shear_stress_mean'], t['residual_shear_stress_std'], 1e-3)} | "
                        f"{pm(t['max_dilation_mean'], t['max_dilation_std'], 1e3)} | {env} |")
    return "\n".join(rows)


def localization_table() -> str:
    """docs/guide/analyses.md: band widths (mm and mean soil diameters), force anisotropy peak and
    shear surface roughness per quick case and normal stress, over the packings."""
    rows = ["| case | measured | normal stress (kPa) | rotation zone (mm) | dilation zone (mm) | "
            "force anisotropy a_f peak | shear surface roughness, std (mm) |", "|---|---|---|---|---|---|---|"]
    for case in seed_cases():
        s = seeds(case)
        for k, t in enumerate(s["tests"]):
            a = t["analysis"]
            d = a["mean_soil_diameter_mean"]
            head = (case, stamp(s)) if k == 0 else ("", "")

            def zone(key):
                found = f" (in {a[key + '_found']} of {a[key + '_of']})" if a[key + "_found"] < a[key + "_of"] else ""
                mean = a[key + "_mean"]
                return "-" if mean is None else (f"{pm(mean, a[key + '_std'], 1e3, 0)} ({mean / d:.1f} d)" + found)
            rows.append(f"| {head[0]} | {head[1]} | {t['sigma_n'] / 1e3:g} | {zone('rotation_zone_width')} | "
                        f"{zone('dilation_zone_width')} | "
                        f"{pm(a['force_anisotropy_peak_mean'], a['force_anisotropy_peak_std'])} | "
                        f"{pm(a['shear_surface_roughness_mean'], a['shear_surface_roughness_std'], 1e3, 1)} |")
    return "\n".join(rows)


FINDINGS = (  # the paper's findings, soil against S-RM: (label, unit, scale, per-seed value)
    ("friction angle phi (S-RM larger)", "deg", 1.0, lambda run: run["envelope"]["friction_deg"]),
    ("cohesion c", "kPa", 1e-3, lambda run: run["envelope"]["cohesion"]),
    ("rotation zone width, mean over the normal stresses (S-RM wider)", "d", 1.0,
     lambda run: _mean_over_tests(run, lambda a: a["rotation_zone_width"] / a["mean_soil_diameter"])),
    ("shear surface roughness, std (S-RM undulating)", "mm", 1e3,
     lambda run: _mean_over_tests(run, lambda a: a["shear_surface"]["std_z"])),
)


def _mean_over_tests(run: dict, value) -> float:
    values = [value(t["analysis"]) for t in run["tests"] if t.get("analysis") and _found(t["analysis"])]
    return sum(values) / len(values) if values else math.nan


def _found(analysis: dict) -> bool:
    return analysis.get("rotation_zone_width") is not None


def welch(a: list[float], b: list[float]) -> tuple[float, float, float]:
    """mean(b) - mean(a) and its 95 % Welch interval (unequal variances)."""
    from scipy import stats
    n, m = len(a), len(b)
    va, vb = stats.tvar(a) / n, stats.tvar(b) / m
    dof = (va + vb) ** 2 / (va ** 2 / (n - 1) + vb ** 2 / (m - 1))
    diff = sum(b) / m - sum(a) / n
    half = stats.t.ppf(0.975, dof) * math.sqrt(va + vb)
    return diff, diff - half, diff + half


def findings_table() -> str:
    """docs/guide/running.md: the paper's soil against S-RM findings, over each pair's packings."""
    cases = seed_cases()
    return "\n\n".join(_findings(*pair) for pair in SOIL_SRM_PAIRS if set(pair) <= set(cases))


def _findings(soil_case: str, srm_case: str) -> str:
    soil, srm = seeds(soil_case), seeds(srm_case)
    rows = [f"{soil_case} ({len(soil['seeds'])} packings, {stamp(soil)}) against {srm_case} ({len(srm['seeds'])} "
            f"packings, {stamp(srm)}):", "",
            f"| finding | unit | {soil_case} | {srm_case} | S-RM - soil (95 % Welch interval) | at this scatter |",
            "|---|---|---|---|---|---|"]
    for label, unit, scale, value in FINDINGS:
        a = [scale * value(run) for run in soil["runs"]]
        b = [scale * value(run) for run in srm["runs"]]
        if not all(math.isfinite(v) for v in a + b):
            rows.append(f"| {label} | {unit} | - | - | - | a zone not found in every packing |")
            continue
        diff, low, high = welch(a, b)
        verdict = ("S-RM larger" if low > 0 else "S-RM smaller" if high < 0 else "not distinguished")
        rows.append(f"| {label} | {unit} | {_mean_sd(a)} | {_mean_sd(b)} | {diff:+.2f} [{low:+.2f}, {high:+.2f}] | "
                    f"{verdict} |")
    return "\n".join(rows)


def _mean_sd(values: list[float]) -> str:
    from tidem.lab.repeats import mean_std
    stat = mean_std(values)
    return f"{stat['mean']:.2f} +- {stat['std']:.2f}"


def _rate(result: dict) -> str:
    windows = result["window_particle_steps_per_s"]
    return f"{result['particle_steps_per_s']:.3g} ({min(windows):.2g}-{max(windows):.2g})"


def t_box(test: dict) -> float:
    """A suite shear test's box side (m), from its --set box.length."""
    return float(next(v.split("=")[1] for v in test["settings"] if v.startswith("box.length=")))


def shear_test_table() -> str:
    """benchmarks/README.md: the suite's direct shear tests in both engines."""
    suite = load(SUITE)
    if "shear_tests" not in suite:
        return "Not measured yet: `python benchmarks/suite.py --scenes`."
    tests = suite["shear_tests"]
    rows = [f"Measured {stamp(tests)}, {tests['threads']} threads in both engines, one run each:", "",
            "| box (m) | spheres | normal stress (kPa), end strain | tidem test (s): first run / kernels cached | "
            "YADE test (s) | YADE / tidem | shear phase, tidem particle-steps/s | YADE | tidem / YADE | "
            "peak tidem / YADE (kPa) |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for t in tests["rows"]:
        a, b = t["tidem"], t["yade"]
        cached = t.get("tidem_cached_kernels")
        seconds = f"{a['seconds']:.1f} / {cached['seconds']:.1f}" if cached else f"{a['seconds']:.1f} / -"
        ratio = f"{t['test_ratio']:.1f} / {t['test_ratio_cached_kernels']:.1f}" if cached else f"{t['test_ratio']:.1f}"
        rows.append(f"| {t_box(t):g} | {t['n_particles']:,} | {t['sigma_kpa']:g}, {100 * t['shear_strain_end']:g} % | "
                    f"{seconds} | {b['seconds']:.1f} | {ratio} | "
                    f"{a['particle_steps_per_s']:.3g} | {b['particle_steps_per_s']:.3g} | {t['shear_ratio']:.1f} | "
                    f"{a['peak_shear_stress'] / 1e3:.2f} / {b['peak_shear_stress'] / 1e3:.2f} |")
    return "\n".join(rows)


def suite_table() -> str:
    """benchmarks/README.md: every row of the speed suite."""
    suite = load(SUITE)
    rows = [f"Measured {stamp(suite)}, {suite['threads']} threads in both engines, median of "
            f"{suite['windows']} windows after {suite['warmup_steps']:,} warm-up steps:", "",
            "| scene | N | tidem particle-steps/s (windows) | YADE particle-steps/s (windows) | tidem / YADE | "
            "contacts per sphere, start / end (tidem; YADE) |", "|---|---|---|---|---|---|"]
    for r in suite["packings"]:
        t, y, n = r["tidem"], r["yade"], r["n_particles"]
        contacts = f"{t['contacts_before'] / n:.2f} / {t['contacts'] / n:.2f}" + (
            f"; {y['contacts_before'] / n:.2f} / {y['contacts'] / n:.2f}" if y else "")
        rows.append(f"| {r['scene']} | {n:,} | {_rate(t)} | " + (f"{_rate(y)} | {r['ratio']:.1f} |" if y else "- | - |")
                    + f" {contacts} |")
    for s in suite["shear_steps"]:
        rows.append(f"| direct shear step, {s['case']} ({s['clumps']} clumps) | {s['n_particles']:,} | "
                    f"{s['particle_steps_per_s']:.2g} | - | - | |")
    rows += ["", f"Cost per particle-step of the compact blocks in generator order, largest over smallest: "
                 f"{suite['cost_per_particle_step_max_over_min']:.2f}."]
    return "\n".join(rows)


def crosscheck_table() -> str:
    """docs/guide/engine.md: the whole direct shear test in tidem and YADE on the same sample."""
    parts = []
    for path in sorted(RESULTS.glob("crosscheck-*.json")):
        c = load(path)
        sigmas = c["normal_stresses_kpa"]
        by = {(r["sigma_kpa"], r["quantity"]): r for r in c["rows"]}
        other = any(math.isfinite(r.get("tidem_other_seed", math.nan)) for r in c["rows"])
        head = "| | " + " | ".join(f"{s:g} kPa tidem / YADE (difference)" + (" | other seed" if other else "")
                                   for s in sigmas) + " |"
        rows = [f"{c['case']}, measured {stamp(c)}:", "", head, "|---|" + "---|" * (len(sigmas) * (1 + other))]
        for quantity, label, scale, digits in (("peak_shear_stress", "peak (kPa)", 1e-3, 2),
                                               ("residual_shear_stress", "residual (kPa)", 1e-3, 2),
                                               ("max_dilation", "max dilation (mm)", 1e3, 2)):
            cells = []
            for s in sigmas:
                r = by[(s, quantity)]
                cells.append(f"{scale * r['tidem']:.{digits}f} / {scale * r['yade']:.{digits}f} "
                             f"({100 * r['yade_vs_tidem']:+.1f} %)")
                if other:
                    cells.append(f"{scale * r['tidem_other_seed']:.{digits}f} ({100 * r['seed_scatter']:+.0f} %)")
            rows.append(f"| {label} | " + " | ".join(cells) + " |")
        times = []
        for s in sigmas:
            r = by[(s, "seconds")]
            times += [f"{r['tidem']:.1f} / {r['yade']:.1f}"] + ([""] if other else [])
        rows.append("| wall time (s) | " + " | ".join(times) + " |")
        parts.append("\n".join(rows))
    return "\n\n".join(parts)


def validation_table() -> str:
    """docs/validation/gap-diagnosis.md: each withheld-effect validation's twins, verdicts and confusion."""
    parts = []
    for path in sorted(RESULTS.glob("validate-*.json")):
        v = load(path)
        right = sum(t["correct"] for t in v["twins"])
        if _ranking_only(v):
            score = (f"**ranking only** (`--confirm 0`: no confirming runs, so no verdict names an effect and only "
                     f"the null twin's verdict is scored): {_ranked_first(v)} registered effects ranked first, the "
                     f"strength fitted from the signatures")
        else:
            score = (f"**{right} of {len(v['twins'])} right**, median held-out shrinkage "
                     f"{_number(v['median_holdout_shrinkage'])}, median strength error "
                     f"{_number(v['median_strength_error_of_range'])} of the range"
                     + (f"; registered effects named or first in the part of the curve they act on: "
                        f"**{v['named_or_first_in_part']} of {v['registered_twins']}**; the rate by chance: an "
                        f"effect comes out first in its part on {_share(v['chance_first_in_part'])} of the twins "
                        f"that do not carry it ("
                        + ", ".join(f"{e} {_share(x)}" for e, x in v["first_in_part_when_absent"].items()) + ")"
                        if v.get("first_in_part_when_absent") and v.get("registered_twins") else ""))
        rows = [f"{v['case']}, twins made by {v.get('engine', 'tidem')}, {_registered(v)}, {v['seeds']} seeds, noise "
                f"{v['noise']:g}, measured {stamp(v)}, {v['wall_seconds'] / 60:.0f} min (runs found in its cache not "
                f"counted): {score}.", "",
                "| twin | hidden strength | verdict | right | ranked first | first in the part it acts on | "
                "calibration gap index | strength fitted | held-out gap before / after |",
                "|---|---|---|---|---|---|---|---|---|"]
        for t in v["twins"]:
            rows.append(f"| {t['twin']} | {_number(t['true_strength'])} | {t['verdict']} | "
                        f"{'-' if _ranking_only(v) and t['expected'] != 'no significant gap' else 'yes' if t['correct'] else 'no'} | "
                        f"{t.get('ranked_first') or '-'} | {_in_part(t)} | {t['gap_calibration']:.2f} | "
                        f"{_fitted(t)} | {t['gap_before']:.2f} / {t['gap_after']:.2f} |")
        power = v.get("power") or {}
        if power:
            rows += ["", "| effect | told from the packing scatter from | of its range | gap index at the "
                         "range's top (threshold) | its own test sees it from | of its range | its statistic at "
                         "the range's top (critical) | the chance its test passes there | its test passes with "
                         f"{100 * POWER:.0f} % chance from | named with confidence from | of its range | at the "
                         "range's top not told from (scaled difference < needed) |",
                     "|---|---|---|---|---|---|---|---|---|---|---|---|"]
            for name, p in power.items():
                rows.append(f"| {name} | {_number(p['detectable_strength'])} | {_share(p['fraction_of_range'])} | "
                            f"{p['gap_index_at_top']:.2f} ({p['threshold']:.2f}) | "
                            + (f"{_number(p['test_detectable_strength'])} | {_share(p['test_fraction_of_range'])} | "
                               f"{p['test_statistic_at_top']:.2f} ({p['test_critical']:.2f}) | "
                               f"{_chance_at_top(p, v)} | {_for_power(p)} | "
                               if "test_critical" in p else "- | - | - | - | - | ")
                            + (f"{_number(p['nameable_strength'])} | {_share(p['nameable_fraction_of_range'])} | "
                               + (blocking_text(p["not_separable_at_top"]) or "none") + " |"
                               if "nameable_strength" in p else "- | - | - |"))
        parts.append("\n".join(rows))
    return "\n\n".join(parts)


def _chance_at_top(p: dict, v: dict) -> str:
    """The chance an effect's own test passes at the top of its range (tidem/gap/power.py
    pass_chance), from the power row's statistic and critical value there and the seed count;
    '-' for a validation scored with the earlier test (the whole signature, Cantelli's bound),
    whose statistic that law does not describe."""
    if not v.get("matched_test_orthogonal_to"):
        return "-"
    return _share(pass_chance(p["test_statistic_at_top"], p["test_critical"], v["seeds"]))


def _for_power(p: dict) -> str:
    """The strength from which an effect's own test passes with the chance POWER; '-' for power
    tables written before it was computed."""
    if "test_strength_for_power" not in p:
        return "-"
    if p["test_strength_for_power"] is None:
        return "not within its range"
    return f"{_number(p['test_strength_for_power'])} ({_share(p['test_fraction_for_power'])})"


def _in_part(t: dict) -> str:
    """'peak: yes' (the part the twin's effect acts on, and whether it explains the most of that
    part's gap), '-' for twins with no registered effect or validations from before it was scored."""
    if t.get("acts_on") is None:
        return "-"
    return f"{t['acts_on']}: {'yes' if t['ranked_first_in_part'] else 'no'}"


def _share(fraction) -> str:
    return "not within it" if fraction is None else f"{100 * fraction:.0f} %"


def _test_of(v: dict) -> str:
    """A validation's matched test in words where it was taken orthogonal to a nuisance change
    (Student's t, from 2026-12-18); "" where none is recorded (the earlier test: the whole
    signature, Cantelli's bound)."""
    change = v.get("matched_test_orthogonal_to")
    return "" if not change else ", matched test orthogonal to " + ", ".join(f"{k} x {x:g}" for k, x in change.items())


def false_alarm_table() -> str:
    """docs/validation/gap-diagnosis.md: the matched test's false-alarm rate and power by resampling
    packings (benchmarks/gap_false_alarm.py), a row per case, test, seed count and effect."""
    rows = ["| case (packings, effects tested) | test | seeds | effect | passes on gap-free observations (stated at "
            "most; any effect's test) | largest gap-free statistic (critical) | passes on the twins (the chance the power "
            "table predicts) | measured |",
            "|---|---|---|---|---|---|---|---|"]
    for path in sorted(RESULTS.glob("false-alarm-*.json")):
        f = load(path)
        for r in f["summary"]:
            power = ", ".join(f"{k} {100 * v:.0f} %" + _predicted(r, k) for k, v in r["power"].items()) or "-"
            critical = r.get("critical", f.get("critical"))
            largest = f"{r['largest_null']:.2f} ({critical:.2f})" if "largest_null" in r else f"- ({critical:.2f})"
            family = f"; {100 * r['family_false_alarm']:.1f} %" if "family_false_alarm" in r else ""
            rows.append(f"| {f['case']} ({len(f['packings'])}, {len(f['effects'])}) | "
                        f"{f.get('test', 'along the signature, Cantelli bound')} | {r['seeds']} | {r['effect']} | "
                        f"{100 * r['false_alarm']:.1f} % ({100 * f['stated_rate_per_test']:.1f} %{family}) | "
                        f"{largest} | {power} | {stamp(f)} |")
    return "\n".join(rows)


PREDICTED = {"predicted": "predicted", "predicted_own_packing": "from its own packing's change",
             "predicted_across_packings": "from the other packings' changes"}


def _predicted(row: dict, twin: str) -> str:
    """' (predicted P %; from its own packing's change Q %; from the other packings' changes
    R %)': the chances a false-alarm file records for a twin (benchmarks/gap_false_alarm.py)."""
    parts = [f"{words} {100 * row[key][twin]:.0f} %" for key, words in PREDICTED.items() if twin in row.get(key, {})]
    return f" ({'; '.join(parts)})" if parts else ""


def by_part_table() -> str:
    """docs/validation/gap-diagnosis.md: each validation's twins, their gap by part of the curve (gap
    index over all normal stresses) and the share of it explained by the effect ranked first."""
    parts = []
    for path in sorted(RESULTS.glob("validate-*.json")):
        v = load(path)
        twins = [(t["twin"], t) for t in v["twins"] if "by_part" in t]
        twins += [(f"{t['twin']} (power check)", t) for t in v.get("power_check", []) if "by_part" in t]
        if not twins:
            continue
        names = [p for p in PART_ORDER if any(p in t["by_part"] for _, t in twins)]
        rows = [f"{v['case']}, twins made by {v.get('engine', 'tidem')}, {v['seeds']} seeds, measured {stamp(v)} "
                f"(`{path.name}`): gap index of each part / share of it explained by the effect ranked first", "",
                "| twin | hidden strength | verdict | ranked first | " + " | ".join(names) + " |",
                "|---|---|---|---|" + "---|" * len(names)]
        for label, t in twins:
            first = t.get("ranked_first")
            cells = []
            for name in names:
                part = t["by_part"].get(name)
                share = part["explained"].get(first) if part and first else None
                cells.append("-" if part is None else f"{part['gap_index']:.1f}"
                             + ("" if share is None else f" / {share:.2f}"))
            rows.append(f"| {label} | {_number(t['true_strength'])} | {t['verdict']} | {first or '-'} | "
                        + " | ".join(cells) + " |")
        parts.append("\n".join(rows))
    return "\n\n".join(parts) or "No validation with its gap by part yet."


def _registered(v: dict) -> str:
    """'2 registered effects': how many effects the validation's diagnoses weighed, with ', no
    probes' when the named effect was told only from the other registered effects and ', 6 of
    9 twins (cut short)' for a validation that stopped before its last twin, ', only the twins
    none, ...' for one of some twins (`--twins`)."""
    count = len(v.get("power") or {}) or sum(t["expected"] == t["twin"] for t in v["twins"])
    return (f"{count} registered effects" + (", no probes" if v.get("probes") is False else "")
            + (f", {v['twins_diagnosed']} of {v['twins_planned']} twins (cut short)" if v.get("complete") is False
               else "") + (f", only the twins {', '.join(v['only'])}" if v.get("only") else ""))


def _ranking_only(v: dict) -> bool:
    return v.get("confirm") == 0


def _ranked_first(v: dict) -> str:
    registered = [t for t in v["twins"] if t["expected"] == t["twin"]]
    return f"{sum(t.get('ranked_first') == t['twin'] for t in registered)} of {len(registered)}"


def _interval(value, ci, scale: float, digits: int) -> str:
    """'value [low, high]' scaled, or the value alone without an interval."""
    if value is None:
        return "-"
    text = f"{scale * value:.{digits}f}"
    return text + (f" [{scale * ci[0]:.{digits}f}, {scale * ci[1]:.{digits}f}]" if ci else "")


def box_size_table() -> str:
    """docs/guide/running.md: each box-size study, a row per box size."""
    parts = []
    for path in sorted(RESULTS.glob("box-size-*.json")):
        b = load(path)
        sigmas = b["sigmas_kpa"]
        rows = [f"{b['case']}, measured {stamp(b)}, peaks at {joined(f'{x:g}' for x in sigmas)} kPa:", "",
                "| box L / d | box (m) | seeds | spheres | void ratio | peaks (kPa, mean +- std) | c (kPa, 95 %) | "
                "phi (deg, 95 %) | rotation zone (d) | dilation zone (d) | run time (min, summed) |",
                "|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in b["rows"]:
            peaks = joined(pm(r[f"peak_{x:g}_kpa"], r[f"peak_{x:g}_kpa_std"], 1e-3, 1) for x in sigmas)
            rows.append(f"| {r['diameters']:g} | {r['box']:.3f} | {r['seeds']} | {r['spheres']:,.0f} | "
                        f"{r['void_ratio']:.3f} | {peaks} | {_interval(r['cohesion'], r['cohesion_ci95'], 1e-3, 1)} | "
                        f"{_interval(r['friction_deg'], r['friction_deg_ci95'], 1.0, 1)} | "
                        f"{pm(r['rotation_zone_width_in_d'], r['rotation_zone_width_in_d_std'], 1.0, 1)} | "
                        f"{pm(r['dilation_zone_width_in_d'], r['dilation_zone_width_in_d_std'], 1.0, 1)} | "
                        f"{r['wall_seconds'] / 60:.1f} |")
        parts.append("\n".join(rows))
    return "\n\n".join(parts) or "(no box-size study measured yet)"


def lab_box_size_table() -> str:
    """docs/validation/direct-shear.md: the laboratory box at several sphere sizes
    (benchmarks/lab_box_size.py), a row per size."""
    path = RESULTS / "lab-box-size.json"
    if not path.exists():
        return "(not measured)"
    b = load(path)
    sigmas = joined(f"{t['sigma_n'] / 1e3:g}" for t in b["rows"][0]["tests"])
    rows = [f"{b['case']}, measured {stamp(b)}, peaks at {sigmas} kPa (`{b['command']}`):", "",
            "| box H / d | radius_max (mm) | packings | spheres | void ratio | peaks (kPa, mean +- std) | strain at peak "
            "(mean) | phi (deg, 95 %) | c (kPa, 95 %) | largest overlap / radius | run time (min) |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in b["rows"]:
        peaks = joined(pm(t["peak_shear_stress_mean"], t["peak_shear_stress_std"], 1e-3, 1) for t in r["tests"])
        strains = joined(f"{t['strain_at_peak_mean']:.3f}" for t in r["tests"])
        spheres = f"{min(r['spheres']):,}-{max(r['spheres']):,}"
        voids = f"{min(r['void_ratio']):.3f}-{max(r['void_ratio']):.3f}"
        rows.append(f"| {r['heights']:g} | {1e3 * r['radius_max']:.2f} | {r['seeds']} | {spheres} | {voids} | {peaks} | "
                    f"{strains} | {_interval(r['friction_deg'], r['friction_deg_ci95'], 1.0, 1)} | "
                    f"{_interval(r['cohesion'], r['cohesion_ci95'], 1e-3, 1)} | {100 * r['largest_overlap']:.2g} % | "
                    f"{r['wall_seconds'] / 60:.1f} |")
    return "\n".join(rows)


def densest_table() -> str:
    """docs/validation/samples.md: the densest void ratio spheres reach in the laboratory box, by the
    box height in diameters and the grading (benchmarks/densest_packing.py)."""
    path = RESULTS / "densest-lab.json"
    if not path.exists():
        return "(not measured)"
    b = load(path)
    rows = [f"{b['case']}, frictionless growth asked for void ratio {b['asked_void_ratio']:g}, measured {stamp(b)}:",
            "", "| grading | box H / d | spheres | densest void ratio (per packing) | lid above the box | build (s) |",
            "|---|---|---|---|---|---|"]
    for r in b["rows"]:
        rows.append(f"| {r['grading']} | {r['heights']:g} | {min(r['spheres']):,}-{max(r['spheres']):,} | "
                    f"{joined(f'{e:.3f}' for e in r['void_ratio'])} | "
                    f"{joined(f'{100 * x:.1f} %' for x in r['lid_rise'])} | "
                    f"{joined(f'{t:.0f}' for t in r['seconds'])} |")
    return "\n".join(rows)


def yade_lab_twin_table() -> str:
    """docs/validation/samples.md: the laboratory chain on YADE's own dense specimens
    (benchmarks/yade_lab_twin.py): what YADE made, tidem's builds of the stated specimens, the
    calibration and its held-out peaks against the repeats, the YADE packing sheared from its file."""
    path = RESULTS / "yade-lab-twin.json"
    if not path.exists():
        return "(not measured)"
    b = load(path)
    c = b["calibration"]
    states = "; ".join(f"packing {k}: plate at {1e3 * v['height']:.2f} mm, e {v['void_ratio']:.3f}"
                       for k, v in b["yade_states"].items())
    lines = [f"{b['case']} with {', '.join(f'{k} = {v}' for k, v in b['truth'].items())} in YADE, {b['noise']:g} "
             f"noise, measured {stamp(b)}. YADE's specimens: {states} (YADE {b['yade_seconds'] / 60:.0f} min).", "",
             "| stated height (mm) | stated e | tidem's e | within 0.01 | tidem's spheres | jammed |", "|---|---|---|---|---|---|"]
    for r in b["tidem_specimens"]:
        lines.append(f"| {1e3 * r['stated_height']:.2f} | {r['stated_void_ratio']:.3f} | {r['void_ratio']:.3f} | "
                     f"{'yes' if r['within_0.01'] else 'no'} | {r['spheres']:,} | "
                     f"{'no' if r['jammed_at_scale'] is None else 'yes'} |")
    fitted = "; ".join(f"{n} = {p['value']:.3g}" + (f" +- {p['std']:.2g}" if p["std"] is not None else
                                                     f" (at its {p['at_bound']} bound)")
                       for n, p in c["parameters"].items())
    hold = ", ".join(f"{s} kPa {100 * e:+.1f} %" for s, e in b["holdout_peak_errors"].items())
    scatter = "-" if b["repeat_scatter"] is None else f"{100 * b['repeat_scatter']:.1f} %"
    tests = b["from_file"]["tests"]
    peaks = joined(f"{t['peak_shear_stress'] / 1e3:.1f}" for t in tests)
    loads = joined(f"{t['sigma_n'] / 1e3:g}" for t in tests)
    lines += ["", f"Calibration on {', '.join(c['calibration'])} kPa, {len(c['seeds'])} "
              f"packing{'s' if len(c['seeds']) != 1 else ''}, "
              f"{c['runs']} runs, {c['seconds'] / 60:.0f} min: {fitted}. Held-out peaks: {hold}; the repeats' "
              f"largest peak spread {scatter}: within twice it: "
              f"{'yes' if b['holdout_within_twice_the_repeats'] else 'no'}.", "",
              f"YADE's packing 1 sheared by tidem from its file: {b['from_file']['sample']['spheres']:,} spheres, "
              f"e {b['from_file']['sample']['void_ratio']:.3f}, peaks {peaks} kPa at {loads} kPa, largest overlap "
              f"{100 * max(t['largest_overlap'] for t in tests):.1f} % of a radius "
              f"({b['from_file']['seconds']:.0f} s)."]
    return "\n".join(lines)


def power_by_size_table() -> str:
    """docs/validation/gap-diagnosis.md: each power-at-size measurement beside the mid-size validation's power
    (the same five effects and seed count)."""
    mid = load(RESULTS / "validate-tidem-soil-validation-all-effects.json")
    parts = []
    for path in sorted(RESULTS.glob("power-*.json")):
        b = load(path)
        rows = [f"{b['case']} ({b['spheres'][0]:,}-{b['spheres'][1]:,} spheres, e {b['model_void_ratio']:.3f}, "
                f"{len(b['seeds'])} seeds; {b['what']}), measured {stamp(b)}, {b['simulations']} simulations, "
                f"{(b['wall_seconds']['twin'] + b['wall_seconds']['diagnosis']) / 60:.0f} min, beside "
                f"{mid['case']} ({len(mid['power'])} effects, {mid['seeds']} seeds, measured {stamp(mid)}):", "",
                "| effect | gap index at the range's top (threshold), mid / large | ratio | its test's statistic at the "
                "top (critical), mid / large | seeds' spread along it, large | large: told from the scatter from | "
                "of its range | its own test from | named with confidence from (registered alternatives) |",
                "|---|---|---|---|---|---|---|---|---|"]
        for name, p in b["power"].items():
            m = mid["power"][name]
            rows.append(f"| {name} | {m['gap_index_at_top']:.2f} ({m['threshold']:.2f}) / {p['gap_index_at_top']:.2f} "
                        f"({p['threshold']:.2f}) | {p['gap_index_at_top'] / m['gap_index_at_top']:.2f} | "
                        f"{m['test_statistic_at_top']:.2f} ({m['test_critical']:.2f}) / "
                        f"{p['test_statistic_at_top']:.2f} ({p['test_critical']:.2f}) | {b['test_spreads'][name]:.2f} | "
                        f"{_number(p['detectable_strength'])} | {_share(p['fraction_of_range'])} | "
                        f"{_number(p['test_detectable_strength'])} | {_number(p['nameable_strength'])} |")
        parts.append("\n".join(rows))
    return "\n\n".join(parts) or "(no power-at-size measurement yet)"


def power_twins_table() -> str:
    """docs/validation/gap-diagnosis.md: one effect's twins on several packings, made by tidem or YADE and
    diagnosed against one model (benchmarks/gap_power_twins.py): how often its own test passes,
    against the chance the power table states."""
    parts = []
    for path in sorted(RESULTS.glob("twin-power-*.json")):
        b = load(path)
        off, high = b["range"]
        chance = "-" if b["predicted_chance"] is None else _share(b["predicted_chance"])
        rows = [f"{b['case']}, twins made by {b['engine']}, {b['effect']} at {b['strength']:g} "
                f"({_share((b['strength'] - off) / (high - off))} of its range), {len(b['effects'])} registered "
                f"effects, {b['seeds']} seeds, no probes, {_confirming(b)}{_across(b)}, measured {stamp(b)}: **its test "
                f"passed on "
                f"{b['passed']} of "
                f"{b['of']} twins** (the power table's chance {chance})"
                + (f"; null twins with any effect's test passed: {b['null_false_alarms']} of {b['null_twins']}"
                   if b["null_twins"] else "") + ".", "",
                f"| packing | twin | verdict | gap index (threshold) | {b['effect']}'s statistic (critical) | "
                "largest other effect's statistic | strength fitted (with the effect at its mean size over the "
                "packings) | held-out gap before / after |",
                "|---|---|---|---|---|---|---|---|"]
        for t in b["twins"]:
            others = {k: v for k, v in t["statistics"].items() if k != b["effect"]}
            other = max(others, key=others.get) if others else None
            rows.append(f"| {t['seed']} | {'effect' if t['kind'] == 'twin' else 'none'} | {t['verdict']} | "
                        f"{t['gap_calibration']:.2f} ({t['threshold']:.2f}) | {t['statistics'][b['effect']]:.2f} "
                        f"({t['critical']:.2f}) | {'-' if other is None else f'{other} {others[other]:.2f}'} | "
                        f"{_fitted(t)} | {t['gap_before']:.2f} / {t['gap_after']:.2f} |")
        parts.append("\n".join(rows))
    return "\n\n".join(parts) or "(no power check on twins measured yet)"


def _across(b: dict) -> str:
    """', the chance from the effect's size on K packings (R x the signature's, varying by V %)'
    for a twin-power file whose diagnoses ran each effect's top run on K > 1 seeds."""
    across = (b.get("power") or {}).get("effect_across_packings")
    if not across:
        return ""
    return (f", the chance from the effect's size on {across['packings']} packings ({across['ratio']:.2f} x the "
            f"signature's, varying by {100 * across['variation']:.0f} %)")


def _confirming(b: dict) -> str:
    """A twin-power file's confirming runs in words: without them no verdict names an effect."""
    if b["confirm"] == 0:
        return "no confirming runs (so a verdict names no effect: its tests do not need them)"
    return f"{b['confirm']} confirming runs"


def _fitted(twin: dict) -> str:
    """A twin's fitted strength, with the one at the effect's mean size over several packings
    in brackets where its diagnosis measured it (`gap diagnose --effect-seeds`)."""
    across = twin.get("fitted_strength_across_packings")
    return _number(twin["fitted_strength"]) + ("" if across is None else f" ({_number(across)})")


def _number(value) -> str:
    return "-" if value is None else f"{value:.3g}"


TABLES = {  # file -> {table name: its maker}
    "README.md": {"headlines": headlines},
    "docs/validation/README.md": {"results": results_table},
    "docs/validation/direct-shear.md": {"quick-cases": quick_cases_table, "findings": findings_table, "box-size": box_size_table,
                                        "lab-box-size": lab_box_size_table},
    "docs/validation/analyses.md": {"localization": localization_table},
    "benchmarks/README.md": {"shear-tests": shear_test_table, "suite": suite_table},
    "docs/validation/crosscheck.md": {"crosscheck": crosscheck_table},
    "docs/validation/gap-diagnosis.md": {"validation": validation_table, "by-part": by_part_table,
                              "false-alarm": false_alarm_table, "power-by-size": power_by_size_table,
                              "power-twins": power_twins_table},
    "docs/validation/samples.md": {"sample-builds": sample_builds_table, "densest": densest_table,
                                   "yade-lab-twin": yade_lab_twin_table},
}


def rewritten(text: str, name: str, table: str, where: str) -> str:
    """text with the block of table `name` replaced; ValueError when it has no such block."""
    pattern = re.compile(rf"(<!-- table {re.escape(name)} -->\n)(?:.*?\n)?(<!-- end {re.escape(name)} -->)", re.S)
    if not pattern.search(text):
        raise ValueError(f"{where}: no '<!-- table {name} -->' ... '<!-- end {name} -->' block")
    return pattern.sub(lambda m: m.group(1) + table + "\n" + m.group(2), text)


def update(check: bool = False) -> list[str]:
    """Rewrite every table (check: only compare); returns the files that changed (or would)."""
    changed = []
    for name, makers in TABLES.items():
        path = ROOT / name
        text = path.read_text()
        new = text
        for table, make in makers.items():
            new = rewritten(new, table, make(), name)
        if new != text:
            changed.append(name)
            if not check:
                path.write_text(new)
    return changed


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 if a table is out of date")
    args = parser.parse_args()
    changed = update(check=args.check)
    print(("out of date: " if args.check else "rewritten: ") + (", ".join(changed) or "none"))
    return 1 if args.check and changed else 0


if __name__ == "__main__":
    sys.exit(main())
